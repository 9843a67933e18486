"""The robots' LCM messages, and their sign conventions in one place.

Every message is encoded and decoded by Drake's own systems
(``IiwaStatusReceiver``, ``IiwaCommandSender``, ``IiwaCommandReceiver``,
``IiwaStatusSender`` and the Panda's four), each in a context of its own,
through the C++ serializers LCM systems use (``use_cpp_serializer``): the
loop fixes an input, evaluates an output, and (de)serializes the bytes.

Signs. Inside blf_drake every torque is in Drake's convention (τ on the
joint, positive along the joint's axis). Drake's manipulation README: the
iiwa's ``joint_torque_measured`` and ``joint_torque_commanded`` are negated
in ``lcmt_iiwa_status``; the Panda's ``joint_torque_external`` is negated in
``lcmt_panda_status``. Drake's senders and receivers pass every field as it
is, so :class:`Robot` holds the sign of each field, message = sign × Drake,
and only :class:`StatusDecoder` and :class:`StatusEncoder` apply them. The
commanded torque of ``lcmt_iiwa_command`` and ``lcmt_panda_command`` is in
Drake's convention.

Times. The iiwa's status ``utime`` is the driver's sample time; the Panda's
status ``utime`` is the driver's clock. A command to the iiwa carries the
``utime`` of the status it answers; one to the Panda the wall clock in epoch
µs (the driver expires a command more than 0.1 s off its clock).
"""

from __future__ import annotations

import dataclasses
import struct

import numpy as np
from drake import (
    lcmt_iiwa_command,
    lcmt_iiwa_status,
    lcmt_panda_command,
    lcmt_panda_status,
)
from pydrake.manipulation import (
    IiwaCommandReceiver,
    IiwaCommandSender,
    IiwaControlMode,
    IiwaStatusReceiver,
    IiwaStatusSender,
    PandaCommandReceiver,
    PandaCommandSender,
    PandaControlMode,
    PandaStatusReceiver,
    PandaStatusSender,
)
from pydrake.systems.lcm import _Serializer_


@dataclasses.dataclass(frozen=True)
class Robot:
    """A robot's LCM interface: channels, message types, the signs of its
    status torques (message = sign × Drake's convention)."""

    name: str
    num_joints: int
    status_channel: str
    command_channel: str
    status_type: type
    command_type: type
    torque_measured_sign: float
    torque_commanded_sign: float
    torque_external_sign: float
    #: The driver's period between statuses [s] (1 kHz torque control).
    period: float = 1e-3


#: The robots by ``--robot`` name.
ROBOTS = {
    "iiwa": Robot(
        "iiwa", 7, "IIWA_STATUS", "IIWA_COMMAND",
        lcmt_iiwa_status, lcmt_iiwa_command,
        torque_measured_sign=-1.0, torque_commanded_sign=-1.0,
        torque_external_sign=1.0,
    ),
    "panda": Robot(
        "panda", 7, "PANDA_STATUS", "PANDA_COMMAND",
        lcmt_panda_status, lcmt_panda_command,
        torque_measured_sign=1.0, torque_commanded_sign=1.0,
        torque_external_sign=-1.0,
    ),
}  # fmt: skip


#: A status's ``utime``: its first field, an int64 (big-endian, LCM's
#: encoding) after the type's 8-byte fingerprint, in both status types.
_UTIME = struct.Struct(">q")


def status_utime(data: bytes) -> int | None:
    """The ``utime`` [µs] of a status's bytes without decoding the rest (the
    loop tells a new status from a repeat with it); None if too short."""
    if len(data) < 8 + _UTIME.size:
        return None
    return _UTIME.unpack_from(data, 8)[0]


def _output_bytes(port, context, serializer) -> bytes:
    return serializer.Serialize(port.EvalAbstract(context))


class StatusDecoder:
    """The controller's side: a status's bytes → t, q, v, τ measured (Drake's
    signs), written into arrays allocated once (``q``, ``v``,
    ``tau_measured``)."""

    def __init__(self, robot: Robot):
        n = robot.num_joints
        self._robot = robot
        self._serializer = _Serializer_[robot.status_type]()
        self._value = self._serializer.CreateDefaultValue()
        if robot.name == "iiwa":
            self._receiver = IiwaStatusReceiver(n)
        else:
            self._receiver = PandaStatusReceiver(n)
        self._context = self._receiver.CreateDefaultContext()
        self._input = self._receiver.get_input_port()
        self._q_port = self._receiver.GetOutputPort("position_measured")
        velocity = "velocity_estimated" if robot.name == "iiwa" else "velocity_measured"
        self._v_port = self._receiver.GetOutputPort(velocity)
        self._tau_port = self._receiver.GetOutputPort("torque_measured")
        self.q, self.v, self.tau_measured = np.zeros(n), np.zeros(n), np.zeros(n)

    def Decode(self, data: bytes) -> float:
        """Fills ``q``, ``v``, ``tau_measured``; returns the status time [s].
        Raises RuntimeError (from Drake) for a message of another shape."""
        self._serializer.Deserialize(data, self._value)
        self._input.FixValue(self._context, self._value)
        self.q[:] = self._q_port.Eval(self._context)
        self.v[:] = self._v_port.Eval(self._context)
        self.tau_measured[:] = self._robot.torque_measured_sign * self._tau_port.Eval(
            self._context
        )
        if self._robot.name == "iiwa":
            return float(
                self._receiver.GetOutputPort("time_measured").Eval(self._context)[0]
            )
        # PandaStatusReceiver has no time output: the utime field, read in Python.
        return lcmt_panda_status.decode(data).utime * 1e-6


