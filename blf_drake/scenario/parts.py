"""The parts of a scenario checked against its arm: the trajectory (and its
knots file), the faults and the true arm, the baselines' gains."""

import dataclasses
import math
import typing
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.law.control_law import ControlGains
from blf_drake.model import limits
from blf_drake.model.arms import moving_body
from blf_drake.model.trajectories import DrakeTrajectory, SineRamp, cubic_through_knots
from blf_drake.model.true_arm import (
    TrueArm,
    damped_joints,
    true_theta_parts,
)
from blf_drake.scenario.excitation import EXCITATION_KEYS, changed_keys, make_excitation
from blf_drake.scenario.schema import (
    NOMINAL_FALLBACK_SCALE,
    TRAJECTORY_KINDS,
    ControllerConfig,
    FaultsConfig,
    ScenarioError,
    TrajectoryConfig,
)
from blf_drake.scenario.values import finite_number
from blf_drake.systems.barrier_filter import BarrierFilterGains
from blf_drake.systems.baselines import BASELINES, ComputedTorqueGains
from blf_drake.systems.faults import Faults
from blf_drake.systems.slotine_li import SlotineLiGains


def prepare_faults(f: FaultsConfig, plant: MultibodyPlant, vector) -> Faults:
    for key in ("noise_q", "noise_v"):
        if finite_number(f"faults.{key}", getattr(f, key)) < 0:
            raise ScenarioError(f"faults.{key} = {getattr(f, key)}: must be >= 0")
    period = finite_number("faults.noise_period", f.noise_period, positive=True)
    if f.noise_seed < 0:
        raise ScenarioError(
            f"faults.noise_seed = {f.noise_seed}: must be an integer >= 0"
        )
    if isinstance(f.torque_limit, str):
        limit = _model_torque_limit(f.torque_limit, plant)
    elif f.torque_limit:
        limit = vector("faults.torque_limit", f.torque_limit, plant.num_velocities())
    else:
        limit = ()
    return Faults(
        noise_q=float(f.noise_q),
        noise_v=float(f.noise_v),
        noise_period=period,
        noise_seed=int(f.noise_seed),
        torque_limit=tuple(float(x) for x in limit),
    )


def _model_torque_limit(value: str, plant: MultibodyPlant) -> np.ndarray:
    """``faults.torque_limit: model``: the model's effort limits, all given."""
    if value != "model":
        raise ScenarioError(
            f"faults.torque_limit = '{value}': give one limit per joint, or "
            "'model' for the model's effort limits"
        )
    effort = limits.effort_limits(plant)
    names = limits.velocity_joint_names(plant)
    missing = [names[i] for i in np.flatnonzero(~np.isfinite(effort))]
    if missing:
        raise ScenarioError(
            "faults.torque_limit = 'model': the model gives no effort limit for "
            f"joint {', '.join(repr(m) for m in missing)}; give the limits as a list"
        )
    return effort


def prepare_true_arm(
    f: FaultsConfig, plant: MultibodyPlant, duration: float, vector
) -> TrueArm:
    """faults.true_theta_scale and faults.payload, checked against the arm."""
    scale = f.true_theta_scale
    if scale:
        parts = true_theta_parts(plant)
        if len(scale) not in (1, parts.total):
            raise ScenarioError(
                f"faults.true_theta_scale = {scale}: give 1 value or {parts.total} "
                f"({parts.describe()})"
            )
        for i, value in enumerate(scale):
            finite_number(f"faults.true_theta_scale[{i}]", value, positive=True)
    payload = f.payload
    mass = finite_number("faults.payload.mass", payload.mass)
    if mass < 0:
        raise ScenarioError(f"faults.payload.mass = {payload.mass}: must be >= 0")
    time = finite_number("faults.payload.time", payload.time)
    if not 0.0 <= time <= duration:
        raise ScenarioError(
            f"faults.payload.time = {payload.time}: must be in [0, duration = "
            f"{duration:g}]"
        )
    position = vector("faults.payload.position", payload.position, 3, positive=False)
    if payload.body:
        try:
            moving_body(plant, payload.body)
        except KeyError as error:
            raise ScenarioError(f"faults.payload.body: {error.args[0]}") from None
    damping = f.true_damping
    if damping:
        joints = damped_joints(plant)
        if len(damping) != len(joints):
            raise ScenarioError(
                f"faults.true_damping = {damping}: give one value per joint with a "
                f"velocity ({len(joints)})"
            )
        for i, value in enumerate(damping):
            if finite_number(f"faults.true_damping[{i}]", value) < 0:
                raise ScenarioError(f"faults.true_damping[{i}] = {value}: must be >= 0")
    return TrueArm(
        theta_scale=tuple(float(x) for x in scale),
        payload_mass=mass,
        payload_time=time,
        payload_position=tuple(float(x) for x in position),
        damping=tuple(float(x) for x in damping),
        payload_body=payload.body,
    )


