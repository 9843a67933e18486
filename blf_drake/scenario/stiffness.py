"""Stiffness caught before the run: the steps a run will take, predicted
from the loop linearized along the trajectory, against its step budget.

However accurate it is asked to be, an error-controlled explicit integrator
(Drake's RK3, the default) cannot step past its stability region: on a loop
whose eigenvalues are λ its step settles at the largest stable one, h_s
(:func:`blf_drake.systems.integrators.stable_step`; h|λ| = 2.51 for RK3 on
the real axis). Drake also ends a step at every event, every h_e (the
shortest of ``max_step_size``, the log period, the noise and controller
sample periods: :func:`.budgets.shortest_period`). So a run of T seconds
takes about

    N = ∫₀ᵀ ⌈h_e / h_s(t)⌉ / h_e dt

steps, h_s(t) from the eigenvalues of the nominal arm under the law at
e = 0 at each of the designer's samples of the trajectory
(:mod:`.loop_rates`; for a sampled law, the arm alone with τ held), the
integral by the trapezoid rule over them. Where the accuracy, not
stability, sets the step (a loop that is not stiff), N is a floor (the
shipped scenarios take 1.18–1.27 N, measured; where stability sets it,
RK3 took 0.995–1.02 N on the stiff test arm); an implicit scheme (A-stable:
no h_s) and a fixed step take T / h_e, an implicit one at least that. The
baselines' laws are not linearized: their N is T / h_e.

:func:`check_steps` refuses (ScenarioError, one line with the cause and the
remedies) a run predicted to take more than ``simulator.max_steps``; above
:data:`WARN_FRACTION` of it :meth:`StepPrediction.warning` says so. It costs
the linearization once per prepared scenario (0.1–0.5 s on a 7-dof arm),
shared by scenarios prepared ``like`` it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from blf_drake.law.control_law import robust_gain
from blf_drake.model import limits
from blf_drake.scenario.budgets import shortest_period
from blf_drake.scenario.loop_rates import (
    LoopSamples,
    damping,
    linearized_matrix,
    spectral_radius,
)
from blf_drake.scenario.loop_rates import loop_samples as make_loop_samples
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.scenario.schema import ScenarioError
from blf_drake.systems.integrators import IMPLICIT_SCHEMES, stable_step

#: A prediction above this fraction of ``simulator.max_steps`` is warned of
#: (the UR3e's 84,000 steps, 45 s per design, are 17 % of the default).
WARN_FRACTION = 0.1
#: The implicit scheme the remedies name. Measured over 5 s on the
#: light-wristed 7-dof arm without drives (tests/models/light_wrist_arm.urdf;
#: a Jacobian by finite differences, as a Python controller has no
#: AutoDiff), against RK3's 1.2 million steps (rate 6.1e5 1/s, 509 s) and,
#: with Kr 60, 11.2 million predicted (5.7e6 1/s, the issue's Jaco):
#: radau3 6,241 steps in 9.4 s and 112,311 in 108 s, every premise held
#: (most of the second in the first 0.3 s, where it can stall: a 0.1 s run
#: took 77,000); implicit_euler 9,959 and 21,351 steps (14.5 s, 97.6 s),
#: first order, missing accurate_solution at accuracy 1e-6.
STIFF_SCHEME = "radau3"


@dataclasses.dataclass(frozen=True)
class StepPrediction:
    """The steps one design's run is predicted to take (module docstring).

    ``stable_step``: the least h_s along the trajectory (inf for an implicit
    scheme, None where it is not known: a baseline, cenic); ``stiff``:
    whether h_s, not the events, sets the step somewhere. ``mass_min``,
    ``mass_joint``: M(q)'s smallest eigenvalue along the trajectory and the
    joint its eigenvector moves most; ``drives``: whether the model has
    reflected rotor inertia; ``damping``: the largest Kr_i + kn ρ1² + ρ2.
    """

    design: str
    duration: float
    scheme: str
    fixed_step: bool
    budget: int
    steps: float
    event_period: float
    event_cause: str
    stable_step: float | None = None
    fastest_rate: float | None = None
    rate_time: float | None = None
    stiff: bool = False
    mass_min: float | None = None
    mass_joint: str = ""
    mass_unit: str = "kg·m²"
    drives: bool = False
    damping: float | None = None
    #: The fastest rate with the adaptation left out (θ̂ held): far below
    #: ``fastest_rate``, Γ makes the loop stiff, not M(q) against the gains.
    rate_without_adaptation: float | None = None

    @property
    def adaptation_stiff(self) -> bool:
        """Whether the adaptation (Γ Yd Ydᵀ against M), not the gains Kr,
        kn ρ², Ke(0) against M(q), sets the fastest rate."""
        return (
            self.rate_without_adaptation is not None
            and self.rate_without_adaptation < 0.5 * self.fastest_rate
        )

    @property
    def fraction(self) -> float:
        """The predicted steps over ``simulator.max_steps``."""
        return self.steps / self.budget

    @property
    def refused(self) -> bool:
        return self.steps > self.budget

    @property
    def warned(self) -> bool:
        return not self.refused and self.fraction > WARN_FRACTION

    @property
    def at_least(self) -> bool:
        """Whether :attr:`steps` is a floor only (the accuracy sets the step)."""
        return not self.fixed_step and not self.stiff

    def summary(self) -> str:
        """One line: the steps, the budget, what sets the step."""
        approx = "at least" if self.at_least else "about"
        text = (
            f"{self.design}: {approx} {_count(self.steps)} steps for "
            f"{self.duration:g} s ({self.fraction:.1%} of simulator.max_steps = "
            f"{self.budget}) with "
            f"{self.scheme}"
        )
        if self.stiff:
            text += (
                f": its largest stable step {_seconds(self.stable_step)} on the "
                f"loop's fastest rate {self.fastest_rate:.3g} 1/s (t = "
                f"{self.rate_time:.3g} s) sets the step"
            )
        else:
            text += f": {self.event_cause}"
            if self.fastest_rate is not None:
                text += f" (the loop's fastest rate {self.fastest_rate:.3g} 1/s"
                if self.stable_step is not None and math.isfinite(self.stable_step):
                    text += f", stable steps up to {_seconds(self.stable_step)}"
                text += ")"
        if (
            self.fixed_step
            and self.stable_step is not None
            and self.event_period > self.stable_step
        ):
            text += (
                f"; the fixed step {_seconds(self.event_period)} is past the "
                f"largest stable one, {_seconds(self.stable_step)}: expect the "
                "run to diverge"
            )
        return text

    def warning(self) -> str | None:
        """The warning for a prediction above :data:`WARN_FRACTION` of the
        budget (None below it, and for a refused one: :meth:`refusal`)."""
        if not self.warned:
            return None
        return self.summary() + (
            f". {self._cause()} To run faster: {self._remedies()}" if self.stiff else ""
        )

    def refusal(self) -> str:
        """The refusal, one line: the steps, the cause, the remedies."""
        head = (
            f"design {self.design}: a run of {self.duration:g} s would take about "
            f"{_count(self.steps)} steps, more than simulator.max_steps = "
            f"{self.budget} (--max-steps)"
        )
        if not self.stiff:
            return f"{head}: {self.event_cause}"
        return (
            f"{head}: the loop is stiff. Linearized along the trajectory its "
            f"fastest rate is {self.fastest_rate:.3g} 1/s (t = {self.rate_time:.3g} s) "
            f"and {self.scheme} (explicit) steps at most "
            f"{_seconds(self.stable_step)}, its largest stable step there. "
            f"{self._cause()} Remedies: {self._remedies()}"
        )

    def _cause(self) -> str:
        if self.adaptation_stiff:
            return (
                "Cause: the adaptation: with θ̂ held the loop's fastest rate is "
                f"{self.rate_without_adaptation:.3g} 1/s, so Γ Yd Ydᵀ against M(q) "
                "sets it."
            )
        drives = (
            "the model has drives"
            if self.drives
            else "the model has no drives, so no reflected rotor inertia adds to it"
        )
        return (
            f"Cause: M(q)'s smallest eigenvalue along the trajectory is "
            f"{self.mass_min:.3g} {self.mass_unit} (joint '{self.mass_joint}'; "
            f"{drives}) against the law's damping Kr + kn ρ1² + ρ2 = "
            f"{self.damping:.3g} (their ratio {self.damping / self.mass_min:.3g} 1/s)."
        )

    def _remedies(self) -> str:
        remedies = []
        # To within the budget (refused), or under the warning (warned).
        factor = self.fraction / (1.0 if self.refused else WARN_FRACTION)
        if self.adaptation_stiff:
            remedies.append(
                f"a smaller controller.Gamma (the loop must be about {factor:.2g} "
                "times slower)"
            )
        else:
            if not self.drives:
                remedies.append(
                    "the joints' drives in the model (<drake:rotor_inertia> and "
                    "<drake:gear_ratio> in each URDF <transmission><actuator>, or in "
                    "the SDF joint: Drake adds rotor_inertia × gear_ratio² to M(q))"
                )
            remedies.append(
                f"gains about {factor:.2g} times smaller (Kr, kn, ρ and Ke(0): the "
                "fast rate grows with them)"
            )
        if self.scheme not in IMPLICIT_SCHEMES:
            remedies.append(
                f"an implicit integrator, simulator: {{integrator: {STIFF_SCHEME}}} "
                "(A-stable: the accuracy, not the rate, sets its step; measured in "
                "the README's 'Your own arm')"
            )
        remedies.append(
            f"or a budget above {_count(self.steps)} steps (--max-steps N or "
            "simulator.max_steps)"
        )
        return "; ".join(remedies)


def _count(steps: float) -> str:
    """A predicted count: 12,100 or 1.2 million (3 significant digits)."""
    if steps >= 1e6:
        return f"{steps / 1e6:.3g} million"
    return f"{float(f'{steps:.3g}'):,.0f}"


def _seconds(value: float) -> str:
    """A step in the unit that reads best (3 significant digits)."""
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if value >= scale:
            return f"{value / scale:.3g} {unit}"
    return f"{value * 1e9:.3g} ns"


def loop_samples(prepared: PreparedScenario) -> LoopSamples | None:
    """The loop's samples along the trajectory (:func:`.loop_rates.loop_samples`),
    made once per prepared scenario; None where the regressor does not
    reproduce the arm (no linearization to predict from)."""
    cache = prepared._loop_rates
    if "samples" not in cache:
        try:
            cache["samples"] = make_loop_samples(prepared)
        except ScenarioError:
            cache["samples"] = None
    return cache["samples"]


def _stable_steps(
    prepared: PreparedScenario, design: str, samples: LoopSamples
) -> tuple[np.ndarray | None, np.ndarray]:
    """h_s at each sample for the scenario's integrator (None: not known),
    and the loop's fastest rate max |λ| there.

    Only the decaying modes (Re λ < 0) bound an integrator's step: a
    growing one (the arm alone about a pose gravity tips it from) is
    followed at the step its accuracy needs."""
    scheme = prepared.integrator.scheme
    sampled = prepared.sample_period > 0
    Ke0 = prepared.designs[design].gain_at_zero()
    key = (scheme, sampled, None if sampled else Ke0.tobytes())
    cache = prepared._loop_rates.setdefault("stable_steps", {})
    if key not in cache:
        eigenvalues = _eigenvalues(prepared, samples, None if sampled else Ke0)
        steps = [stable_step(scheme, lam[lam.real < 0]) for lam in eigenvalues]
        rates = np.array([np.max(np.abs(lam)) for lam in eigenvalues])
        cache[key] = (None if None in steps else np.array(steps), rates)
    return cache[key]


def _eigenvalues(prepared, samples: LoopSamples, Ke0) -> list[np.ndarray]:
    """Per sample, the loop's eigenvalues under the law with Ke(0) = ``Ke0``
    (None: the sampled law, the arm alone with τ held)."""
    if Ke0 is None:
        return [np.linalg.eigvals(arm) for arm in samples.arm]
    g = prepared.gains
    D = damping(g.Kr, robust_gain(g, np.zeros(len(g.alpha))))
    return [
        np.linalg.eigvals(linearized_matrix(M, Ys, arm, D, Ke0, g.alpha))
        for M, Ys, arm in zip(samples.M, samples.Ys, samples.arm, strict=True)
    ]


def predict_steps(
    prepared: PreparedScenario, design: str, duration: float | None = None
) -> StepPrediction:
    """The steps a run of ``design`` for ``duration`` (default: the
    scenario's) is predicted to take (module docstring)."""
    s, integrator = prepared.scenario, prepared.integrator
    duration = s.duration if duration is None else float(duration)
    h_e, cause = shortest_period(
        integrator, prepared.faults, prepared.sample_period, f"duration = {duration:g}"
    )
    prediction = StepPrediction(
        design=design,
        duration=duration,
        scheme=integrator.scheme,
        fixed_step=integrator.fixed_step,
        budget=integrator.max_steps,
        steps=duration / h_e,
        event_period=h_e,
        event_cause=cause,
    )
    samples = loop_samples(prepared) if design in prepared.designs else None
    if samples is None:
        return prediction
    h_s, rates = _stable_steps(prepared, design, samples)
    # The samples the run reaches (and the one after its end).
    reached = np.arange(min(np.searchsorted(samples.times, duration) + 1, len(rates)))
    fastest = int(reached[np.argmax(rates[reached])])
    facts = dict(
        fastest_rate=float(rates[fastest]),
        rate_time=float(samples.times[fastest]),
        **_model_facts(prepared, samples),
    )
    if h_s is None:
        return dataclasses.replace(prediction, **facts)
    facts["stable_step"] = float(np.min(h_s[reached]))
    if integrator.fixed_step or not np.any(h_s[reached] < h_e):
        return dataclasses.replace(prediction, **facts)
    if prepared.sample_period <= 0:
        facts["rate_without_adaptation"] = _rate_without_adaptation(
            prepared, design, samples, fastest
        )
    # Steps per second: ⌈h_e / h_s⌉ in every event period (h_s ≥ 1 fs).
    per_second = np.ceil(h_e / np.clip(h_s, 1e-15, h_e) * (1.0 - 1e-9)) / h_e
    grid = np.linspace(0.0, duration, 4 * len(samples.times) + 1)
    rate = np.interp(grid, samples.times, per_second)
    steps = float(np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(grid)))
    return dataclasses.replace(
        prediction, steps=max(steps, duration / h_e), stiff=True, **facts
    )


