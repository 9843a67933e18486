"""A desired trajectory as a Drake source of qd, qd' and qd''."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from blf_drake.model.trajectories import DesiredTrajectory


class DesiredTrajectorySource(LeafSystem):
    """Outputs a desired trajectory for the controller.

    .. pydrake_system::

        name: DesiredTrajectorySource
        output_ports:
        - desired_state
        - desired_acceleration

    ``desired_state`` is (qd, qd'), ``desired_acceleration`` is qd''.
    """

    def __init__(self, trajectory: DesiredTrajectory):
        super().__init__()
        self._trajectory = trajectory
        n = trajectory.num_joints
        # One evaluation per time, shared by both ports: (xd, qd'') with
        # xd = (qd, qd') in one array. A trajectory is a function of time
        # alone, so the last time's sample serves any context at that time:
        # an explicit Runge–Kutta step's last stage and the next step's
        # first are at the same time, and the barrier monitor reads it once
        # more between them (a third of the evaluations under RK3).
        self._last: tuple[float, tuple[np.ndarray, np.ndarray]] | None = None
        self._sample = self.DeclareCacheEntry(
            "desired trajectory sample",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(None),
                calc=lambda context, value: value.set_value(
                    self._Sample(context.get_time())
                ),
            ),
            prerequisites_of_calc={self.time_ticket()},
        )
        sample = {self._sample.ticket()}
        self.DeclareVectorOutputPort(
            "desired_state",
            BasicVector(2 * n),
            lambda context, output: output.SetFromVector(self._sample.Eval(context)[0]),
            prerequisites_of_calc=sample,
        )
        self.DeclareVectorOutputPort(
            "desired_acceleration",
            BasicVector(n),
            lambda context, output: output.SetFromVector(self._sample.Eval(context)[1]),
            prerequisites_of_calc=sample,
        )

    def _Sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        last = self._last
        if last is not None and last[0] == t:
            return last[1]
        q, qd, qdd = self._trajectory.Eval(t)
        sample = (np.concatenate([q, qd]), np.asarray(qdd, dtype=float))
        self._last = (t, sample)
        return sample

    @property
    def trajectory(self) -> DesiredTrajectory:
        return self._trajectory
