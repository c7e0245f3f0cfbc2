function tests = test_errors()
  % Wrong use and bad input give clear errors with an identifier a program can catch.
  tests = struct('name', {}, 'fn', {});
  tests(end + 1) = struct('name', 'a port that does not exist', 'fn', @no_port);
  tests(end + 1) = struct('name', 'an unknown option', 'fn', @bad_option);
  tests(end + 1) = struct('name', 'unknown command letters and wrong argument counts', 'fn', @bad_commands);
  tests(end + 1) = struct('name', 'endless garbage without a newline stays bounded', 'fn', @endless_line);
end

function no_port()
  expect(@() GloveClient('/dev/glove-that-is-not-there'), 'glove:open', 'cannot open serial port /dev/glove-that-is-not-there');
end

function bad_option()
  expect(@() GloveClient('/dev/null', 'Baud', 9600), 'glove:option', 'unknown option ''Baud''');
end

function bad_commands()
  expect(@() GloveProtocol.encode('Z', []), 'glove:command', 'unknown command letter');
  expect(@() GloveProtocol.encode('M', [1 2 3 4]), 'glove:syntax', 'takes 5 argument(s), got 4');
  expect(@() GloveProtocol.encode('S', [1 2.5]), 'glove:range', 'whole numbers');
  expect(@() GloveProtocol.encode('R', 400, struct('max_rate', 300)), 'glove:range', 'outside 1..300');
end

function endless_line()
  dec = GloveDecoder();
  for k = 1:20
    dec.feed(repmat(double('x'), 1, 1000));    % 20 kB of "text" and no newline
  end
  [frames, lines] = dec.feed(double(sprintf('\nOK M\n')));
  assert(isempty(frames) && isequal(lines, {'OK M'}), 'the endless line is dropped, the next one kept');
end

function expect(fn, id, text)
  got = '';
  msg = '';
  try
    fn();
  catch err
    got = err.identifier;
    msg = err.message;
  end
  assert(strcmp(got, id) && ~isempty(strfind(msg, text)), 'want %s "%s", got %s "%s"', id, text, got, msg);
end