def nominal_model_scale(theta_hat0_scale: float) -> tuple[float, str]:
    """The scale of the wrong model of ``idc_nominal`` and ``cbf_qp``, and a note.

    The model is the arm with inertial parameters and damping × theta_hat0_scale
    (θ̂(0) of the adaptive designs); at scale 0 that model has no mass, so
    :data:`NOMINAL_FALLBACK_SCALE` is used instead and the note says so.
    """
    if theta_hat0_scale > 0:
        return theta_hat0_scale, ""
    if theta_hat0_scale == 0:
        return NOMINAL_FALLBACK_SCALE, (
            f"theta_hat0_scale = 0 would make a massless model: this design's "
            f"model has {NOMINAL_FALLBACK_SCALE:g} x the true inertial parameters "
            "and damping instead"
        )
    raise ScenarioError(
        f"theta_hat0_scale = {theta_hat0_scale}: idc_nominal and cbf_qp need a "
        "model scale > 0"
    )


def prepare_baselines(
    c: ControllerConfig, n: int, gains: ControlGains, theta_hat0_scale: float, vector
) -> tuple[dict[str, typing.Any], dict[str, str]]:
    """The gains of every baseline design listed, checked; notes per design."""
    result: dict[str, typing.Any] = {}
    notes: dict[str, str] = {}
    for name, d in c.designs.items():
        if name not in BASELINES:
            continue
        where = f"controller.designs.{name}"

        def gain(key, value, size=n, where=where, **kw):
            return vector(f"{where}.{key}", value, size, **kw)

        if name == "slotine_li":
            result[name] = SlotineLiGains(
                gain("Lambda", d.Lambda), gain("K", d.K), gains.Gamma
            )
            continue
        scale = 1.0
        if name in ("idc_nominal", "cbf_qp"):
            scale, notes[name] = nominal_model_scale(theta_hat0_scale)
        kp, kd = gain("kp", d.kp), gain("kd", d.kd)
        if name == "cbf_qp":
            margin = finite_number(f"{where}.cbf_margin", d.cbf_margin, positive=True)
            if margin > 1.0:
                raise ScenarioError(f"{where}.cbf_margin = {margin}: must be <= 1")
            poles = gain("cbf_poles", d.cbf_poles, 2)
            result[name] = BarrierFilterGains(
                kp, kd, (float(poles[0]), float(poles[1])), margin, scale
            )
            continue
        ki = (
            np.zeros(n)
            if not d.ki
            else gain("ki", d.ki, positive=False, nonnegative=True)
        )
        result[name] = ComputedTorqueGains(kp, kd, ki, scale)
    return result, notes


#: The largest knots file read (about 100,000 rows of a 7-dof arm): a
#: device such as /dev/zero, or a file of millions of rows, is refused.
MAX_KNOTS_FILE_BYTES = 16 * 2**20


