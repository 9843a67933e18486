"""The arm and the motion asked of it: what the controller is given.

- :mod:`.arms`: a model file or Drake model directives (with a package map)
  loaded into a MultibodyPlant, and checked;
- :mod:`.dynamics`: M(q), C(q, v), g(q) and inverse dynamics from the plant;
- regressors Y(q, v, vd) θ of eq. (9): the paper's closed form for the
  two-link arm (:mod:`.paper_regressor`), the exact one for any arm
  (:mod:`.regressor`, with :mod:`.newton_euler` online and
  :mod:`.batched_regressor` for many states), base parameters
  (:mod:`.base_parameters`), the Yd table along a trajectory
  (:mod:`.desired_regressor`);
- :mod:`.batched_dynamics`: inverse dynamics at many states at once;
- :mod:`.limits`: the model's joint position, velocity and effort limits;
- :mod:`.true_arm`: how the simulated arm differs from the nominal one;
- :mod:`.parameter_labels`: what each entry of θ is, in words and units;
- :mod:`.trajectories`: desired trajectories qd(t) (a sine ramp, any Drake
  Trajectory, cubic knots); :mod:`.excitation` (with
  :mod:`.excitation_design`, :mod:`.excitation_search`): the Fourier
  excitation an arm is identified from;
- :mod:`.run_log`: the run log format (a contract); :mod:`.identified`:
  an identification's result file read back (a contract);
  :mod:`.full_parameters`: the full parameters as an arm (written into a
  context, each body's pseudo-inertia).

Uses: :mod:`blf_drake.law`, Drake's multibody and trajectories. No systems,
no simulation.
"""
