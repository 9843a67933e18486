"""``python -m blf_drake.bench``: what the library costs, against Drake's own
loop.

- :mod:`.suite`: the cases, the targets and the command;
- :mod:`.loops`: the closed loops timed (the paper's controller, Drake's
  InverseDynamicsController, the Python floor);
- :mod:`.costs`: one regressor sample, one Yd lookup, one table build, one
  controller evaluation;
- :mod:`.rounds`: how every comparison is timed (interleaved rounds, the
  median of the rounds' ratios, wall and CPU time); :mod:`.loop_ratios`:
  the closed-loop row from its rounds; :mod:`.slices`: rounds whose
  contestants take turns slice by slice (closed loops, analysis, regressor);
- :mod:`.analysis`: a run's analysis against the state-only run;
- :mod:`.sweep_overhead`: one sweep run's wall time, part by part;
- :mod:`.sweep_scaling`: sweep runs per second against worker processes;
- :mod:`.targets`: the targets, from the medians;
- :mod:`.report`: the JSON report as text;
- :mod:`.stability`: whether several reports' headlines agree.

Uses: :mod:`blf_drake.sweep`, :mod:`blf_drake.scenario` and everything below.
"""