class CommandEncoder:
    """The controller's side: τ (Drake's signs) → a torque command's bytes
    (iiwa: torque-only; Panda: ``control_mode_expected`` torque)."""

    def __init__(self, robot: Robot):
        n = robot.num_joints
        self._serializer = _Serializer_[robot.command_type]()
        if robot.name == "iiwa":
            self._sender = IiwaCommandSender(n, IiwaControlMode.kTorqueOnly)
        else:
            self._sender = PandaCommandSender(n, PandaControlMode.kTorque)
        self._context = self._sender.CreateDefaultContext()
        self._torque = self._sender.GetInputPort("torque")
        self._time = self._sender.GetInputPort("time") if robot.name == "iiwa" else None
        if robot.name == "iiwa":
            self._time.FixValue(self._context, [0.0])
        self._output = self._sender.get_output_port()

    def Encode(self, tau: np.ndarray, stamp: float) -> bytes:
        """The command of ``tau``, stamped ``stamp`` [s] (iiwa: the status
        time it answers; Panda: the wall clock, epoch)."""
        self._torque.FixValue(self._context, tau)
        if self._time is not None:
            self._time.FixValue(self._context, [stamp])
        else:  # PandaCommandSender stamps utime with its context's time
            self._context.SetTime(stamp)
        return _output_bytes(self._output, self._context, self._serializer)


class CommandDecoder:
    """The robot's side: a command's bytes → the commanded τ (``tau``) and
    its ``utime``. Raises RuntimeError (from Drake) for a command the
    driver cannot take (another shape or control mode)."""

    def __init__(self, robot: Robot):
        n = robot.num_joints
        self._robot = robot
        self._serializer = _Serializer_[robot.command_type]()
        self._value = self._serializer.CreateDefaultValue()
        if robot.name == "iiwa":
            self._receiver = IiwaCommandReceiver(n, IiwaControlMode.kTorqueOnly)
            self._input = self._receiver.GetInputPort("lcmt_iiwa_command")
        else:
            self._receiver = PandaCommandReceiver(n, PandaControlMode.kTorque)
            self._input = self._receiver.GetInputPort("lcmt_panda_command")
        self._context = self._receiver.CreateDefaultContext()
        self._receiver.GetInputPort("position_measured").FixValue(
            self._context, np.zeros(n)
        )
        self._torque = self._receiver.GetOutputPort("torque")
        self.tau = np.zeros(n)

    def Decode(self, data: bytes) -> int:
        """Fills ``tau``; returns the command's utime [µs]."""
        message = self._robot.command_type.decode(data)
        if self._robot.name == "iiwa":
            if message.num_joints != 0 or message.num_torques != self._robot.num_joints:
                raise RuntimeError(
                    f"not a torque-only command: num_joints {message.num_joints}, "
                    f"num_torques {message.num_torques}"
                )
        elif message.control_mode_expected != int(PandaControlMode.kTorque):
            raise RuntimeError(
                f"control_mode_expected {message.control_mode_expected}: not torque"
            )
        self._serializer.Deserialize(data, self._value)
        self._input.FixValue(self._context, self._value)
        self.tau[:] = self._torque.Eval(self._context)
        return int(message.utime)


class StatusEncoder:
    """The robot's side: t, q, v and torques (Drake's signs) → a status's
    bytes, with the message's signs."""

    def __init__(self, robot: Robot):
        n = robot.num_joints
        self._robot = robot
        self._serializer = _Serializer_[robot.status_type]()
        if robot.name == "iiwa":
            self._sender = IiwaStatusSender(n)
            self._ports = {
                "q": ("position_measured", "position_commanded"),
                "v": ("velocity_estimated",),
            }
        else:
            self._sender = PandaStatusSender(n)
            self._ports = {
                "q": ("position_measured", "position_commanded"),
                "v": ("velocity_measured", "velocity_commanded"),
            }
        self._context = context = self._sender.CreateDefaultContext()
        for name in ("torque_commanded", "torque_measured", "torque_external"):
            self._sender.GetInputPort(name).FixValue(context, np.zeros(n))
        if robot.name == "iiwa":
            self._sender.GetInputPort("time_measured").FixValue(context, [0.0])
        else:
            self._sender.GetInputPort("acceleration_commanded").FixValue(
                context, np.zeros(n)
            )

    def Encode(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        tau_commanded: np.ndarray,
        tau_measured: np.ndarray,
    ) -> bytes:
        robot, sender, context = self._robot, self._sender, self._context
        for name in self._ports["q"]:
            sender.GetInputPort(name).FixValue(context, q)
        for name in self._ports["v"]:
            sender.GetInputPort(name).FixValue(context, v)
        sender.GetInputPort("torque_commanded").FixValue(
            context, robot.torque_commanded_sign * tau_commanded
        )
        sender.GetInputPort("torque_measured").FixValue(
            context, robot.torque_measured_sign * tau_measured
        )
        if robot.name == "iiwa":
            sender.GetInputPort("time_measured").FixValue(context, [t])
        else:  # PandaStatusSender stamps utime with its context's time
            context.SetTime(t)
        return _output_bytes(sender.get_output_port(), context, self._serializer)
