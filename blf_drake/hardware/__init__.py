"""The hardware path: the law over LCM against a robot's driver, in real time.

- :mod:`.messages`: the robots (iiwa, Panda), their LCM channels and
  messages, encoded and decoded by Drake's own senders and receivers, and
  every sign convention of the messages, converted in that one place;
- :mod:`.setup`: the inputs of a hardware run checked (robot, LCM URL,
  design, duration, joint count) before anything moves, the law built, and
  the gravity policy's G_robot(q) (the robot's model of the arm);
- :mod:`.timing`: per-tick deadlines (latency, period, missed, stale);
- :mod:`.loop`: the status-driven loop (as Drake's C++ ``LcmDrivenLoop``):
  status → the sampled law → command, with the watchdog and safe stops;
- :mod:`.sim_robot`: a simulated robot with its driver's guards, for tests
  and benchmarks where no robot is;
- :mod:`.records`: the run's JSON report and its ``--log`` file.

Uses: :mod:`blf_drake.scenario` and everything below it. Independent of
:mod:`blf_drake.design` and :mod:`blf_drake.sweep`.
"""
