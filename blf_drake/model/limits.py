"""The arm model's own limits: joint positions, velocities and efforts.

A model file states them (URDF ``<limit lower upper velocity effort>``, SDF
``<limit>``); Drake keeps them on the plant. Here a desired trajectory is
checked against the position and velocity limits over a whole run before
anything simulates, and a run's torques are compared with the effort limits.
Errors are ValueErrors naming the joint, the time and the limit.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.formatting import seconds
from blf_drake.model.excitation import FourierExcitation
from blf_drake.model.trajectories import DesiredTrajectory, SineRamp

#: Samples per second at which a desired trajectory is checked (and at least
#: MIN_SAMPLES over the run, at most MAX_SAMPLES).
SAMPLES_PER_SECOND = 1000
MIN_SAMPLES = 2001
MAX_SAMPLES = 200_001


def velocity_joint_names(plant: MultibodyPlant) -> list[str]:
    """The name of the joint of each velocity (v_i), in velocity order."""
    names = [""] * plant.num_velocities()
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        for k in range(joint.num_velocities()):
            names[joint.velocity_start() + k] = joint.name()
    return names


def joint_units(plant: MultibodyPlant) -> list[tuple[str, str]]:
    """(position unit, force unit) of each velocity: rad and N·m, or m and N."""
    units = [("rad", "N·m")] * plant.num_velocities()
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.type_name() == "prismatic":
            units[joint.velocity_start()] = ("m", "N")
    return units


def effort_limits(plant: MultibodyPlant) -> np.ndarray:
    """The model's effort limit of each joint, in velocity order (inf: none).

    A joint driven by one actuator has that actuator's limit (Drake reads a
    URDF joint's ``effort`` into its actuator).
    """
    limits = np.full(plant.num_velocities(), np.inf)
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        limit = actuator.effort_limit()
        limits[actuator.joint().velocity_start()] = limit if limit > 0 else np.inf
    return limits


def peak_over_effort_limit(plant: MultibodyPlant, peak_tau) -> list[float | None]:
    """max |τ_i| / effort limit_i per joint; None where the model gives none."""
    limits = effort_limits(plant)
    return [
        None if not np.isfinite(limit) else float(peak / limit)
        for peak, limit in zip(peak_tau, limits, strict=True)
    ]


def check_initial_position(plant: MultibodyPlant, q0: np.ndarray) -> None:
    """Refuses an initial position outside the model's joint range."""
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    _check_initial(plant, "initial_state.q", q0, lower, upper, "position", "")


def check_initial_velocity(plant: MultibodyPlant, v0: np.ndarray) -> None:
    """Refuses an initial velocity outside the model's velocity limits."""
    lower, upper = plant.GetVelocityLowerLimits(), plant.GetVelocityUpperLimits()
    _check_initial(plant, "initial_state.v", v0, lower, upper, "velocity", "/s")


def _check_initial(plant, field, values, lower, upper, what, per) -> None:
    names, units = velocity_joint_names(plant), joint_units(plant)
    for i in np.flatnonzero((values < lower) | (values > upper)):
        raise ValueError(
            f"{field}[{i}] = {values[i]:.6g} {units[i][0]}{per}: outside the "
            f"{what} limits [{lower[i]:.6g}, {upper[i]:.6g}] of joint "
            f"'{names[i]}' (the model's)"
        )


def check_error_bounds(plant: MultibodyPlant, Delta: np.ndarray) -> None:
    """Refuses a bound Δ_i that no error of the joint can approach: π or
    more on a revolute joint (a Δ given in degrees, most likely), or wider
    than the joint's travel between its position limits."""
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    names, units = velocity_joint_names(plant), joint_units(plant)
    for i, bound in enumerate(Delta):
        unit = units[i][0]
        if unit == "rad" and bound >= np.pi:
            raise ValueError(
                f"controller.Delta[{i}] = {bound:g} rad on revolute joint "
                f"'{names[i]}': at least π, which no tracking error needs (did "
                f"you give degrees? {bound:g}° is {np.radians(bound):.4g} rad)"
            )
        travel = upper[i] - lower[i]
        if np.isfinite(travel) and bound > travel:
            hint = " (degrees?)" if unit == "rad" else ""
            raise ValueError(
                f"controller.Delta[{i}] = {bound:g} {unit}: wider than the travel "
                f"{travel:.4g} {unit} of joint '{names[i]}' (its limits "
                f"[{lower[i]:.4g}, {upper[i]:.4g}]){hint}"
            )


def check_trajectory_limits(
    plant: MultibodyPlant, trajectory: DesiredTrajectory, duration: float
) -> None:
    """Refuses a desired trajectory that leaves the model's joint position
    range or exceeds a velocity limit anywhere in [0, duration].

    qd and qd' are sampled every 1 ms (at least 2001, at most 200 001
    samples over the run); for a sine ramp the ramp's peak between samples
    adds at most a ω² (1 ms)² / 8 of rounding to the check: far below any
    limit's precision.
    """
    if plant.num_positions() != plant.num_velocities():
        raise ValueError("joint limits: every joint must have one position per dof")
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    v_lower, v_upper = plant.GetVelocityLowerLimits(), plant.GetVelocityUpperLimits()
    if not np.any(np.isfinite(np.r_[lower, upper, v_lower, v_upper])):
        return
    count = int(np.clip(duration * SAMPLES_PER_SECOND + 1, MIN_SAMPLES, MAX_SAMPLES))
    times = np.linspace(0.0, duration, count)
    q, v = _sample(trajectory, times)
    names, units = velocity_joint_names(plant), joint_units(plant)
    # The earliest sample outside a position or a velocity limit.
    first = None
    for values, low, high, what in (
        (q, lower, upper, "position"),
        (v, v_lower, v_upper, "velocity"),
    ):
        outside = np.argwhere((values < low) | (values > high))
        if outside.size and (first is None or outside[0][0] < first[0]):
            first = (*outside[0], values, low, high, what)
    if first is None:
        return
    k, i, values, low, high, what = first
    symbol = "qd" if what == "position" else "qd'"
    unit = units[i][0] if what == "position" else f"{units[i][0]}/s"
    raise ValueError(
        f"trajectory: {symbol}_{i + 1} = {values[k, i]:.6g} {unit} at "
        f"t = {seconds(times[k])} s is outside the {what} limits "
        f"[{low[i]:.6g}, {high[i]:.6g}] {unit} of joint '{names[i]}' "
        "(the model's): change the trajectory (amplitude, offset, frequency, "
        "knots)"
    )


def _sample(trajectory: DesiredTrajectory, times: np.ndarray):
    if isinstance(trajectory, SineRamp | FourierExcitation):  # a column of times
        q, v, _ = trajectory.Eval(times[:, None])
        return np.asarray(q), np.asarray(v)
    samples = [trajectory.Eval(t) for t in times]
    return (
        np.array([s[0] for s in samples]),
        np.array([s[1] for s in samples]),
    )
