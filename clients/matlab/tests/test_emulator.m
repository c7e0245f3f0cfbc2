function tests = test_emulator()
  % The Octave/MATLAB client against the emulator running the real firmware, through its
  % pseudo-terminal (started by clients/tests/with_emulator.py; skipped, saying why, without it).
  tests = struct('name', {}, 'fn', {});
  tests(end + 1) = struct('name', 'open waits out the reset and reads BOOT and INFO', 'fn', @banner);
  tests(end + 1) = struct('name', 'one second of device time: 350 samples, exact timestamps, none lost', 'fn', @stream_second);
  tests(end + 1) = struct('name', 'the callback sees every sample the matrix holds', 'fn', @callback);
  tests(end + 1) = struct('name', 'startBackground says in Octave to poll instead', 'fn', @background_octave);
  tests(end + 1) = struct('name', 'flex voltages arrive as the right ADC readings', 'fn', @flex_readings);
  tests(end + 1) = struct('name', 'motor PWM reaches the pins; stop and close clear them', 'fn', @motors);
  tests(end + 1) = struct('name', 'safety timeout without keep-alive, none with it', 'fn', @keep_alive);
  tests(end + 1) = struct('name', 'rate change shows in INFO and in the timestamps', 'fn', @rate);
  tests(end + 1) = struct('name', 'a watchdog reset is noticed, with its cause, not counted as loss', 'fn', @reset_midstream);
  tests(end + 1) = struct('name', 'resets while streaming are all noticed, none counted as loss', 'fn', @resets_while_streaming);
  tests(end + 1) = struct('name', 'the stream/calibrate/plot example runs end to end', 'fn', @example_script);
end

function g = open_glove(emu, varargin)
  g = GloveClient(emu.port, varargin{:});
end

function banner()
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  assert(strcmp(g.Boot.reset, 'EXTERNAL'), 'reset cause %s', g.Boot.reset);
  assert(g.Boot.proto == 1 && g.Info.proto == 1, 'protocol version');
  assert(g.Info.rate == 350 && g.Info.channels == 5 && g.Info.frame_len == 19, 'INFO fields');
  st = g.status();
  assert(isfield(st, 'frames') && st.frames >= 0 && st.tx_dropped == 0, 'STATUS fields');
end

function stream_second()
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  S = g.stream(1.0);
  n = size(S, 1);
  assert(n == 350 || n == 351, '%d samples in 1 s of device time (350.02 Hz)', n);
  assert(all(mod(diff(S(:, 2)), 65536) == 1), 'seq not consecutive');
  dt = round(diff(S(:, 1)) * 1e6);
  assert(all(dt == 2857 | dt == 2858), 'sample spacing %d..%d us', min(dt), max(dt));
  assert(g.lost() == 0 && g.Decoder.Rejected == 0, 'lost %d, rejected %d', g.lost(), g.Decoder.Rejected);
  assert(all(S(:, 3:7) >= 0 & S(:, 3:7) <= 1023), 'readings in range');
end

function callback()
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  seen = GloveTestCounter();
  g.OnSample = @(s) seen.add(s.seq);
  g.waitSamples(100, 3);
  S = g.samples();
  assert(isequal(seen.Values(:), S(:, 2)), 'callback saw %d samples, matrix has %d', numel(seen.Values), size(S, 1));
end

function background_octave()
  if ~exist('OCTAVE_VERSION', 'builtin')
    error('glove:skip', 'runs in Octave only (MATLAB has serial callbacks)');
  end
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  id = '';
  try
    g.startBackground();
  catch err
    id = err.identifier;
  end
  assert(strcmp(id, 'glove:octave'), 'startBackground in Octave: %s', id);
end

function flex_readings()
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  mv = [500 1500 2500 3500 4500];
  for ch = 0:4
    emu.ctl(sprintf('flex %d %d', ch, mv(ch + 1)));
  end
  want = mv / 5000 * 1024;                % ADC = Vin * 1024 / Vref (ATmega2560 datasheet)
  % The link holds some samples from before the change (its buffer); wait for the new values.
  g.take();
  t0 = tic;
  got = -ones(1, 5);
  while any(abs(got - want) > 3) && toc(t0) < 3
    g.poll(0.05);
    S = g.samples();
    if size(S, 1) >= 20
      got = median(S(end - 19:end, 3:7), 1);
    end
  end
  assert(all(abs(got - want) <= 3), 'readings [%s], want about [%s]', num2str(got), num2str(round(want)));
end

function motors()
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  g.setTimeout(5000);                      % this test does not poll, so no keep-alive runs
  g.setMotors([10 50 100 200 255]);        % returns once the device answered OK M
  assert(isequal(pwm(emu), [10 50 100 200 255]), 'pins [%s]', num2str(pwm(emu)));
  g.setMotor(2, 77);
  assert(isequal(pwm(emu), [10 50 77 200 255]), 'pins [%s] after S', num2str(pwm(emu)));
  g.stop();
  assert(isequal(pwm(emu), [0 0 0 0 0]), 'pins [%s] after stop', num2str(pwm(emu)));
  threw = '';
  try
    g.setMotors([0 0 0 0 256]);
  catch err
    threw = err.identifier;
  end
  assert(strcmp(threw, 'glove:range'), 'PWM 256 was not refused by the client');
  g.setMotors([5 5 5 5 5]);
  g.close();
  assert(isequal(pwm(emu), [0 0 0 0 0]), 'pins [%s] after close', num2str(pwm(emu)));
end

