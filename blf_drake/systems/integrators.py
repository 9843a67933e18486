"""Which of Drake's integrators steps a closed loop, and its step budget.

:class:`IntegratorSettings` names a Drake integration scheme
(:func:`integration_schemes`), its accuracy and step, and the step budget of
one run (default :data:`DEFAULT_MAX_STEPS`); :func:`takes_fixed_steps` asks
Drake whether a scheme steps at a fixed size.

Drake's Simulator ends a step at every event, whatever the integrator's
step: the loggers' samples (every :data:`LOG_PERIOD`), noise and controller
samples, the changes of the true arm. A fixed step longer than the log
period was therefore cut to it (RK2 with a 0.04 s step took 1 ms steps);
:attr:`IntegratorSettings.log_period` logs a fixed-step run at a multiple
of its step instead, so that the step is the one taken.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    GetIntegrationSchemes,
    Simulator,
    SimulatorConfig,
)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator

#: The default step budget of one run (``simulator.max_steps``): 21x the
#: 23,545 steps of the paper's 20 s run; at the 0.2–0.3 ms a step measured
#: for a Python controller, a run that spends it takes 2–3 minutes.
DEFAULT_MAX_STEPS = 500_000
#: The loggers' sample period [s] (a fixed-step run: see IntegratorSettings).
LOG_PERIOD = 1e-3
#: The stability polynomial R(z) of Drake's explicit schemes, coefficients of
#: z⁰, z¹, …: a step h multiplies ẋ = λx by R(hλ) (measured on Drake's own
#: integrators in the tests: RK3 and Bogacki–Shampine propagate the third-
#: order solution, RK5 is Dormand–Prince's fifth-order one). Left out:
#: semi_explicit_euler (explicit Euler on a first-order system, another
#: region on q̈ = f(q, q̇)) and cenic.
STABILITY_POLYNOMIALS = {
    "explicit_euler": (1.0, 1.0),
    "runge_kutta2": (1.0, 1.0, 1 / 2),
    "runge_kutta3": (1.0, 1.0, 1 / 2, 1 / 6),
    "bogacki_shampine3": (1.0, 1.0, 1 / 2, 1 / 6),
    "runge_kutta5": (1.0, 1.0, 1 / 2, 1 / 6, 1 / 24, 1 / 120, 1 / 600),
}
#: Drake's implicit schemes: A-stable, their step is not limited by how fast
#: the loop is (only by the accuracy), at the cost of a Jacobian of the whole
#: diagram by finite differences (a Python controller has no AutoDiff).
IMPLICIT_SCHEMES = ("implicit_euler", "radau1", "radau3", "velocity_implicit_euler")


@dataclasses.dataclass
class IntegratorSettings:
    """Which of Drake's integrators steps the closed loop.

    ``scheme`` is a Drake ``SimulatorConfig.integration_scheme`` name
    (:func:`integration_schemes`); with ``error_control`` the step adapts
    to ``accuracy`` (up to ``max_step_size``), without it (or for a scheme
    without error control, such as RK2) every step is ``max_step_size``
    (:attr:`fixed_step`). A run stops after ``max_steps`` steps.
    """

    scheme: str = "runge_kutta3"
    accuracy: float = 1e-6
    max_step_size: float = 1e-3
    error_control: bool = True
    max_steps: int = DEFAULT_MAX_STEPS

    @property
    def fixed_step(self) -> bool:
        """Whether Drake steps at ``max_step_size`` (see :func:`takes_fixed_steps`)."""
        return takes_fixed_steps(self.scheme, self.error_control)

    @property
    def log_period(self) -> float:
        """The loggers' period: :data:`LOG_PERIOD`, or for a fixed step h the
        smallest multiple k h ≥ LOG_PERIOD (h itself if h ≥ LOG_PERIOD).

        Drake ends a step at every log sample; a period that is a multiple
        of h lets every step be h.
        """
        if not self.fixed_step:
            return LOG_PERIOD
        h = self.max_step_size
        # 1e-9: 1 ms / 0.1 ms is 10 up to rounding, not 11.
        return max(1, math.ceil(LOG_PERIOD / h - 1e-9)) * h

    def to_simulator_config(self) -> SimulatorConfig:
        return SimulatorConfig(
            integration_scheme=self.scheme,
            max_step_size=self.max_step_size,
            accuracy=self.accuracy,
            use_error_control=self.error_control,
            target_realtime_rate=0.0,
            publish_every_time_step=False,
        )


def stable_step(scheme: str, eigenvalues: np.ndarray) -> float | None:
    """The largest step h at which ``scheme`` keeps ẋ = A x stable, A having
    ``eigenvalues``: :func:`explicit_stable_step` of its stability polynomial,
    ``inf`` for an implicit scheme, None where it is not known (cenic,
    semi_explicit_euler)."""
    if scheme in IMPLICIT_SCHEMES:
        return math.inf
    polynomial = STABILITY_POLYNOMIALS.get(scheme)
    return None if polynomial is None else explicit_stable_step(eigenvalues, polynomial)


def explicit_stable_step(eigenvalues: np.ndarray, polynomial) -> float:
    """The largest h with |R(hλ)| ≤ 1 for every λ, R(z) = Σ polynomial[k] zᵏ.

    Per λ = |λ| φ, |R(u φ)|² − 1 is a real polynomial in u = h|λ| with a
    root at 0; the stable u run from 0 to its first root past which it is
    positive. 0 if some λ has none (Re λ > 0; for RK2 the imaginary axis);
    zero eigenvalues are skipped, ``inf`` if every one is zero.
    """
    a = np.asarray(polynomial, dtype=float)
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    scale = float(np.max(np.abs(lam), initial=0.0))
    # |R(λ̄)| = |R(λ)| (real coefficients): the upper half-plane; zeros skipped.
    lam = np.unique(np.where(lam.imag < 0, np.conj(lam), lam))
    lam = lam[np.abs(lam) > 1e-12 * scale]
    if len(lam) == 0:
        return math.inf
    size = np.abs(lam)
    b = a * (lam / size)[:, None] ** np.arange(len(a))
    # |R|² − 1 over u, lowest power first: one row per λ (degree 2d − 1).
    c = np.array([np.convolve(row, np.conj(row)).real[1:] for row in b])
    m = c.shape[1] - 1
    companion = np.zeros((len(lam), m, m))
    companion[:, 0, :] = -c[:, -2::-1] / c[:, -1:]
    companion[:, np.arange(1, m), np.arange(m - 1)] = 1.0
    roots = np.linalg.eigvals(companion)
    real = (roots.real > 0) & (np.abs(roots.imag) <= 1e-9 * np.abs(roots))
    edges = np.sort(np.where(real, roots.real, np.inf), axis=1)
    # Interval k runs from low[k] to high[k] (inf: padding past the roots).
    low = np.hstack([np.zeros((len(lam), 1)), edges])
    high = np.hstack([edges, np.full((len(lam), 1), np.inf)])
    inside = np.where(np.isfinite(high), 0.5 * (low + high), 2.0 * low + 1.0)
    inside = np.where(np.isfinite(low), inside, 0.0)
    value = np.zeros_like(inside)
    for k in range(c.shape[1] - 1, -1, -1):  # Horner, inside every interval
        value = value * inside + c[:, k : k + 1]
    # The first interval where |R| > 1 (u is scaled: the values are O(1)).
    unstable = (value > 1e-12) | ~np.isfinite(low)
    u = low[np.arange(len(lam)), np.argmax(unstable, axis=1)]
    return float(np.min(u / size))


def integration_schemes() -> list[str]:
    """The integrator names Drake's ``SimulatorConfig`` accepts (from Drake)."""
    return list(GetIntegrationSchemes())


@functools.cache
def takes_fixed_steps(scheme: str, error_control: bool) -> bool:
    """Whether Drake's integrator ``scheme`` takes fixed steps, asked of Drake.

    ``ApplySimulatorConfig`` puts an integrator without error control (RK2,
    explicit Euler…) in fixed-step mode whatever ``use_error_control``
    says; this applies the config to a small diagram and reads the mode.
    Raises ValueError listing the schemes for an unknown name.
    """
    schemes = integration_schemes()
    if scheme not in schemes:
        raise ValueError(
            f"simulator.integrator = '{scheme}': choose one of {', '.join(schemes)}"
        )
    builder = DiagramBuilder()
    state = builder.AddSystem(Integrator(1))
    source = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(source.get_output_port(), state.get_input_port())
    # CENIC looks for a MultibodyPlant named "plant".
    builder.AddNamedSystem("plant", MultibodyPlant(0.0)).Finalize()
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme=scheme, use_error_control=error_control),
        simulator,
    )
    return simulator.get_integrator().get_fixed_step_mode()
