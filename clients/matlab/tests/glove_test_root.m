function root = glove_test_root()
  % The repository root, found from this file's place (clients/matlab/tests).
  root = fileparts(fileparts(fileparts(fileparts(mfilename('fullpath')))));
end
