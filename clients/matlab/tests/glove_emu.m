function emu = glove_emu()
  % The emulator that clients/tests/with_emulator.py started for this test run:
  %   emu.port          the pseudo-terminal to open like a glove's serial port
  %   emu.ctl('pwm')    one control request, its one-line answer (see with_emulator.py)
  % Raises 'glove:skip' (the test is skipped, with the reason) when no emulator is running.
  port = getenv('GLOVE_EMU_PORT');
  if isempty(port)
    reason = getenv('GLOVE_EMU_SKIP');
    if isempty(reason)
      reason = 'not started under clients/tests/with_emulator.py (make octave-test does that)';
    end
    error('glove:skip', 'no emulator: %s', reason);
  end
  if exist('OCTAVE_VERSION', 'builtin')
    pkg('load', 'instrument-control');
  end
  persistent link address
  control = getenv('GLOVE_EMU_CONTROL');
  if isempty(link) || ~strcmp(address, control)
    parts = strsplit(control, ':');
    link = tcpclient(parts{1}, str2double(parts{2}));
    link.Timeout = 5;
    address = control;
  end
  emu = struct('port', port, 'ctl', @(request) ask(link, request));
end

function reply = ask(link, request)
  write(link, uint8([request, char(10)]));
  bytes = zeros(1, 0);
  while isempty(bytes) || bytes(end) ~= 10
    b = read(link, 1);            % blocks up to link.Timeout
    if isempty(b)
      error('emulator control: no answer to "%s"', request);
    end
    bytes(end + 1) = double(b); %#ok<AGROW>
  end
  reply = char(bytes(1:end - 1));
  if strncmp(reply, 'error', 5)
    error('emulator control: %s', reply);
  end
end
