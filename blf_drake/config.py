"""Scenario files: the schema (a contract) and loading.

A scenario is YAML loaded into the dataclasses below with Drake's
``yaml_load_typed``; unknown keys are errors. Shipped scenarios live in the
package (``blf_drake/scenarios``) and are found by name (``paper``) or by
path. :func:`parse_scenario` checks keys and shapes; the values are checked
against the arm by :func:`blf_drake.scenario.prepare`. Errors are
:class:`ScenarioError`, naming the field and its value.
"""

# No `from __future__ import annotations` here: Drake's yaml_load_typed reads
# dataclass field types, which must stay real types, not strings.

import dataclasses
import importlib.resources
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_data, yaml_load_typed
from pydrake.multibody.parsing import ModelDirective, ModelDirectives

from blf_drake.arms import ArmSource
from blf_drake.barriers import GAIN_DESIGNS

REGRESSORS = ("paper", "automatic", "automatic_base")
DESIRED_REGRESSORS = ("table", "online")
TRAJECTORY_KINDS = ("sine_ramp", "piecewise_polynomial")
#: Trajectory keys that take one number for all joints as well as a list.
SCALAR_OR_LIST = ("frequency", "offset")
#: The keys of one Drake ModelDirective (each entry has exactly one), and
#: their types.
DIRECTIVE_KEYS = {f.name: f.type for f in ModelDirective.__fields__}


class ScenarioError(ValueError):
    """A scenario that cannot run, with the field and value at fault."""


@dataclasses.dataclass
class TrajectoryConfig:
    """``sine_ramp``: qd_i = o_i + a_i sin(w_i t)(1 − exp(−b t³)), w in
    rad/s (one value or one per joint), b = ``ramp`` in 1/s³, o =
    ``offset`` the pose it moves about (one value or one per joint; 0).
    ``piecewise_polynomial``: a C² cubic through ``knots`` (one row of n
    positions per entry of ``times``) with zero end velocities, or through
    the rows ``t, q_1, …, q_n`` of the CSV file ``knots_file`` (a path
    relative to the scenario file; ``#`` starts a comment). qd'' is then
    continuous, as the desired regressor in τ needs; the run must end by
    the last knot."""

    kind: str = "sine_ramp"
    amplitude: list[float] = dataclasses.field(default_factory=list)
    frequency: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    ramp: float = 0.3
    offset: list[float] = dataclasses.field(default_factory=lambda: [0.0])
    times: list[float] = dataclasses.field(default_factory=list)
    knots: list[list[float]] = dataclasses.field(default_factory=list)
    knots_file: str = ""


