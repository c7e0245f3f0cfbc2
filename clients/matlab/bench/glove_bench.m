function glove_bench()
  % glove_bench  How much of one CPU core the Octave/MATLAB decoder needs for the 350 Hz stream.
  %
  %   octave-cli --eval "addpath('clients/matlab/bench'); glove_bench"
  %
  % Decodes 10 s of a synthetic stream (3500 frames, a reply line every 100 frames, some garbage)
  % fed in the chunk sizes a host sees: ~27 bytes (the USB bridge's 4 ms bursts at 350 Hz) and
  % 4096 bytes (a host that reads rarely). Baseline, measured in the same run: a plain per-byte
  % transcription of protocol.md section 2.2 with the bit-by-bit CRC, on one second of the stream.
  % Prints frames decoded per second of CPU, the real-time factor (how many 350 Hz streams one core
  % could decode) and the speed-up over the baseline.
  addpath(fullfile(fileparts(mfilename('fullpath')), '..'));
  rate = 350;
  n = 10 * rate;
  bytes = make_stream(n);
  fprintf('glove_bench: %d frames, %d bytes (10 s at %d Hz)\n', n, numel(bytes), rate);

  base_n = rate;                                   % the baseline is slow: one second of stream
  base_bytes = make_stream(base_n);
  t0 = tic;
  got = naive_decode(base_bytes);
  base_t = toc(t0);
  assert(got == base_n, 'baseline decoded %d of %d frames', got, base_n);
  base_fps = base_n / base_t;
  fprintf('  %-34s %9.0f frames/s  %7.1f x real time\n', 'baseline (per byte, bitwise CRC)', base_fps, base_fps / rate);

  for chunk = [27 4096]
    dec = GloveDecoder();
    got = 0;
    t0 = tic;
    for i = 1:chunk:numel(bytes)
      f = dec.feed(bytes(i:min(end, i + chunk - 1)));
      got = got + size(f, 1);
    end
    t = toc(t0);
    assert(got == n, 'decoded %d of %d frames', got, n);
    fps = n / t;
    fprintf('  %-34s %9.0f frames/s  %7.1f x real time  %6.1f x baseline\n', ...
            sprintf('GloveDecoder, %d-byte chunks', chunk), fps, fps / rate, fps / base_fps);
  end
end

function bytes = make_stream(n)
  bytes = zeros(1, 0);
  parts = cell(1, n);
  for k = 1:n
    seq = mod(k - 1, 65536);
    t = (k - 1) * 2857;
    r = mod((k - 1) * 37 + (0:4) * 11, 1024);
    body = [mod(seq, 256), floor(seq / 256), mod(floor(t ./ 256 .^ (0:3)), 256), ...
            reshape([mod(r, 256); floor(r / 256)], 1, [])];
    crc = GloveDecoder.crc16(body);
    p = [165, body, mod(crc, 256), floor(crc / 256)];
    if mod(k, 100) == 0
      p = [p, double(sprintf('OK M\n'))];
    end
    if mod(k, 250) == 0
      p = [p, 0, 255, 165, 10];                    % garbage: a stray sync byte, a newline
    end
    parts{k} = p;
  end
  bytes = [parts{:}];
end

function frames = naive_decode(bytes)
  % protocol.md section 2.2, byte by byte, as a first client would write it.
  frames = 0;
  i = 1;
  n = numel(bytes);
  while i <= n
    if bytes(i) == 165 && i + 18 <= n
      c = 65535;
      for j = i + 1:i + 16
        c = bitxor(c, bitshift(bytes(j), 8));
        for b = 1:8
          if bitand(c, 32768)
            c = bitxor(bitand(bitshift(c, 1), 65535), 4129);
          else
            c = bitand(bitshift(c, 1), 65535);
          end
        end
      end
      if c == bytes(i + 17) + 256 * bytes(i + 18) && all(bytes(i + 8:2:i + 16) <= 3)
        frames = frames + 1;
        i = i + 19;
        continue;
      end
    end
    i = i + 1;
  end
end
