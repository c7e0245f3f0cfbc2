classdef GloveCalibration
  % GloveCalibration  Raw flex readings -> flexion in [0, 1] per finger, from two poses.
  %
  %   cal = GloveCalibration.fromPoses(openS, fistS);   % readings (N x 5) of each pose
  %   f   = cal.apply(readings);                        % N x 5, 0 = open hand, 1 = fist, clipped
  %
  % Two poses rather than a min/max sweep, because the direction of each channel then comes for
  % free: on the glove's divider (5 V -> flex sensor -> pin -> resistor -> GND) bending raises the
  % sensor's resistance and lowers the reading, but a sensor mounted the other way round would not.
  % The median of each pose ignores a twitch during the hold.

  properties (SetAccess = private)
    Open = zeros(1, 5);    % reading of each channel with the hand open
    Fist = zeros(1, 5);    % reading of each channel in a fist
  end

  properties (Constant)
    MIN_SPAN = 10;         % ADC counts between the poses below which a finger "did not move"
    FINGERS = {'thumb', 'index', 'middle', 'ring', 'little'};
  end

  methods
    function obj = GloveCalibration(open, fist)
      open = double(open(:)');
      fist = double(fist(:)');
      if numel(open) ~= 5 || numel(fist) ~= 5
        error('glove:calibration', 'GloveCalibration: need 5 open and 5 fist readings');
      end
      still = find(abs(fist - open) < GloveCalibration.MIN_SPAN);
      if ~isempty(still)
        error('glove:calibration', ['GloveCalibration: the %s finger did not move between the ', ...
              'poses (open %g, fist %g): redo the calibration, or check its sensor'], ...
              GloveCalibration.FINGERS{still(1)}, open(still(1)), fist(still(1)));
      end
      obj.Open = open;
      obj.Fist = fist;
    end

    function f = apply(obj, readings)
      % Flexion of each reading row (N x 5), 0 open .. 1 fist, clipped to [0, 1].
      r = double(readings);
      f = bsxfun(@rdivide, bsxfun(@minus, r, obj.Open), obj.Fist - obj.Open);
      f = min(max(f, 0), 1);
    end
  end

  methods (Static)
    function obj = fromPoses(openReadings, fistReadings)
      % From samples of each pose: N x 5 readings, or the N x 7 sample matrix of GloveClient.
      obj = GloveCalibration(median(GloveCalibration.readingsOf(openReadings), 1), ...
                             median(GloveCalibration.readingsOf(fistReadings), 1));
    end
  end

  methods (Static, Access = private)
    function r = readingsOf(S)
      if size(S, 2) == 7
        r = S(:, 3:7);
      elseif size(S, 2) == 5
        r = S;
      else
        error('glove:calibration', 'GloveCalibration: expected N x 5 readings or N x 7 samples');
      end
      if isempty(r)
        error('glove:calibration', 'GloveCalibration: no samples for a pose');
      end
    end
  end
end
