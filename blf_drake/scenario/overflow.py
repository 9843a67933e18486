"""Values whose every field is finite but whose arithmetic is not: caught
before t = 0, naming the field, instead of a NaN in the first step.

- The desired trajectory: qd, qd', qd'' and the torque the nominal arm needs
  to follow it (Drake's inverse dynamics, τd = M(qd) qd'' + C(qd, qd') qd' +
  g(qd) + damping) must be finite at every sample: the run's grid (every
  10 ms, at most 2001 samples) and a logarithmic grid of early times
  (10⁻³⁰⁰ … 10⁻³ s), where a ramp of 1e300 1/s³ overflows.
- θ̂(0): finite, and V(0)'s parameter term ½ θ̃(0)ᵀ Γ⁻¹ θ̃(0) finite.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces

from blf_drake.model.limits import joint_units, velocity_joint_names
from blf_drake.model.trajectories import DesiredTrajectory
from blf_drake.scenario.schema import ScenarioError

#: Samples of the run's grid (one every 10 ms, at most this many).
GRID_SAMPLES = 2001
#: The early times sampled: 10^-k s for k in this range.
EARLY_EXPONENTS = range(3, 301)


def sample_times(duration: float) -> np.ndarray:
    """The times the trajectory is checked at, in order."""
    count = int(np.clip(duration * 100.0 + 1, 2, GRID_SAMPLES))
    early = 10.0 ** -np.asarray(EARLY_EXPONENTS, dtype=float)
    return np.unique(np.r_[np.linspace(0.0, duration, count), early[early < duration]])


def check_trajectory_finite(
    plant: MultibodyPlant, trajectory: DesiredTrajectory, duration: float
) -> None:
    """Refuses a trajectory with a non-finite qd, qd', qd'' or desired torque
    at any of :func:`sample_times`, naming the joint, the time and the value."""
    context = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    names, units = velocity_joint_names(plant), joint_units(plant)
    with np.errstate(all="ignore"):
        for t in sample_times(duration):
            q, v, a = (np.asarray(x, dtype=float) for x in trajectory.Eval(float(t)))
            for symbol, values, unit in (
                ("qd", q, 0),
                ("qd'", v, 1),
                ("qd''", a, 2),
            ):
                bad = np.flatnonzero(~np.isfinite(values))
                if bad.size:
                    i = int(bad[0])
                    per = ("", "/s", "/s²")[unit]
                    raise ScenarioError(
                        f"trajectory: {symbol}_{i + 1} = {values[i]} "
                        f"{units[i][0]}{per} at t = {t:.4g} s on joint '{names[i]}': "
                        "not finite (an amplitude, frequency, ramp or knot "
                        "too large for double precision)"
                    )
            plant.SetPositions(context, q)
            plant.SetVelocities(context, v)
            tau = plant.CalcInverseDynamics(context, a, forces)
            bad = np.flatnonzero(~np.isfinite(tau))
            if bad.size:
                i = int(bad[0])
                raise ScenarioError(
                    f"trajectory: the torque the arm needs to follow it, "
                    f"τd_{i + 1} = {tau[i]} {units[i][1]} at t = {t:.4g} s on joint "
                    f"'{names[i]}' (qd' = {_largest(v)}, qd'' = {_largest(a)}), "
                    "is not finite: an amplitude, frequency, ramp or knot too "
                    "large for double precision"
                )


def check_initial_estimate_finite(
    field: str, theta: np.ndarray, theta_hat0: np.ndarray, Gamma: np.ndarray
) -> None:
    """Refuses a θ̂(0) (from ``field``) that is not finite or whose parameter
    term ½ θ̃(0)ᵀ Γ⁻¹ θ̃(0) against the nominal θ overflows."""
    with np.errstate(all="ignore"):
        if not np.all(np.isfinite(theta_hat0)):
            raise ScenarioError(f"{field}: θ̂(0) is not finite ({_largest(theta_hat0)})")
        error = theta - theta_hat0
        term = 0.5 * float(error @ (error / Gamma))
    if not np.isfinite(term):
        raise ScenarioError(
            f"{field}: θ̂(0) (largest entry {_largest(theta_hat0)}) puts V(0)'s "
            f"parameter term ½ θ̃ᵀ Γ⁻¹ θ̃ at {term}, past double precision: "
            "θ̂(0) is not an estimate of this arm"
        )


def _largest(values: np.ndarray) -> str:
    values = np.asarray(values, dtype=float)
    with np.errstate(all="ignore"):
        i = int(np.nanargmax(np.abs(values))) if np.any(~np.isnan(values)) else 0
    return f"{values[i]:.4g} at index {i}"
