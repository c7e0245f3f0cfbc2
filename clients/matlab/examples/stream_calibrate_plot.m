% stream_calibrate_plot  Stream the glove, calibrate it with two poses, plot each finger's flexion.
%
% Run it from MATLAB or Octave with the glove plugged in:
%
%   cd clients/matlab/examples
%   port = '/dev/ttyACM0';          % Windows: 'COM3'; macOS: '/dev/cu.usbmodem...'
%   stream_calibrate_plot
%
% Optional variables, set before running:
%   port             serial port (default: $GLOVE_PORT, else /dev/ttyACM0)
%   hold_seconds     length of each calibration pose (default 3)
%   stream_seconds   length of the plotted stream (default 10)
%   on_phase         function handle called with 'open', 'fist', 'stream' as each phase starts
%                    (a beep, a prompt on another screen, or a test driving the emulator)
% Leaves in the workspace: g (the GloveClient, closed), cal (GloveCalibration), S (the stream's
% samples, [time_s seq r0..r4]) and flexion (the same rows calibrated, 0 open .. 1 fist).

addpath(fullfile(fileparts(mfilename('fullpath')), '..'));
if ~exist('port', 'var')
  port = getenv('GLOVE_PORT');
  if isempty(port)
    port = '/dev/ttyACM0';
  end
end
if ~exist('hold_seconds', 'var'), hold_seconds = 3; end
if ~exist('stream_seconds', 'var'), stream_seconds = 10; end
if ~exist('on_phase', 'var'), on_phase = @(phase) []; end

g = GloveClient(port);
reset_cause = 'unknown';
if isfield(g.Boot, 'reset'), reset_cause = g.Boot.reset; end
fprintf('Glove on %s: firmware %s, %g Hz (reset cause %s)\n', port, g.Info.fw, g.Info.rate, reset_cause);

% -- calibrate: hold each pose; the median of the hold is the pose's reading -----------------------
fprintf('Hold your hand OPEN and flat for %g s ...\n', hold_seconds);
on_phase('open');
g.stream(0.2);                                  % let the hand settle and the link drain
openS = g.stream(hold_seconds);
fprintf('Now make a FIST and hold it for %g s ...\n', hold_seconds);
on_phase('fist');
g.stream(0.5);
fistS = g.stream(hold_seconds);
cal = GloveCalibration.fromPoses(openS, fistS);
fprintf('%-8s %6s %6s\n', 'finger', 'open', 'fist');
for k = 1:5
  fprintf('%-8s %6.0f %6.0f\n', GloveCalibration.FINGERS{k}, cal.Open(k), cal.Fist(k));
end

% -- stream and plot ------------------------------------------------------------------------------
can_plot = ~exist('OCTAVE_VERSION', 'builtin') || ~isempty(available_graphics_toolkits());
fprintf('Streaming %g s; move your fingers.\n', stream_seconds);
on_phase('stream');
g.take();
if can_plot
  fig = figure('Name', 'Glove flexion');
  ax = axes('Parent', fig, 'YLim', [-0.05 1.05]);
  hold(ax, 'on');
  lines = zeros(1, 5);
  for k = 1:5
    lines(k) = plot(ax, NaN, NaN, 'DisplayName', GloveCalibration.FINGERS{k});
  end
  legend(ax, 'show', 'Location', 'eastoutside');
  xlabel(ax, 'device time (s)');
  ylabel(ax, 'flexion (0 open, 1 fist)');
end
t_start = [];
t_now = 0;
redraw = tic;
while isempty(t_start) || t_now - t_start < stream_seconds
  g.poll(0.05);
  S = g.samples();
  if isempty(S), continue; end
  if isempty(t_start), t_start = S(1, 1); end
  t_now = S(end, 1);
  if can_plot && ishandle(fig) && toc(redraw) > 0.1      % ~10 redraws a second are plenty
    redraw = tic;
    f = cal.apply(S(:, 3:7));
    for k = 1:5
      set(lines(k), 'XData', S(:, 1) - t_start, 'YData', f(:, k));
    end
    drawnow;
  end
end
S = g.samples();
flexion = cal.apply(S(:, 3:7));
fprintf('%d samples, %d lost; mean flexion:', size(S, 1), g.lost());
means = mean(flexion, 1);
for k = 1:5
  fprintf(' %s %.2f', GloveCalibration.FINGERS{k}, means(k));
end
fprintf('\n');
if ~can_plot
  fprintf('(no graphics toolkit here: nothing plotted)\n');
end
g.close();
