"""Excitations for identification, designed or given, checked against the
arm (:mod:`blf_drake.model.excitation` the series, :mod:`.excitation_search`
the search).

:func:`design_excitation` chooses the coefficients for a small condition
number of the base regressor stacked over one period (:func:`condition_number`;
W's columns scaled to unit norm first, so that a column's unit, kg or
kg·m² or N·m·s, and the size of its parameter do not decide it, only how
independent the columns are), starting at rest at a given pose and inside
the arm's limits: its position range less ``position_margin`` and
``speed_fraction`` of its velocity limits (:func:`excitation_bounds`). A
joint the model gives no limit gets a stand-in: the start ± π rad (± 0.5
m) and 2 rad/s (0.5 m/s). Designs are kept in-process by arm, start and
settings. :func:`excitation_from_coefficients` takes coefficients written
down (a design's, rerun without redesign).

Messages name the scenario's ``trajectory`` keys without the section name,
which the scenario's check adds.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import numbers
import threading

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

from blf_drake.model.batched_regressor import BatchedJointTorqueRegressor
from blf_drake.model.excitation import FourierExcitation, rest_constraints
from blf_drake.model.excitation_search import (
    CONDITION_SAMPLES,
    period_times,
    search,
)
from blf_drake.model.limits import joint_units, velocity_joint_names
from blf_drake.model.regressor import JointTorqueRegressor

#: Stand-ins for a limit the model does not give, by unit (rad, m): the
#: start ± this range, and this speed.
MISSING_POSITION_RANGE = {"rad": np.pi, "m": 0.5}
MISSING_SPEED = {"rad": 2.0, "m": 0.5}
#: The most harmonics designed (the optimisation's size grows as n L).
MAX_HARMONICS = 20
#: How near the rest constraints given coefficients must be, relative to
#: the size of their terms.
REST_TOLERANCE = 1e-6
#: Designs kept in-process (least recently used dropped first).
CACHE_SIZE = 32


@dataclasses.dataclass(frozen=True)
class ExcitationSettings:
    """``period`` T [s]; ``harmonics`` L (≥ 2: the rest constraints take
    two of each joint's 2L coefficients); the speed bound
    ``speed_fraction`` × each velocity limit; ``position_margin`` [rad or
    m] inside each position limit; ``seed`` of the random starts."""

    period: float = 10.0
    harmonics: int = 5
    speed_fraction: float = 0.5
    position_margin: float = 0.1
    seed: int = 0

    def __post_init__(self):
        # Messages name the scenario's keys (trajectory.<key>) without the
        # section, which the scenario's check adds.
        check_period(self.period)
        check_harmonics(self.harmonics)
        fraction = self.speed_fraction
        if not (_is_number(fraction) and 0.0 < fraction <= 1.0):
            raise ValueError(f"speed_fraction = {fraction}: must be in (0, 1]")
        margin = self.position_margin
        if not (_is_number(margin) and margin >= 0.0):
            raise ValueError(
                f"position_margin = {margin}: must be a finite number >= 0 (rad or m)"
            )
        if not (_is_integer(self.seed) and self.seed >= 0):
            raise ValueError(f"excitation_seed = {self.seed}: must be an integer >= 0")


def check_period(period) -> None:
    if not (_is_number(period) and period > 0.0):
        raise ValueError(f"period = {period}: must be a finite number > 0 (s)")


def check_harmonics(harmonics) -> None:
    if not (_is_integer(harmonics) and 2 <= harmonics <= MAX_HARMONICS):
        raise ValueError(
            f"harmonics = {harmonics}: must be an integer in [2, {MAX_HARMONICS}] "
            "(starting at rest takes 2 of each joint's 2L coefficients)"
        )


def _is_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)


def _is_integer(x) -> bool:
    return isinstance(x, numbers.Integral) and not isinstance(x, bool)


def excitation_bounds(
    plant: MultibodyPlant, start: np.ndarray, settings: ExcitationSettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, speed) the design keeps q and |q'| within: the model's
    limits, a missing one replaced by :data:`MISSING_POSITION_RANGE` about
    ``start`` or :data:`MISSING_SPEED`; then the margin and the fraction."""
    units = [unit for unit, _ in joint_units(plant)]
    low, high = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    reach = np.array([MISSING_POSITION_RANGE[u] for u in units])
    low = np.where(np.isfinite(low), low, start - reach)
    high = np.where(np.isfinite(high), high, start + reach)
    v_limit = np.minimum(
        -plant.GetVelocityLowerLimits(), plant.GetVelocityUpperLimits()
    )
    fallback = np.array([MISSING_SPEED[u] for u in units])
    speed = settings.speed_fraction * np.where(np.isfinite(v_limit), v_limit, fallback)
    margin = settings.position_margin
    return low + margin, high - margin, speed


def check_start(
    plant: MultibodyPlant, start, settings: ExcitationSettings, name: str = "start"
) -> np.ndarray:
    """``start`` (one per joint), refused unless strictly inside the range
    the design keeps q in (:func:`excitation_bounds`)."""
    start = np.asarray(start, dtype=float)
    lower, upper, speed = excitation_bounds(plant, start, settings)
    names, units = velocity_joint_names(plant), joint_units(plant)
    for i in np.flatnonzero(~(speed > 0)):
        raise ValueError(
            f"joint '{names[i]}' has a velocity limit of 0: an excitation cannot "
            "move it"
        )
    for i in np.flatnonzero(~((lower < start) & (start < upper))):
        raise ValueError(
            f"{name}[{i}] = {start[i]:.6g} {units[i][0]}: an excitation starts "
            f"there, which must be inside joint '{names[i]}''s range (its position "
            f"limits, or the start ± {MISSING_POSITION_RANGE[units[i][0]]:.4g} "
            f"{units[i][0]} where the model gives none) less position_margin = "
            f"{settings.position_margin:g}: ({lower[i]:.6g}, {upper[i]:.6g})"
        )
    return start


def design_excitation(
    plant: MultibodyPlant, start, settings: ExcitationSettings | None = None
) -> FourierExcitation:
    """The excitation of least cond(W̃) from ``start``, inside the limits;
    its ``condition_number`` set.

    Kept in-process by the arm (its kinematics, gravity and limits: all
    that W̃ and the limits depend on), ``start`` and ``settings``: preparing
    one scenario again designs nothing. Otherwise about 5 s on a 7-dof arm
    (two cores, quiet; threaded BLAS on a loaded machine takes longer),
    well under 1 s on the two-link arm.
    """
    settings = settings or ExcitationSettings()
    start = check_start(plant, start, settings)
    key = ("design", _arm_key(plant), start.tobytes(), settings)

    def make():
        regressor = JointTorqueRegressor(plant, base=True)
        bounds = excitation_bounds(plant, start, settings)
        coefficients = search(
            BatchedJointTorqueRegressor(regressor),
            start,
            settings.period,
            settings.harmonics,
            bounds,
            settings.seed,
        )
        return _with_condition(plant, coefficients, settings.period, start)

    coefficients, cond = _cached(key, make)
    trajectory = FourierExcitation(coefficients, settings.period, start)
    trajectory.condition_number = cond
    return trajectory


def excitation_from_coefficients(
    plant: MultibodyPlant, coefficients, period: float, start
) -> FourierExcitation:
    """An excitation of given coefficients (row i: a_i1..a_iL, b_i1..b_iL);
    its ``condition_number`` computed. Refused unless each row satisfies
    the rest constraints to :data:`REST_TOLERANCE` of the sum of its
    terms' sizes (coefficients written to 6 digits pass); the rows are then
    projected onto them, so that it starts at rest to rounding."""
    check_period(period)
    rows = np.array(coefficients, dtype=float, ndmin=2)
    n = plant.num_velocities()
    if rows.shape[0] != n or rows.shape[1] % 2:
        raise ValueError(
            f"coefficients: give {n} rows (one per joint) of 2L entries "
            f"(a_i1..a_iL, b_i1..b_iL), not {rows.shape[0]} rows of {rows.shape[1]}"
        )
    L = rows.shape[1] // 2
    check_harmonics(L)
    if not np.all(np.isfinite(rows)):
        raise ValueError("coefficients: every entry must be finite")
    C = rest_constraints(period, L)
    sums = ("a_i1 + … + a_iL", "1 b_i1 + … + L b_iL")
    primes = ("'", "''")
    for i, row in enumerate(rows):
        # Relative to the sum of the terms' sizes: values rounded to 6 digits pass.
        residual, size = C @ row, REST_TOLERANCE * (np.abs(C) @ np.abs(row))
        for k in np.flatnonzero(np.abs(residual) > size):
            value = residual[k] / (1.0 if k == 0 else 2.0 * np.pi / period)
            raise ValueError(
                f"coefficients[{i}]: {sums[k]} = {value:.3g}, must be 0 (an "
                f"excitation starts at rest: q_{i + 1}{primes[k]}(0) = 0)"
            )
    rows = rows - (np.linalg.pinv(C) @ (C @ rows.T)).T
    start = np.asarray(start, dtype=float)
    key = ("given", _arm_key(plant), start.tobytes(), rows.tobytes(), float(period))
    _, cond = _cached(key, lambda: _with_condition(plant, rows, period, start))
    trajectory = FourierExcitation(rows, period, start)
    trajectory.condition_number = cond
    return trajectory


def condition_number(plant: MultibodyPlant, trajectory: FourierExcitation) -> float:
    """cond of W = [Y_b(q(t_k), q'(t_k), q''(t_k))]_k with its columns scaled
    to unit norm, t_k = k T / K over one period, K = CONDITION_SAMPLES · L
    (inf where a column is zero: a motion that moves some parameter not at
    all identifies nothing of it)."""
    K = CONDITION_SAMPLES * trajectory.harmonics
    q, v, a = trajectory.Eval(period_times(trajectory.period, K))
    regressor = JointTorqueRegressor(plant, base=True)
    Y = BatchedJointTorqueRegressor(regressor).calc(q, v, a)
    W = Y.reshape(-1, regressor.num_parameters)
    norms = np.linalg.norm(W, axis=0)
    if not np.all(norms > 0):
        return math.inf  # a parameter this motion does not move at all
    return float(np.linalg.cond(W / norms))


def _with_condition(plant, coefficients, period, start):
    trajectory = FourierExcitation(coefficients, period, start)
    return coefficients, condition_number(plant, trajectory)


_CACHE: collections.OrderedDict = collections.OrderedDict()
_CACHE_LOCK = threading.Lock()


def _cached(key, make):
    """``make()``, kept under ``key`` (the last :data:`CACHE_SIZE` used).
    One lock: two threads asking for one design design it once."""
    with _CACHE_LOCK:
        if key not in _CACHE:
            _CACHE[key] = make()
            while len(_CACHE) > CACHE_SIZE:
                _CACHE.popitem(last=False)
        _CACHE.move_to_end(key)
        coefficients, cond = _CACHE[key]
    return coefficients.copy(), cond


def clear_cache() -> None:
    """Forgets every design (a test's way of timing or repeating one)."""
    with _CACHE_LOCK:
        _CACHE.clear()


def _arm_key(plant: MultibodyPlant) -> bytes:
    """What a design takes from the arm: gravity, every body's pose at two
    configurations (the kinematics: Y does not depend on the masses), the
    joints' units and limits."""
    context = plant.CreateDefaultContext()
    n = plant.num_positions()
    parts = [
        plant.gravity_field().gravity_vector(),
        plant.GetPositionLowerLimits(),
        plant.GetPositionUpperLimits(),
        plant.GetVelocityLowerLimits(),
        plant.GetVelocityUpperLimits(),
    ]
    for q in (np.zeros(n), np.linspace(-1.0, 1.3, n)):
        plant.SetPositions(context, q)
        parts += [
            plant.EvalBodyPoseInWorld(context, plant.get_body(BodyIndex(i)))
            .GetAsMatrix34()
            .ravel()
            for i in range(plant.num_bodies())
        ]
    numbers_ = np.round(np.concatenate(parts), 12)
    return numbers_.tobytes() + repr(joint_units(plant)).encode()