def _read_knots_file(t: TrajectoryConfig, folder: str, n: int) -> TrajectoryConfig:
    """``t`` with its times and knots read from ``t.knots_file``: rows
    ``t, q_1, …, q_n``, ``#`` starts a comment. Errors name the file's line."""
    where = f"trajectory.knots_file = '{t.knots_file}'"
    path = Path(folder) / Path(t.knots_file).expanduser()
    if t.times or t.knots:
        raise ScenarioError(
            f"{where}: give either a knots file or times and knots, not both"
        )
    try:
        if path.is_file() and path.stat().st_size > MAX_KNOTS_FILE_BYTES:
            raise ScenarioError(
                f"{where}: {path} has {path.stat().st_size} bytes, more than the "
                f"{MAX_KNOTS_FILE_BYTES} a knots file may have"
            )
        if path.exists() and not path.is_file():
            raise ScenarioError(f"{where}: {path} is not a regular file")
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        reason = str(error).strip().splitlines()[0]
        raise ScenarioError(f"{where}: cannot read {path} ({reason})") from None
    rows, previous = [], -math.inf
    for number, line in enumerate(text.splitlines(), start=1):
        cells = line.split("#", 1)[0].strip()
        if not cells:
            continue
        at = f"{where}: line {number} of {path} ('{line.strip()}')"
        try:
            row = [float(cell) for cell in cells.split(",")]
        except ValueError:
            raise ScenarioError(f"{at}: not comma-separated numbers") from None
        if len(row) != n + 1:
            raise ScenarioError(
                f"{at}: has {len(row)} values; give t and {n} joint positions "
                f"({n + 1} values)"
            )
        if not all(math.isfinite(x) for x in row):
            raise ScenarioError(f"{at}: every value must be finite")
        if row[0] <= previous:
            raise ScenarioError(f"{at}: times must increase (previous {previous:g})")
        previous = row[0]
        rows.append(row)
    if len(rows) < 2:
        raise ScenarioError(f"{where}: {path} needs two or more rows of knots")
    return dataclasses.replace(
        t,
        knots_file="",
        times=[row[0] for row in rows],
        knots=[row[1:] for row in rows],
    )


def make_trajectory(
    t: TrajectoryConfig,
    n: int,
    vector,
    duration: float,
    folder: str = ".",
    plant: MultibodyPlant | None = None,
    start: list[float] | None = None,
):
    """The desired trajectory ``t`` describes, checked. ``plant`` and
    ``start`` (initial_state.q) are an excitation's only: it starts at rest
    at ``start`` (at ``t.offset`` for ``start=None``)."""
    if t.kind == "excitation":
        if plant is None:
            raise ValueError("an excitation trajectory needs the arm's plant")
        return make_excitation(t, n, vector, plant, start)
    for key in changed_keys(t, EXCITATION_KEYS):
        raise ScenarioError(
            f"trajectory.{key} = {getattr(t, key)}: a key of kind excitation; a "
            f"{t.kind} has none (it would be ignored)"
        )
    if t.kind == "sine_ramp":
        ignored = [key for key in ("times", "knots", "knots_file") if getattr(t, key)]
        if ignored:
            raise ScenarioError(
                f"trajectory.{ignored[0]}: a sine_ramp has none (it would be "
                "ignored); use kind: piecewise_polynomial for knots"
            )
        amplitude = vector("trajectory.amplitude", t.amplitude, n, positive=False)
        frequency = vector(
            "trajectory.frequency",
            t.frequency,
            1 if len(t.frequency) == 1 else n,
            positive=False,
        )
        finite_number("trajectory.ramp", t.ramp, positive=True)
        offset = vector(
            "trajectory.offset",
            t.offset,
            1 if len(t.offset) == 1 else n,
            positive=False,
        )
        return SineRamp(amplitude, frequency, t.ramp, offset)
    if t.kind == "piecewise_polynomial":
        if t.knots_file:
            t = _read_knots_file(t, folder, n)
        times = vector("trajectory.times", t.times, None, positive=False)
        if times.size < 2 or np.any(np.diff(times) <= 0):
            raise ScenarioError(
                f"trajectory.times = {t.times}: needs two or more increasing times"
            )
        knots = np.array(
            [
                vector(f"trajectory.knots[{i}]", row, n, positive=False)
                for i, row in enumerate(t.knots)
            ]
        )
        if len(knots) != times.size:
            raise ScenarioError(
                f"trajectory.knots has {len(knots)} rows; trajectory.times has "
                f"{times.size}"
            )
        if duration > times[-1]:
            raise ScenarioError(
                f"duration = {duration}: the trajectory's last knot is at "
                f"{times[-1]:g} s; the run must end by then"
            )
        return DrakeTrajectory(cubic_through_knots(times, knots))
    raise ScenarioError(
        f"trajectory.kind = '{t.kind}': choose one of {', '.join(TRAJECTORY_KINDS)}"
    )
