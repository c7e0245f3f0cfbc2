classdef GloveDecoder < handle
  % GloveDecoder  Incremental decoder of the glove's byte stream (protocol v1).
  %
  %   dec = GloveDecoder();
  %   [frames, lines, lineAt] = dec.feed(bytes);
  %
  % feed() takes any number of bytes (uint8 or double, 0..255) exactly as they came from the serial
  % port, in chunks of any size: a frame or a line split across two calls is completed by the next
  % call. It returns
  %   frames  N x 7 double, one row per valid sample frame: [seq, t_us, r0, r1, r2, r3, r4]
  %   lines   1 x K cell of char, the valid text lines (without '\r\n')
  %   lineAt  1 x K, how many of this call's frames came before each line (the stream's order)
  % and updates
  %   dec.Lost     frames missing from the sequence numbers so far, (seq - prev - 1) mod 65536
  %   dec.Frames   valid frames decoded so far
  %   dec.Rejected 0xA5 bytes that did not start a valid frame (CRC or range check failed)
  %
  % The procedure is docs/protocol.md section 2.2: a 0xA5 starts a frame only if its CRC-16/CCITT-FALSE
  % and reading range check out; otherwise only that one byte is dropped, so a true frame inside the
  % 18 bytes after it is still found. Everything else is text; a line holding a non-printable byte,
  % or cut by a frame, is discarded. The work is vectorised (all CRCs of one chunk at once), because
  % an interpreted per-byte loop would cost more CPU than the 350 Hz stream allows in Octave.
  %
  % Runs unchanged in MATLAB (R2016b or later) and GNU Octave (7 or later).

  properties (Constant)
    SYNC = 165;          % 0xA5
    FRAME_LEN = 19;
    ADC_MAX = 1023;
    MAX_LINE = 1024;     % longer "lines" are noise; keeps memory bounded on garbage without '\n'
  end

  properties (SetAccess = private)
    Lost = 0;
    Frames = 0;
    Rejected = 0;
    LastSeq = [];        % seq of the last valid frame, [] before the first
  end

  properties (Access = private)
    Pending = zeros(1, 0);   % bytes from a possible frame start that was not complete yet
    Line = zeros(1, 0);      % bytes of the text line being collected
    LineBad = false;         % the line being collected already holds a non-printable byte
  end

  methods
    function [frames, lines, lineAt] = feed(obj, data)
      L = GloveDecoder.FRAME_LEN;
      buf = [obj.Pending, double(reshape(data, 1, []))];
      obj.Pending = zeros(1, 0);
      n = numel(buf);
      lines = {};
      lineAt = zeros(1, 0);

      % Which 0xA5 bytes (with 19 bytes available) start a valid frame: all checked at once.
      cand = find(buf(1:max(0, n - L + 1)) == GloveDecoder.SYNC);
      valid = false(1, n);
      if ~isempty(cand)
        idx = bsxfun(@plus, cand(:), 0:L - 1);
        B = reshape(buf(idx), size(idx));
        ok = GloveDecoder.crc16rows(B(:, 2:17)) == B(:, 18) + 256 * B(:, 19);
        ok = ok & all(B(:, 9:2:17) <= 3, 2);   % high bytes: every reading <= 1023
        valid(cand(ok)) = true;
      end

      frames = zeros(numel(cand), 7);
      nf = 0;
      special = find(buf == GloveDecoder.SYNC | buf == 10);
      sp = 1;
      i = 1;
      while i <= n
        if buf(i) == GloveDecoder.SYNC
          if i > n - L + 1
            obj.Pending = buf(i:n);       % wait for the rest of this candidate
            break;
          end
          if valid(i)
            f = buf(i:i + L - 1);
            nf = nf + 1;
            frames(nf, :) = [f(2) + 256 * f(3), ...
                             f(4) + 256 * (f(5) + 256 * (f(6) + 256 * f(7))), ...
                             f(8:2:16) + 256 * f(9:2:17)];
            obj.countSeq(frames(nf, 1));
            obj.Line = zeros(1, 0);       % a line cut by a frame was damaged: discard it
            obj.LineBad = false;
            i = i + L;
          else
            obj.Rejected = obj.Rejected + 1;
            if ~isempty(obj.Line)
              obj.LineBad = true;         % a text line never holds 0xA5
            end
            i = i + 1;
          end
        else
          while sp <= numel(special) && special(sp) < i
            sp = sp + 1;
          end
          if sp > numel(special)
            obj.addToLine(buf(i:n));
            i = n + 1;
          elseif buf(special(sp)) == 10
            obj.addToLine(buf(i:special(sp) - 1));
            line = obj.finishLine();
            if ~isempty(line)
              lines{end + 1} = line; %#ok<AGROW> (a handful per chunk)
              lineAt(end + 1) = nf; %#ok<AGROW>
            end
            i = special(sp) + 1;
          else
            obj.addToLine(buf(i:special(sp) - 1));
            i = special(sp);
          end
        end
      end
      frames = frames(1:nf, :);
    end

    function restartSequence(obj)
      % The device rebooted (a new BOOT line): its seq starts again, which is no loss.
      obj.LastSeq = [];
    end

    function reset(obj)
      % Forget everything buffered and counted (e.g. after the device was reset).
      obj.Pending = zeros(1, 0);
      obj.Line = zeros(1, 0);
      obj.LineBad = false;
      obj.Lost = 0;
      obj.Frames = 0;
      obj.Rejected = 0;
      obj.LastSeq = [];
    end
  end

  methods (Access = private)
    function countSeq(obj, seq)
      if ~isempty(obj.LastSeq)
        obj.Lost = obj.Lost + mod(seq - obj.LastSeq - 1, 65536);
      end
      obj.LastSeq = seq;
      obj.Frames = obj.Frames + 1;
    end

    function addToLine(obj, bytes)
      if isempty(bytes)
        return;
      end
      if any(bytes < 32 & bytes ~= 13 | bytes > 126)
        obj.LineBad = true;
      end
      if numel(obj.Line) + numel(bytes) > GloveDecoder.MAX_LINE
        obj.LineBad = true;
        obj.Line = zeros(1, 0);           % keep nothing of an endless line; it is noise anyway
        return;
      end
      obj.Line = [obj.Line, bytes];
    end

    function line = finishLine(obj)
      bytes = obj.Line;
      bad = obj.LineBad;
      obj.Line = zeros(1, 0);
      obj.LineBad = false;
      if ~isempty(bytes) && bytes(end) == 13
        bytes = bytes(1:end - 1);         % a trailing '\r' is allowed ...
      end
      if bad || any(bytes == 13)          % ... anywhere else it is a control byte: noise
        line = '';
      else
        line = char(bytes);
      end
    end
  end

  methods (Static)
    function crc = crc16(data)
      % CRC-16/CCITT-FALSE of a byte vector (poly 0x1021, init 0xFFFF, no reflection, no xor-out).
      crc = GloveDecoder.crc16rows(double(reshape(data, 1, [])));
    end

    function crc = crc16rows(B)
      % CRC-16/CCITT-FALSE of each row of the K x M byte matrix B (double), as a K x 1 column.
      persistent T
      if isempty(T)
        T = zeros(256, 1);
        for b = 0:255
          c = bitshift(b, 8);
          for k = 1:8
            if bitand(c, 32768)
              c = bitxor(bitand(bitshift(c, 1), 65535), 4129);
            else
              c = bitand(bitshift(c, 1), 65535);
            end
          end
          T(b + 1) = c;
        end
      end
      crc = 65535 * ones(size(B, 1), 1);
      for j = 1:size(B, 2)
        t = bitxor(bitshift(crc, -8), B(:, j));
        crc = bitxor(bitand(bitshift(crc, 8), 65535), T(t + 1));
      end
    end
  end
end
