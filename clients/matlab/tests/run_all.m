function failures = run_all(pattern)
  % run_all  Run the Octave/MATLAB client tests: every test_*.m here (or those matching pattern).
  %
  %   failures = run_all()            % all suites
  %   failures = run_all('vectors')   % suites whose name contains 'vectors'
  %
  % Each test_*.m returns a struct array of {name, fn}; a test passes when fn() returns, fails when
  % it raises an error, and is skipped when the error's identifier is 'glove:skip' (with the reason
  % printed). Returns the number of failures, so `exit(run_all())` gives make a status.
  if nargin < 1
    pattern = '';
  end
  here = fileparts(mfilename('fullpath'));
  addpath(fullfile(here, '..'));
  files = dir(fullfile(here, 'test_*.m'));
  passed = 0; failures = 0; skipped = 0;
  for f = 1:numel(files)
    suite = files(f).name(1:end - 2);
    if ~isempty(pattern) && isempty(strfind(suite, pattern))
      continue;
    end
    tests = feval(suite);
    for k = 1:numel(tests)
      label = sprintf('%s: %s', suite, tests(k).name);
      try
        tests(k).fn();
        passed = passed + 1;
        fprintf('  ok    %s\n', label);
      catch err
        if strcmp(err.identifier, 'glove:skip')
          skipped = skipped + 1;
          fprintf('  SKIP  %s (%s)\n', label, err.message);
        else
          failures = failures + 1;
          fprintf('  FAIL  %s\n        %s\n', label, err.message);
          for s = 1:min(3, numel(err.stack))
            fprintf('        at %s line %d\n', err.stack(s).name, err.stack(s).line);
          end
        end
      end
    end
  end
  fprintf('octave client tests: %d passed, %d failed, %d skipped\n', passed, failures, skipped);
end
