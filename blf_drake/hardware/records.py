"""What a hardware run leaves: its JSON report and its ``--log`` file.

The report has the keys of a ``run`` report
(:data:`blf_drake.analysis.metrics.REPORT_KEYS`: max |e|/Δ, the certified
bound from V(0) of the nominal model, …) computed on the measured samples,
``premises`` (the theorem's, :data:`blf_drake.analysis.premises.PREMISES`,
as far as a robot's log can tell: the law is sampled, the measurement may
be noisy, the true arm is unknown), ``timing`` (:data:`.timing.TIMING_KEYS`,
a contract) and ``hardware`` (robot, gravity policy, period, statuses).

The log (:data:`LOG_FORMAT`, an ``.npz`` of numpy arrays, one row per tick
that sent a command, times in s, angles in rad, torques in N·m in Drake's
sign convention, joints in the plant's velocity order):

- ``t`` (N,): the trajectory's time of the status (its t = 0 is the first
  commanded status);
- ``q``, ``v`` (N, n): measured position and velocity;
- ``tau_commanded`` (N, n): the torque sent (τ − G_robot(q) where the
  robot compensates gravity, else τ);
- ``tau_measured`` (N, n): the robot's measured joint torque;
- ``tau_law`` (N, n): the law's τ; ``theta_hat`` (N, p): θ̂ it used;
- ``format``, ``robot``, ``design``, ``gravity``, ``period``,
  ``joint_names``: what the log is.

It is also a run log (:mod:`blf_drake.model.run_log`, its keys added beside
these, :func:`blf_drake.model.run_log.load` reads it): ``tau`` = ``tau_law``
with ``torque: applied``, the total torque the law meant the joints to
receive (the command plus G_robot(q) where the robot compensates gravity),
``units`` the arm's, ``source`` the robot's name. It is the torque asked
for, not one measured: the driver's effort clipping, the Panda's command
filter and rate limit (and its own friction compensation) act after it;
where they matter, identify from ``tau_measured`` (a link-side sensor's
reading: ``torque: sensor``). A run stopped before two ticks writes a file
that :func:`~blf_drake.model.run_log.load` refuses, saying so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from blf_drake.analysis.metrics import design_report
from blf_drake.analysis.premises import PREMISES
from blf_drake.atomic_files import replacing
from blf_drake.hardware.loop import HardwareRunResult
from blf_drake.hardware.setup import HardwareSetup
from blf_drake.hardware.timing import TIMING_KEYS
from blf_drake.model.limits import velocity_joint_names
from blf_drake.model.run_log import arm_units, run_log_arrays
from blf_drake.model.trajectories import DesiredTrajectory
from blf_drake.systems.simulation import SimulationResult

#: The ``format`` entry of a hardware log.
LOG_FORMAT = "blf_drake.hardware_log/1"


def _samples(trajectory: DesiredTrajectory, t: np.ndarray):
    rows = [trajectory.Eval(float(s))[:2] for s in t]
    n = len(trajectory.Eval(0.0)[0])
    if not rows:
        return np.zeros((0, n)), np.zeros((0, n))
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def _premises(setup: HardwareSetup, gain_condition: bool) -> dict:
    unknown = "not known on a robot: the true arm is not at hand"
    details = {
        "gain_condition": (
            gain_condition,
            "λmin(Ke(0) α) > 1/(4 kn) (at e = 0; Ke grows with |e|)",
        ),
        "exact_measurement": (None, "the robot's measured q, v (may be noisy)"),
        "continuous_time_control": (
            False,
            f"sampled at each status (every {setup.period:g} s), "
            "θ̂ advanced over the measured interval",
        ),
        "accurate_solution": (None, "a real arm, not a simulation"),
    }
    premises = {}
    for name in PREMISES:
        holds, detail = details.get(name, (None, unknown))
        premises[name] = {"holds": holds, "detail": detail}
    return premises


def hardware_report(setup: HardwareSetup, run: HardwareRunResult) -> dict:
    """The JSON report of a hardware run (see the module)."""
    prepared, log = setup.prepared, run.log
    design = prepared.designs[setup.design]
    qd, qd_dot = _samples(prepared.trajectory, log["t"])
    barrier = run.status == "barrier_crossed"
    status = {"watchdog": "failed", "interrupted": "failed"}.get(run.status, run.status)
    report = {}
    if len(log["t"]):
        result = SimulationResult(
            design=setup.design,
            Delta=prepared.Delta.copy(),
            status=status,
            message=run.message,
            V_initial=run.V_initial,
            steps=len(log["t"]),
            wall_time_s=run.wall_time_s,
            first_violation_time=float(log["t"][-1]) if barrier else None,
            t=log["t"],
            q=log["q"],
            v=log["v"],
            qd=qd,
            qd_dot=qd_dot,
            tau=log["tau_law"],
            theta_hat=log["theta_hat"],
        )
        report = design_report(result, design, prepared.gains)
        gain_condition = report["gain_condition_holds"]
    else:
        gain_condition = None
        report = {"status": status, "message": run.message, "steps": 0}
    report["status"] = run.status
    report["premises"] = _premises(setup, gain_condition)
    report["timing"] = {key: run.timing[key] for key in TIMING_KEYS}
    report["hardware"] = {
        "robot": setup.robot.name,
        "gravity": prepared.scenario.hardware.gravity,
        "period": setup.period,
        "duration": setup.duration,
        "lcm": setup.lcm_url,
        "statuses_received": run.statuses_received,
    }
    return report


def write_log(path: str | Path, setup: HardwareSetup, run: HardwareRunResult) -> None:
    """Writes the ``--log`` file (:data:`LOG_FORMAT`, and a run log; see the
    module)."""
    plant = setup.prepared.plant
    hardware = {
        "format": LOG_FORMAT,
        "robot": setup.robot.name,
        "design": setup.design,
        "gravity": setup.prepared.scenario.hardware.gravity,
        "period": setup.period,
        "joint_names": np.array(velocity_joint_names(plant)),
        **{
            name: run.log[name]
            for name in (
                "t",
                "q",
                "v",
                "tau_commanded",
                "tau_measured",
                "tau_law",
                "theta_hat",
            )
        },
    }
    run_log = run_log_arrays(
        t=run.log["t"],
        q=run.log["q"],
        v=run.log["v"],
        tau=run.log["tau_law"],
        torque="applied",
        joint_names=velocity_joint_names(plant),
        units=arm_units(plant),
        source=setup.robot.name,
    )
    with replacing(path) as stream:  # whole or not at all
        np.savez(stream, **(run_log | hardware))