function keep_alive()
  emu = glove_emu();
  g = open_glove(emu, 'KeepAlive', false);
  c = onCleanup(@() g.close());
  g.setMotors([0 0 0 0 120]);
  trips0 = g.status().safety_trips;
  g.stream(0.4);                                    % > timeout_ms of device time, no resend
  assert(isequal(pwm(emu), zeros(1, 5)), 'motors still on after the safety timeout');
  assert(g.status().safety_trips == trips0 + 1, 'safety trip not counted');
  % With the keep-alive (resend every timeout/3): a 1000 ms timeout leaves a busy host 667 ms
  % between two polls, plenty even on a loaded 2-core CI machine.
  g.setTimeout(1000);
  g.KeepAlive = true;
  g.setMotors([0 0 0 0 120]);
  S = g.stream(0.1);
  t_end = S(1, 1) + 2.2;                           % more than 2 timeouts of device time
  longest = 0;
  t_now = 0;
  while t_now < t_end
    t0 = tic;
    g.poll(0.05);
    longest = max(longest, toc(t0));
    S = g.samples();
    t_now = S(end, 1);
  end
  assert(isequal(pwm(emu), [0 0 0 0 120]), 'keep-alive did not keep the motor running');
  assert(g.status().safety_trips == trips0 + 1, ...
         'a trip happened despite the keep-alive (longest poll %.0f ms)', 1000 * longest);
end

function rate()
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  g.setRate(100);
  assert(g.Info.rate == 100 && g.Info.period_us == 10000, 'INFO after R 100');
  g.take();
  S = g.stream(0.3);
  dt = round(diff(S(2:end, 1)) * 1e6);              % the first gap may straddle the change
  assert(all(dt == 10000), 'spacing %d..%d us at 100 Hz', min(dt), max(dt));
end

function reset_midstream()
  % Streaming paused first, so that no frame is cut by the reset and the BOOT line arrives whole.
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  lines = GloveTestCounter();
  g.OnLine = @(l) lines.add(l);
  g.waitSamples(50, 3);
  g.setStreaming(false);
  emu.ctl('reset WATCHDOG');
  wait_for_resets(g, 1);
  g.waitSamples(50, 3);                 % streaming is on again after a boot
  assert(strcmp(g.Boot.reset, 'WATCHDOG'), 'reset cause %s', g.Boot.reset);
  assert(any(strncmp(lines.Values, 'BOOT', 4)), 'OnLine did not see the BOOT line');
  assert(g.lost() == 0, 'the restart counted %d lost frames', g.lost());
  assert(g.Info.rate == 350 && g.Info.streaming == 1, 'INFO after the restart');
end

function resets_while_streaming()
  % A reset may cut a frame, whose bytes then run into the BOOT line and make it noise (protocol
  % section 2.2); the INFO line after it still tells the client that the device restarted.
  emu = glove_emu();
  g = open_glove(emu);
  c = onCleanup(@() g.close());
  for k = 1:3
    g.waitSamples(30, 3);
    emu.ctl('reset WATCHDOG');
    wait_for_resets(g, k);
  end
  g.waitSamples(30, 3);
  assert(g.lost() == 0, '%d lost frames over 3 restarts', g.lost());
  S = g.samples();
  assert(S(end, 1) < 1, 'device time restarts with the device');
  g.setMotors([1 2 3 4 5]);             % commands work after the restarts
  assert(isequal(pwm(emu), [1 2 3 4 5]), 'pins after the restarts');
end

function example_script()
  % examples/stream_calibrate_plot.m with short phases; on_phase moves the emulated fingers:
  % open hand 3300 mV, fist 1800 mV, then halfway while it streams (the little finger waves).
  emu = glove_emu();
  port = emu.port; %#ok<NASGU> (read by the script)
  hold_seconds = 0.3; %#ok<NASGU>
  stream_seconds = 0.6; %#ok<NASGU>
  on_phase = @(phase) set_hand(emu, phase); %#ok<NASGU>
  here = fileparts(mfilename('fullpath'));
  evalc('run(fullfile(here, ''..'', ''examples'', ''stream_calibrate_plot.m''))');
  want_open = 3300 / 5000 * 1024;
  want_fist = 1800 / 5000 * 1024;
  assert(all(abs(cal.Open - want_open) <= 3) && all(abs(cal.Fist - want_fist) <= 3), ...
         'calibration open [%s] fist [%s]', num2str(cal.Open), num2str(cal.Fist));
  last = flexion(end - 19:end, :);
  assert(all(abs(median(last(:, 1:4), 1) - 0.5) < 0.02), 'halfway flexion [%s]', num2str(median(last, 1)));
  assert(max(flexion(:, 5)) - min(flexion(:, 5)) > 0.6, 'the waving little finger does not show');
  assert(g.lost() == 0, 'lost frames');
end

function set_hand(emu, phase)
  mv = struct('open', 3300, 'fist', 1800, 'stream', 2550);
  for ch = 0:3
    emu.ctl(sprintf('flex %d %d', ch, mv.(phase)));
  end
  if strcmp(phase, 'stream')
    emu.ctl('sine 4 2550 700 4');
  else
    emu.ctl(sprintf('flex 4 %d', mv.(phase)));
  end
end

function wait_for_resets(g, n)
  t0 = tic;
  while g.Resets < n
    assert(toc(t0) < 3, 'restart %d not noticed', n);
    g.poll(0.05);
  end
end

function d = pwm(emu)
  d = sscanf(emu.ctl('pwm'), 'pwm %d %d %d %d %d')';
end
