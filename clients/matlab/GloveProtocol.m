classdef GloveProtocol
  % GloveProtocol  Text side of the glove protocol v1: command lines out, reply lines in.
  %
  %   line = GloveProtocol.encode('M', [0 120 255 0 0])       % -> sprintf('M 0 120 255 0 0\n')
  %   line = GloveProtocol.encode('R', 200, info)             % checks 200 <= info.max_rate
  %   msg  = GloveProtocol.parseLine('OK M')                  % msg.kind = 'OK', msg.command = 'M'
  %   msg  = GloveProtocol.parseLine('INFO fw=1.0.0 rate=350 ...')  % msg.fields.rate = 350
  %
  % encode() checks every argument against the ranges of docs/protocol.md section 3 before anything
  % is sent, so a wrong call raises an error here ('glove:range') instead of an 'ERR 3 RANGE' reply.
  % parseLine() keeps fields it does not know (later firmware may add some); numeric values become
  % doubles, the others stay char.

  properties (Constant)
    VERSION = 1;                        % the protocol version this client speaks
    PWM_MAX = 255;
    TIMEOUT_MS = [10 10000];
    DEADBAND_MAX = 254;
    DEFAULT_MAX_RATE = 545;             % used when no INFO is known yet
    ERRORS = {'UNKNOWN', 'SYNTAX', 'RANGE', 'TOOLONG', 'BADBYTE'};   % codes 1..5
  end

  methods (Static)
    function line = encode(letter, args, info)
      % One command line, with its '\n'. args: numeric vector (may be empty).
      if nargin < 2
        args = [];
      end
      maxRate = GloveProtocol.DEFAULT_MAX_RATE;
      if nargin >= 3 && isstruct(info) && isfield(info, 'max_rate') && isnumeric(info.max_rate)
        maxRate = info.max_rate;
      end
      args = double(args(:)');
      if any(args ~= round(args)) || any(~isfinite(args))
        error('glove:range', 'glove: command %s takes whole numbers, got [%s]', letter, num2str(args));
      end
      switch upper(letter)
        case 'M'
          GloveProtocol.need(letter, args, 5, 0, GloveProtocol.PWM_MAX);
        case 'S'
          GloveProtocol.need(letter, args, 2, -Inf, Inf);
          GloveProtocol.inRange(letter, 'motor index', args(1), 0, 4);
          GloveProtocol.inRange(letter, 'PWM value', args(2), 0, GloveProtocol.PWM_MAX);
        case {'X', 'I', 'Q'}
          GloveProtocol.need(letter, args, 0, 0, 0);
        case 'R'
          GloveProtocol.need(letter, args, 1, 1, maxRate);
        case 'T'
          GloveProtocol.need(letter, args, 1, GloveProtocol.TIMEOUT_MS(1), GloveProtocol.TIMEOUT_MS(2));
        case 'D'
          GloveProtocol.need(letter, args, 1, 0, GloveProtocol.DEADBAND_MAX);
        case 'E'
          GloveProtocol.need(letter, args, 1, 0, 1);
        otherwise
          error('glove:command', 'glove: unknown command letter ''%s''', letter);
      end
      line = upper(letter);
      if ~isempty(args)
        line = [line, sprintf(' %d', args)];
      end
      line = [line, char(10)];
    end

    function msg = parseLine(line)
      % Split a text line into kind ('BOOT', 'INFO', 'OK', 'ERR', 'STATUS', or another word),
      % its key=value fields, and for OK/ERR the command letter or the error code and name.
      words = strsplit(strtrim(line), ' ');
      msg = struct('kind', words{1}, 'fields', struct(), 'words', {words(2:end)}, ...
                   'command', '', 'code', 0, 'error', '', 'text', line);
      for k = 2:numel(words)
        w = words{k};
        eq = find(w == '=', 1);
        if isempty(eq) || eq == 1
          continue;
        end
        key = w(1:eq - 1);
        if ~isvarname(key)
          continue;                      % not a field name we could store; ignore it
        end
        value = w(eq + 1:end);
        number = str2double(value);
        if ~isnan(number) && ~isempty(regexp(value, '^[0-9.]+$', 'once'))
          msg.fields.(key) = number;
        else
          msg.fields.(key) = value;
        end
      end
      switch msg.kind
        case 'OK'
          if numel(words) >= 2
            msg.command = words{2};
          end
        case 'ERR'
          if numel(words) >= 3
            msg.code = str2double(words{2});
            msg.error = words{3};
          end
      end
    end
  end

  methods (Static, Access = private)
    function need(letter, args, count, lo, hi)
      if numel(args) ~= count
        error('glove:syntax', 'glove: command %s takes %d argument(s), got %d', letter, count, numel(args));
      end
      for k = 1:count
        GloveProtocol.inRange(letter, 'argument', args(k), lo, hi);
      end
    end

    function inRange(letter, what, value, lo, hi)
      if value < lo || value > hi
        error('glove:range', 'glove: %s %s = %g is outside %g..%g', letter, what, value, lo, hi);
      end
    end
  end
end
