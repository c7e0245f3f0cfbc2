% load_recording  Load a demonstration exported to .mat by the host package, summarise and plot it.
%
%   file = 'recordings/demo_001.mat';     % a file from the host's .mat export
%   load_recording
%
% See glove_load_recording.m for the variables the file holds. Leaves `rec` in the workspace.

addpath(fullfile(fileparts(mfilename('fullpath')), '..'));
if ~exist('file', 'var')
  error('load_recording: set `file` to a .mat recording first, e.g. file = ''demo_001.mat'';');
end
rec = glove_load_recording(file);
n = numel(rec.time_s);
fprintf('%s: %d samples over %.2f s (%.1f Hz)\n', file, n, rec.time_s(end) - rec.time_s(1), rec.rate_hz);
if ~isempty(rec.seq)
  lost = sum(mod(diff(rec.seq) - 1, 65536));
  fprintf('  %d frames lost during the recording (sequence gaps)\n', lost);
end
fingers = {'thumb', 'index', 'middle', 'ring', 'little'};
for k = 1:5
  fprintf('  %-7s readings %4.0f .. %4.0f\n', fingers{k}, min(rec.readings(:, k)), max(rec.readings(:, k)));
end
if ~isempty(rec.joints)
  fprintf('  %d robot joints: %s\n', size(rec.joints, 2), strjoin(rec.joint_names, ', '));
end

can_plot = ~exist('OCTAVE_VERSION', 'builtin') || ~isempty(available_graphics_toolkits());
if ~can_plot
  fprintf('(no graphics toolkit here: nothing plotted)\n');
  return;
end
t = rec.time_s - rec.time_s(1);
panels = 1 + ~isempty(rec.flexion) + ~isempty(rec.joints);
figure('Name', ['Glove recording ', file]);
subplot(panels, 1, 1);
plot(t, rec.readings);
ylabel('ADC reading');
legend(fingers, 'Location', 'eastoutside');
p = 1;
if ~isempty(rec.flexion)
  p = p + 1;
  subplot(panels, 1, p);
  plot(t, rec.flexion);
  ylabel('flexion');
  ylim([-0.05 1.05]);
end
if ~isempty(rec.joints)
  p = p + 1;
  subplot(panels, 1, p);
  plot(t, rec.joints);
  ylabel('joint angle (rad)');
  legend(rec.joint_names, 'Location', 'eastoutside', 'Interpreter', 'none');
end
xlabel('time (s)');