@dataclasses.dataclass
class InitialStateConfig:
    q: list[float] = dataclasses.field(default_factory=list)
    v: list[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class DesignConfig:
    """The gains of one design; which keys apply depends on the design.

    ``log``, ``tan``, ``const``: ``k``. ``idc_exact``, ``idc_nominal``
    (computed torque): ``kp``, ``kd`` and optionally ``ki``. ``slotine_li``:
    ``Lambda``, ``K`` (its Γ is ``controller.Gamma``). ``cbf_qp``: ``kp``,
    ``kd`` of its nominal law, ``cbf_poles`` [p1, p2] > 0 and ``cbf_margin``
    in (0, 1]. See :mod:`blf_drake.baselines`.
    """

    k: list[float] = dataclasses.field(default_factory=list)
    kp: list[float] = dataclasses.field(default_factory=list)
    kd: list[float] = dataclasses.field(default_factory=list)
    ki: list[float] = dataclasses.field(default_factory=list)
    Lambda: list[float] = dataclasses.field(default_factory=list)
    K: list[float] = dataclasses.field(default_factory=list)
    cbf_poles: list[float] = dataclasses.field(default_factory=list)
    cbf_margin: float = 1.0


#: The keys of DesignConfig each design uses (others must keep their default).
DESIGN_KEYS = {
    **{name: ("k",) for name in GAIN_DESIGNS},
    "idc_exact": ("kp", "kd", "ki"),
    "idc_nominal": ("kp", "kd", "ki"),
    "slotine_li": ("Lambda", "K"),
    "cbf_qp": ("kp", "kd", "cbf_poles", "cbf_margin"),
}
#: The model scale of ``idc_nominal`` and ``cbf_qp`` where theta_hat0_scale is 0.
NOMINAL_FALLBACK_SCALE = 0.5


@dataclasses.dataclass
class ControllerConfig:
    """Gains of the law; ``Gamma`` has p entries, or one for all."""

    alpha: list[float] = dataclasses.field(default_factory=list)
    Kr: list[float] = dataclasses.field(default_factory=list)
    Delta: list[float] = dataclasses.field(default_factory=list)
    Gamma: list[float] = dataclasses.field(default_factory=list)
    kn: float = 1.0
    rho1: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    rho2: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    designs: dict[str, DesignConfig] = dataclasses.field(default_factory=dict)
    #: 'auto': estimate constant ρ1, ρ2 from the model (rho1, rho2 ignored)
    #: over |e_i| < Δ_i and ‖r‖ ≤ rho_r_max, scaled by rho_margin.
    rho: str = ""
    rho_r_max: float = 1.0
    rho_margin: float = 1.5
    #: Seconds between samples of a digital controller (τ held in between,
    #: θ̂ updated at the samples); 0: the continuous-time law.
    sample_period: float = 0.0


@dataclasses.dataclass
class SimulatorSettingsConfig:
    """Optional; defaults are error-controlled RK3 at accuracy 1e-6."""

    integrator: str = "runge_kutta3"
    accuracy: float = 1e-6
    max_step_size: float = 1e-3
    error_control: bool = True
    #: 'table': Yd precomputed along the desired trajectory (cubic Hermite on
    #: a 1 ms grid, ~1e-12 relative); 'online': Yd computed at every step.
    desired_regressor: str = "table"


@dataclasses.dataclass
class PayloadConfig:
    """A point mass ``mass`` [kg] fixed to the last moving body at ``time``
    [s], at ``position`` [m] in that body's frame (mass 0: no payload)."""

    mass: float = 0.0
    time: float = 0.0
    position: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclasses.dataclass
class FaultsConfig:
    """Optional; the defaults are no fault. See :mod:`blf_drake.faults`.

    ``torque_limit``: |τ_i| ≤ limit_i (one per joint; empty: none; the
    string ``model``: the model's effort limits).
    ``noise_q``, ``noise_v``: standard deviations of Gaussian noise on the
    measured q [rad] and v [rad/s], a new sample every ``noise_period`` s,
    drawn from stream ``noise_seed``.

    The true arm may differ from the nominal one the controller starts from
    (θ̂(0) = theta_hat0_scale × nominal θ; its analysis uses the true arm):
    ``true_theta_scale``: empty, the nominal arm; one value s > 0, every
    moving body's mass and rotational inertia, every joint's damping and
    every actuator's rotor inertia × s (centres of mass and gear ratios
    kept, so θ = s θ_nominal); or one value per moving body (in the plant's
    body order), then one per joint with a velocity (its damping), then one
    per actuator with a reflected inertia (its rotor inertia; an arm without
    drives has none). ``payload``: see :class:`PayloadConfig`, applied after
    the scaling.
    """

    torque_limit: list[float] | str = dataclasses.field(default_factory=list)
    noise_q: float = 0.0
    noise_v: float = 0.0
    noise_period: float = 1e-3
    noise_seed: int = 0
    true_theta_scale: list[float] = dataclasses.field(default_factory=list)
    payload: PayloadConfig = dataclasses.field(default_factory=PayloadConfig)


@dataclasses.dataclass
class SweepConfig:
    """Optional: what each run of a Monte Carlo sweep draws (uniformly).

    ``initial_error``: e_i(0) drawn in ±initial_error · Δ_i (a fraction, in
    [0, 1); default 0.9; 0: the file's initial state). ``theta_hat0_scale``:
    [low, high] for θ̂(0) = scale θ (empty: the file's). With noise, every
    run draws its own noise stream. ``true_theta_spread``: every moving
    body's mass and rotational inertia, every joint's damping and every
    rotor inertia (of the actuators that have one) are scaled by its own
    draw in [1 − spread, 1 + spread] (in [0, 1); default 0.5,
    ±50 %; 0: the file's ``faults.true_theta_scale``), recorded as the run's
    ``true_theta_scale``. See :mod:`blf_drake.sweep`.
    """

    initial_error: float = 0.9
    theta_hat0_scale: list[float] = dataclasses.field(default_factory=list)
    true_theta_spread: float = 0.5


@dataclasses.dataclass
class Scenario:
    """A scenario file. The arm is either ``arm`` (a shipped model name or a
    model file, relative to the scenario file) or ``directives`` (Drake
    ``ModelDirective`` entries, as in Drake's scenario files), with an
    optional ``package_map`` {package name: folder relative to the scenario
    file}; see :class:`blf_drake.arms.ArmSource`."""

    arm: str = ""
    directives: list[ModelDirective] = dataclasses.field(default_factory=list)
    package_map: dict[str, str] = dataclasses.field(default_factory=dict)
    regressor: str = "paper"
    duration: float = 10.0
    trajectory: TrajectoryConfig = dataclasses.field(default_factory=TrajectoryConfig)
    initial_state: InitialStateConfig = dataclasses.field(
        default_factory=InitialStateConfig
    )
    theta_hat0_scale: float = 0.0
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    simulator: SimulatorSettingsConfig = dataclasses.field(
        default_factory=SimulatorSettingsConfig
    )
    faults: FaultsConfig = dataclasses.field(default_factory=FaultsConfig)
    sweep: SweepConfig = dataclasses.field(default_factory=SweepConfig)
    #: Where the scenario came from (not YAML keys): its name, and the
    #: folder that relative paths in it start from.
    name: str = dataclasses.field(default="", metadata={"yaml": False})
    folder: str = dataclasses.field(default=".", metadata={"yaml": False})

    def arm_source(self) -> ArmSource:
        """Where the arm comes from, relative paths starting at the file's folder."""
        return ArmSource(self.arm, self.directives, self.package_map, self.folder)

    # Drake's ModelDirective does not pickle (a sweep sends scenarios to
    # worker processes): the directives travel as their YAML.
    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["directives"] = yaml_dump_typed(
            ModelDirectives(directives=self.directives)
        )
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        state["directives"] = yaml_load_typed(
            schema=ModelDirectives, data=state["directives"]
        ).directives
        self.__dict__.update(state)


# ---------------------------------------------------------------- loading


def shipped_scenarios() -> list[str]:
    folder = importlib.resources.files("blf_drake.scenarios")
    return sorted(
        Path(f.name).stem for f in folder.iterdir() if f.name.endswith(".yaml")
    )


def find_scenario(name_or_path: str) -> Path:
    candidate = (
        importlib.resources.files("blf_drake.scenarios") / f"{name_or_path}.yaml"
    )
    if candidate.is_file():
        return Path(str(candidate))
    path = Path(name_or_path).expanduser()
    if not path.is_file():
        raise ScenarioError(
            f"scenario '{name_or_path}': no such file nor shipped scenario "
            f"({', '.join(shipped_scenarios())})"
        )
    return path


def load_scenario(name_or_path: str) -> Scenario:
    """Loads a shipped scenario by name, or a scenario file by path."""
    path = find_scenario(name_or_path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ScenarioError(
            f"scenario '{name_or_path}': unreadable ({error})"
        ) from None
    scenario = parse_scenario(text)
    scenario.name = path.stem
    scenario.folder = str(path.parent)
    return scenario


def parse_scenario(text: str) -> Scenario:
    """Parses scenario YAML text; checks keys and shapes, not values."""
    try:
        raw = yaml_load_data(text)
    except Exception as error:
        first = str(error).strip().splitlines()[0]
        raise ScenarioError(f"scenario is not valid YAML: {first}") from None
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario must be a mapping of keys, not {raw!r}")
    _check_shape(Scenario, raw, "")
    # One frequency or offset for all joints may be written as a plain number.
    trajectory = raw.get("trajectory", {})
    for key in SCALAR_OR_LIST:
        if isinstance(trajectory.get(key), int | float):
            trajectory[key] = [trajectory[key]]
    try:
        # (Key order is kept: designs run and print in the order written.)
        return yaml_load_typed(
            schema=Scenario, data=yaml.safe_dump(raw, sort_keys=False)
        )
    except Exception as error:  # a type the shape check let through
        first = str(error).strip().splitlines()[0]
        raise ScenarioError(f"scenario: {first}") from None


def yaml_fields(schema) -> dict[str, typing.Any]:
    hints = typing.get_type_hints(schema)
    return {
        f.name: hints[f.name]
        for f in dataclasses.fields(schema)
        if f.metadata.get("yaml", True)
    }


def _check_shape(schema, raw, path: str) -> None:
    """Unknown keys, and lists or mappings where numbers belong (and back)."""
    fields = yaml_fields(schema)
    for key, value in raw.items():
        where = f"{path}{key}"
        if key not in fields:
            raise ScenarioError(
                f"unknown key '{where}' (known here: {', '.join(fields)})"
            )
        _check_value(fields[key], value, where)


def _check_drake_keys(kind, value, where: str) -> None:
    """Unknown keys in a directive's mapping (Drake's own types check values)."""
    # A directive's field is typing.Optional[AddModel] and the like.
    kind = next((k for k in typing.get_args(kind) if hasattr(k, "__fields__")), kind)
    if not hasattr(kind, "__fields__"):
        return
    if not isinstance(value, dict):
        raise ScenarioError(f"{where} = {value!r}: must be a mapping of keys")
    known = [f.name for f in kind.__fields__]
    for key in value:
        if key not in known:
            raise ScenarioError(
                f"unknown key '{where}.{key}' (known here: {', '.join(known)})"
            )


def _check_value(kind, value, where: str) -> None:
    origin = typing.get_origin(kind)
    if origin is types.UnionType:
        errors = []
        for option in typing.get_args(kind):
            try:
                _check_value(option, value, where)
                return
            except ScenarioError as error:
                errors.append(str(error).removeprefix(f"{where} = {value!r}: "))
        raise ScenarioError(f"{where} = {value!r}: {' or '.join(errors)}")
    if kind is ModelDirective:
        if not isinstance(value, dict) or len(value) != 1:
            raise ScenarioError(
                f"{where} = {value!r}: must be one directive, a mapping with one of "
                f"the keys {', '.join(DIRECTIVE_KEYS)}"
            )
        (key,) = value
        if key not in DIRECTIVE_KEYS:
            raise ScenarioError(
                f"{where}: unknown directive '{key}' (known: "
                f"{', '.join(DIRECTIVE_KEYS)})"
            )
        _check_drake_keys(DIRECTIVE_KEYS[key], value[key], f"{where}.{key}")
    elif dataclasses.is_dataclass(kind):
        if not isinstance(value, dict):
            raise ScenarioError(f"{where} = {value!r}: must be a mapping of keys")
        _check_shape(kind, value, where + ".")
    elif origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where} = {value!r}: must be a mapping")
        item_kind = typing.get_args(kind)[1]
        for key, item in value.items():
            _check_value(item_kind, item, f"{where}.{key}")
    elif origin is list:
        item_kind = typing.get_args(kind)[0]
        if where.endswith(SCALAR_OR_LIST) and isinstance(value, int | float):
            return
        if not isinstance(value, list):
            raise ScenarioError(f"{where} = {value!r}: must be a list")
        for i, item in enumerate(value):
            _check_value(item_kind, item, f"{where}[{i}]")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise ScenarioError(f"{where} = {value!r}: must be a number")
        if isinstance(value, str):  # YAML 1.1 reads 1e-4 (no dot) as a string
            try:
                float(value)
            except ValueError:
                raise ScenarioError(f"{where} = {value!r}: must be a number") from None
    elif kind is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where} = {value!r}: must be true or false")
    elif kind is str and not isinstance(value, str):
        raise ScenarioError(f"{where} = {value!r}: must be a string")