def _rate_without_adaptation(prepared, design: str, samples: LoopSamples, k: int):
    """The loop's fastest rate at sample ``k`` with θ̂ held (no Yd θ̃ block)."""
    g = prepared.gains
    D = damping(g.Kr, robust_gain(g, np.zeros(len(g.alpha))))
    Ys = samples.Ys[k][:, :0]
    A = linearized_matrix(
        samples.M[k],
        Ys,
        samples.arm[k],
        D,
        prepared.designs[design].gain_at_zero(),
        g.alpha,
    )
    return spectral_radius(A)


def _model_facts(prepared: PreparedScenario, samples: LoopSamples) -> dict:
    """M(q)'s smallest eigenvalue along the trajectory and its joint, whether
    the model has drives, and the law's largest damping."""
    plant = prepared.plant
    values = [np.linalg.eigh(M) for M in samples.M]
    k = int(np.argmin([w[0] for w, _ in values]))
    w, V = values[k]
    i = int(np.argmax(np.abs(V[:, 0])))
    drives = any(
        plant.get_joint_actuator(a).default_reflected_inertia() > 0
        for a in plant.GetJointActuatorIndices()
    )
    g = prepared.gains
    D = np.diag(damping(g.Kr, robust_gain(g, np.zeros(len(g.alpha)))))
    return dict(
        mass_min=float(w[0]),
        mass_joint=limits.velocity_joint_names(plant)[i],
        mass_unit="kg" if limits.joint_units(plant)[i][0] == "m" else "kg·m²",
        drives=drives,
        damping=float(np.max(D)),
    )


def check_steps(
    prepared: PreparedScenario,
    duration: float | None = None,
    designs: list[str] | None = None,
) -> list[StepPrediction]:
    """The predictions of ``designs`` (default: every design) for
    ``duration``; raises ScenarioError (:meth:`StepPrediction.refusal`) for
    the one furthest past ``simulator.max_steps``, if any is."""
    names = prepared.design_names if designs is None else designs
    predictions = [predict_steps(prepared, name, duration) for name in names]
    refused = [p for p in predictions if p.refused]
    if refused:
        raise ScenarioError(max(refused, key=lambda p: p.steps).refusal())
    return predictions
