classdef GloveTestCounter < handle
  % Collects what a callback receives (a handle, so the callback can append to it).
  properties
    Values = {};
  end
  methods
    function add(obj, v)
      if isnumeric(v)
        if iscell(obj.Values)
          obj.Values = [];
        end
        obj.Values(end + 1) = v;
      else
        obj.Values{end + 1} = v;
      end
    end
  end
end
