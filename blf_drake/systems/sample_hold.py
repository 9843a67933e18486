"""Sample-and-hold: a signal read every T and held (a zero-order hold).

- :func:`check_period`: a sample period T, checked to be > 0;
- :class:`SampleAndHold`: y(t) = u(t_k) for t_k ≤ t < t_k + T, sampling at
  t = 0 as well;
- :class:`SampledTorqueController`: any controller without adaptation
  (computed torque, the CBF filter) followed by a :class:`SampleAndHold`
  on its ``generalized_force``.

The sampled adaptive controllers, whose estimate θ̂ is updated at the
samples too, are in :mod:`blf_drake.systems.sampled`.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
    System,
)


def check_period(period: float) -> float:
    """Returns ``period`` as a float, or raises ValueError unless it is > 0."""
    period = float(period)
    if not (np.isfinite(period) and period > 0.0):
        raise ValueError(f"sample_period = {period}: must be > 0 (seconds)")
    return period


class SampleAndHold(LeafSystem):
    """y(t) = u(t_k) for t_k ≤ t < t_k + T, t_k = k T (a zero-order hold).

    .. pydrake_system::

        name: SampleAndHold
        input_ports:
        - u
        output_ports:
        - y

    Drake's ``ZeroOrderHold`` does the same from its first sample on, but
    holds its initial state (zero) until then, and Drake's loggers publish
    at t = 0 before that first sample is taken: the log would show τ(0) = 0
    although τ(x(0)) is applied from t = 0. An initialization event here
    samples u at t = 0 as well.
    """

    def __init__(self, size: int, period: float):
        super().__init__()
        period = check_period(period)
        self._u = self.DeclareVectorInputPort("u", size)
        self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Sample)
        self.DeclareInitializationDiscreteUpdateEvent(self._Sample)
        self.DeclareVectorOutputPort(
            "y",
            BasicVector(size),
            lambda c, out: out.SetFromVector(c.get_discrete_state(0).get_value()),
            prerequisites_of_calc={self.xd_ticket()},
        )

    def _Sample(self, context: Context, discrete_state: DiscreteValues) -> None:
        discrete_state.set_value(0, self._u.Eval(context))


class SampledTorqueController(Diagram):
    """A controller's ``generalized_force`` through a :class:`SampleAndHold`.

    For controllers without adaptation (their τ is a function of the inputs):
    computed torque and the CBF filter. The inputs and
    ``estimated_parameters`` pass through; ``generalized_force`` is held.
    Only the hold reads the controller's τ, so the controller is evaluated
    once per sample (the QP of the CBF filter is solved once per sample).
    """

    def __init__(self, controller: System, period: float):
        super().__init__()
        builder = DiagramBuilder()
        builder.AddNamedSystem("continuous_controller", controller)
        torque = controller.GetOutputPort("generalized_force")
        hold = builder.AddNamedSystem("hold", SampleAndHold(torque.size(), period))
        builder.Connect(torque, hold.GetInputPort("u"))
        for name in ("estimated_state", "desired_state", "desired_acceleration"):
            builder.ExportInput(controller.GetInputPort(name), name)
        builder.ExportOutput(hold.GetOutputPort("y"), "generalized_force")
        builder.ExportOutput(
            controller.GetOutputPort("estimated_parameters"), "estimated_parameters"
        )
        builder.BuildInto(self)
