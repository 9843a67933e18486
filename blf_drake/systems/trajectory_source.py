"""A desired trajectory as a Drake source of qd, qd' and qd''."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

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
        # One evaluation per time, shared by both ports.
        self._sample = self.DeclareCacheEntry(
            "desired trajectory sample",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(None),
                calc=lambda context, value: value.set_value(
                    self._trajectory.Eval(context.get_time())
                ),
            ),
            prerequisites_of_calc={self.time_ticket()},
        )
        sample = {self._sample.ticket()}
        self.DeclareVectorOutputPort(
            "desired_state",
            BasicVector(2 * n),
            self._CalcDesiredState,
            prerequisites_of_calc=sample,
        )
        self.DeclareVectorOutputPort(
            "desired_acceleration",
            BasicVector(n),
            self._CalcDesiredAcceleration,
            prerequisites_of_calc=sample,
        )

    @property
    def trajectory(self) -> DesiredTrajectory:
        return self._trajectory

    def _CalcDesiredState(self, context: Context, output: BasicVector) -> None:
        q, qd, _ = self._sample.Eval(context)
        output.SetFromVector(np.concatenate([q, qd]))

    def _CalcDesiredAcceleration(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._sample.Eval(context)[2])
