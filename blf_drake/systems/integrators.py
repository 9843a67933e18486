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
