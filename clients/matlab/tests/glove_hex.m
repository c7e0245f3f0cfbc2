function bytes = glove_hex(hex)
  % Lower-case hex without separators (the vectors' byte format) -> 1 x N double bytes.
  if isempty(hex)
    bytes = zeros(1, 0);
    return;
  end
  bytes = hex2dec(reshape(hex, 2, [])')';
end
