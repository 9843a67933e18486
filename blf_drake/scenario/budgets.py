"""The budgets of a run, checked before it starts: the steps its shortest
period forces, the memory of its logs and Yd table, and an integrator
accuracy that can resolve the smallest bound.

With error control, ``simulator.accuracy`` must be ≤
:data:`ACCURACY_PER_DELTA` × min Δ_i. Measured (the paper's arm, tan,
Δ_2 = 1e-6, 0.3 s, RK3): accuracy Δ crossed the bound (1.0026 Δ at
0.221 s); 0.1 Δ held at max |e_2| = 0.9998 Δ; 0.01 Δ and 0.001 Δ both at
0.9997 Δ (converged; 45k and 93k steps). The rule keeps a factor 10 below
the first converged accuracy; the paper's Δ = 0.1 at the default 1e-6 is
1e-5 Δ. A fixed step has no accuracy to check.
"""

import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.law.barriers import GAIN_DESIGNS
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.scenario.schema import Scenario, ScenarioError
from blf_drake.systems.faults import Faults
from blf_drake.systems.integrators import IntegratorSettings

#: With error control, simulator.accuracy must be at most this × min Δ_i.
ACCURACY_PER_DELTA = 1e-3


#: The grid of the Yd table (DesiredRegressorTable's default period) [s].
TABLE_PERIOD = 1e-3


_MEGABYTE = 1e6


def check_budgets(prepared: PreparedScenario, duration: float) -> None:
    """A run of ``prepared`` for ``duration`` within the scenario's budgets."""
    check_scenario_budgets(
        prepared.scenario,
        prepared.integrator,
        prepared.plant,
        len(prepared.gains.Gamma),
        duration,
        prepared.faults,
        prepared.sample_period,
    )


def log_values(plant: MultibodyPlant, num_parameters: int, analysis: bool) -> int:
    """The numbers a run logs per sample: the time and the signals that
    :func:`blf_drake.systems.diagram.ConnectClosedLoop` logs (with ``analysis``: e,
    r, Ke, V, V̇ too)."""
    n = plant.num_velocities()
    state = plant.num_positions() + n
    values = 1 + state + 2 * n + n + num_parameters  # t, x, (qd, qd'), τ, θ̂
    return values + (3 * n + 2 if analysis else 0)


def check_scenario_budgets(
    s: Scenario,
    integrator: IntegratorSettings,
    plant: MultibodyPlant,
    p: int,
    duration: float,
    faults: Faults,
    sample_period: float,
) -> None:
    """Refuses a run whose log and Yd table pass ``max_log_megabytes``, or
    whose shortest period forces more than ``max_steps`` steps.

    The log holds samples × values × 8 bytes (measured: a VectorLog's
    resident memory is its data); the table (N, 2, n p) doubles on its
    1 ms grid. Drake ends a step at every event, so the steps are at least
    duration / the shortest of max_step_size, the log period, the noise
    period (with noise) and the controller's sample period.
    """
    where = f"duration = {duration:g}"
    n = plant.num_velocities()
    gain_designs = [d for d in s.controller.designs if d in GAIN_DESIGNS]
    log_period = integrator.log_period
    if duration < log_period:
        raise ScenarioError(
            f"{where} s: shorter than the log period {log_period:g} s (the logs "
            f"and the Yd table sample every {log_period:g} s): give at least "
            f"{log_period:g} s"
        )
    samples = math.floor(duration / log_period + 1e-9) + 1
    values = log_values(plant, p, analysis=bool(gain_designs))
    log_mb = samples * values * 8 / _MEGABYTE
    table_mb = 0.0
    if gain_designs and s.simulator.desired_regressor == "table":
        rows = math.ceil(duration / TABLE_PERIOD - 1e-9) + 1
        table_mb = rows * 2 * n * p * 8 / _MEGABYTE
    budget = s.simulator.max_log_megabytes
    if log_mb + table_mb > budget:
        raise ScenarioError(
            f"{where}: the run would hold {log_mb + table_mb:.4g} MB, more than "
            f"simulator.max_log_megabytes = {budget:g} (its log: {samples:.4g} "
            f"samples every {log_period:g} s x {values} values x 8 bytes = "
            f"{log_mb:.4g} MB; its desired-regressor table: {table_mb:.4g} MB)"
        )
    period, cause = shortest_period(integrator, faults, sample_period, where)
    steps = duration / period
    if steps > integrator.max_steps:
        raise ScenarioError(
            f"{cause}; over duration = {duration:g} s that is {steps:.4g} steps, "
            f"more than simulator.max_steps = {integrator.max_steps}"
        )


def shortest_period(
    integrator: IntegratorSettings,
    faults: Faults,
    sample_period: float,
    where: str = "the run",
) -> tuple[float, str]:
    """The longest step a run can take, and why: the least of
    ``max_step_size``, the log period and the noise and controller sample
    periods (Drake ends a step at each of those events). ``where`` starts
    the log period's cause."""
    log_period = integrator.log_period
    h = integrator.max_step_size
    step = (
        f"a fixed step of {h:g} s" if integrator.fixed_step else f"steps of <= {h:g} s"
    )
    periods = [(h, f"simulator.max_step_size = {h:g}: {step}")]
    periods.append(
        (
            log_period,
            f"{where}: a step ends at every log sample (every {log_period:g} s)",
        )
    )
    if faults.noisy:
        periods.append(
            (
                faults.noise_period,
                f"faults.noise_period = {faults.noise_period:g}: a step ends at "
                "every noise sample",
            )
        )
    if sample_period > 0:
        periods.append(
            (
                sample_period,
                f"controller.sample_period = {sample_period:g}: a step ends at "
                "every controller sample",
            )
        )
    return min(periods, key=lambda item: item[0])


def check_accuracy(integrator: IntegratorSettings, Delta: np.ndarray) -> None:
    if integrator.fixed_step:
        return  # no error control: accuracy is not used
    i = int(np.argmin(Delta))
    limit = ACCURACY_PER_DELTA * Delta[i]
    if integrator.accuracy > limit:
        raise ScenarioError(
            f"simulator.accuracy = {integrator.accuracy:g} cannot resolve the "
            f"smallest bound controller.Delta[{i}] = {Delta[i]:g}: it must be <= "
            f"{ACCURACY_PER_DELTA:g} x min Delta = {limit:.3g}"
        )
