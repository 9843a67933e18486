"""Drake systems and the closed loop they make.

- :mod:`.controller`: the paper's controller, a LeafSystem with continuous
  state θ̂ and the analysis output ports (e, r, Ke, V, V̇);
- the alternatives with the same ports: :mod:`.slotine_li`,
  :mod:`.baselines` (computed torque, Drake's InverseDynamicsController),
  :mod:`.barrier_filter` (a CBF-QP safety filter);
- :mod:`.sampled` and :mod:`.sample_hold`: sampled-data controllers;
- :mod:`.faults`: measurement noise and torque limits around a controller;
- :mod:`.trajectory_source`: a desired trajectory as a source system;
- :mod:`.diagram`: the arm's plant, the regressor by name, and the wiring
  of a closed loop (:func:`.diagram.AssembleClosedLoop`, which every loop
  builder goes through);
- :mod:`.simulation` and :mod:`.integrators`: Drake's Simulator and
  integrators on a closed loop, with the barrier monitor and the logs;
- :mod:`.interval_solver`: the closed loop solved again over a stretch of a
  run from a logged state, at a tighter accuracy.

Uses: :mod:`blf_drake.law`, :mod:`blf_drake.model`, Drake.
"""
