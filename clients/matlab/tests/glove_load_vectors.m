function v = glove_load_vectors()
  % docs/protocol/vectors.json, decoded once per session (jsondecode: MATLAB R2016b+, Octave 7+).
  persistent cache
  if isempty(cache)
    fid = fopen(fullfile(glove_test_root(), 'docs', 'protocol', 'vectors.json'), 'r');
    assert(fid > 0, 'cannot open docs/protocol/vectors.json');
    text = fread(fid, Inf, '*char')';
    fclose(fid);
    cache = jsondecode(text);
  end
  v = cache;
end
