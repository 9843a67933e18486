"""The status-driven loop: each robot status → the sampled law → a command.

Python has no ``LcmDrivenLoop`` (Drake's C++ loop that steps a diagram on
each message); this is one for the law alone. It waits on LCM, and for each
status received:

1. decodes t, q, v, τ measured (:mod:`.messages`, Drake's signs);
2. advances θ̂ over the measured time since the last status, θ̂ += (t_k −
   t_{k−1}) θ̂'_{k−1} (the sampled controller's forward Euler step, with the
   measured interval for its T);
3. evaluates the law at t_k (:meth:`SampledConstrainedAdaptiveController.CalcLaw`:
   τ_k and θ̂'_k of eq. (18) at the status's state, with the scenario's Yd
   table), and subtracts the gravity the robot adds itself, G_robot(q_k),
   where ``hardware.gravity`` is ``robot``;
4. encodes and publishes the command at once, and records the tick.

Statuses are told apart by their time (``utime``): each status time is
answered once, and one not past the last answered (a repeat, as a robot in
lockstep sends until it is answered, or a late one) is skipped; the iiwa's
command carries the ``utime`` of the status it answers. A tick missed its
deadline when a newer status than the one it answers came before its
command left (a repeat of the same one does not count).

No command goes out in the first :data:`START_GUARD` s after the first
status (the iiwa driver aborts on one); the trajectory's t = 0 is the first
status after it. The loop stops commanding (the driver's own hold takes
over) when: the trajectory's duration is done (``ok``); a measured |e_i|
reaches Δ_i (``barrier_crossed``); no new status came for ``watchdog`` s
(``watchdog``; before the first status, :data:`FIRST_STATUS_TIMEOUT`);
Ctrl-C (``interrupted``, within one wait of 1 ms); a message that does not
decode (``failed``). In the loop garbage collection is off and every
buffer is allocated before the first status; nothing is written until the
end.
"""

from __future__ import annotations

import dataclasses
import gc
import signal
import threading
import time
from collections.abc import Callable

import numpy as np
from pydrake.lcm import DrakeLcm

from blf_drake.formatting import seconds
from blf_drake.hardware.messages import CommandEncoder, StatusDecoder, status_utime
from blf_drake.hardware.setup import HardwareSetup, gravity_compensation
from blf_drake.hardware.timing import TickTimes

#: No command in the first START_GUARD s after the first status [s].
START_GUARD = 0.25
#: The wait for the very first status before the watchdog stops the run [s].
FIRST_STATUS_TIMEOUT = 2.0
#: Statuses without one the watchdog stops the run (× the robot's period).
WATCHDOG_PERIODS = 5


@dataclasses.dataclass
class HardwareLog:
    """The ticks that sent a command, in arrays allocated once: t [s] (the
    trajectory's time), q, v (measured), tau_law (the law's τ),
    tau_commanded (the command sent: τ − G_robot(q) where the robot
    compensates gravity), tau_measured, theta_hat (θ̂ used)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau_law: np.ndarray
    tau_commanded: np.ndarray
    tau_measured: np.ndarray
    theta_hat: np.ndarray
    count: int = 0

    @classmethod
    def Allocate(cls, capacity: int, n: int, p: int) -> HardwareLog:
        def zeros(*shape):
            return np.zeros((capacity, *shape))

        return cls(zeros(), zeros(n), zeros(n), zeros(n), zeros(n), zeros(n), zeros(p))

    def Trimmed(self) -> dict[str, np.ndarray]:
        k = self.count
        return {
            f.name: getattr(self, f.name)[:k].copy()
            for f in dataclasses.fields(self)
            if f.name != "count"
        }


@dataclasses.dataclass
class HardwareRunResult:
    """How a hardware run ended, its log and its ticks' times."""

    status: str
    message: str
    log: dict[str, np.ndarray]
    timing: dict
    V_initial: float | None
    wall_time_s: float
    statuses_received: int

    @property
    def exit_status(self) -> int:
        return {"ok": 0, "interrupted": 130}.get(self.status, 1)


class HardwareLoop:
    """The loop of one hardware run (see the module).

    ``idle`` (optional) is called at every wait, e.g. by a simulated robot
    sharing this process's ``memq://`` LCM. ``watchdog``: the longest wait
    for a status [s] (default :data:`WATCHDOG_PERIODS` periods);
    ``first_status_timeout``: the longest wait for the first one.
    """

    def __init__(
        self,
        setup: HardwareSetup,
        lcm: DrakeLcm,
        *,
        watchdog: float | None = None,
        idle: Callable[[], None] | None = None,
        first_status_timeout: float = FIRST_STATUS_TIMEOUT,
    ):
        self._setup = setup
        self._first_status_timeout = float(first_status_timeout)
        self._lcm = lcm
        self._robot = setup.robot
        self._watchdog = (
            WATCHDOG_PERIODS * setup.period if watchdog is None else float(watchdog)
        )
        self._idle = idle
        self._decoder = StatusDecoder(setup.robot)
        self._encoder = CommandEncoder(setup.robot)
        self._controller = setup.MakeController()
        self._context = self._controller.CreateDefaultContext()
        n = setup.robot.num_joints
        self._n = n
        c, ctx = self._controller, self._context
        self._x = c.GetInputPort("estimated_state")
        self._xd = c.GetInputPort("desired_state")
        self._qdd = c.GetInputPort("desired_acceleration")
        self._gravity_plant = setup.robot_plant
        self._gravity_context = setup.robot_plant.CreateDefaultContext()
        capacity = int(np.ceil(setup.duration / setup.period)) + 2
        p = self._controller.theta_hat(ctx).size
        self._log = HardwareLog.Allocate(capacity, n, p)
        self._times = TickTimes(capacity, setup.period)
        self._pending: bytes | None = None
        self._pending_at = 0.0
        self._received = 0
        self._stop_signal = False
        lcm.Subscribe(setup.robot.status_channel, self._OnStatus)

    def _OnStatus(self, data: bytes) -> None:
        self._pending = data
        self._pending_at = time.perf_counter()
        self._received += 1

    def _Wait(self, since: float | None) -> tuple[bytes, float] | None:
        """The newest status, or None once the loop must stop waiting: a stop
        signal, or nothing for the watchdog since ``since`` (None: now)."""
        last = time.perf_counter() if since is None else since
        limit = self._first_status_timeout if self._received == 0 else self._watchdog
        while self._pending is None or self._stop_signal:
            if self._stop_signal:
                return None
            if self._idle is not None:
                self._idle()
            self._lcm.HandleSubscriptions(1)
            if self._pending is None and time.perf_counter() - last > limit:
                return None
        data, at = self._pending, self._pending_at
        self._pending = None
        return data, at

    def _NewerStatusWaiting(self, answered: int | None) -> bool:
        """Whether a status newer than ``answered`` (its utime) has come."""
        if self._pending is None:
            return False
        pending = status_utime(self._pending)
        return answered is None or pending is None or pending > answered

    def Run(self) -> HardwareRunResult:
        """Runs until the trajectory is done or a stop (see the module)."""
        handler = None
        if threading.current_thread() is threading.main_thread():
            handler = signal.signal(signal.SIGINT, self._OnInterrupt)
        gc.collect()
        gc.disable()
        start = time.perf_counter()
        try:
            status, message, V_initial = self._Loop()
        finally:
            gc.enable()
            if handler is not None:
                signal.signal(signal.SIGINT, handler)
        return HardwareRunResult(
            status,
            message,
            self._log.Trimmed(),
            self._times.Summary(),
            V_initial,
            time.perf_counter() - start,
            self._received,
        )

    def _OnInterrupt(self, signum, frame) -> None:
        self._stop_signal = True

    def _Loop(self) -> tuple[str, str, float | None]:
        setup, log, times = self._setup, self._log, self._times
        n, controller, context = self._n, self._controller, self._context
        trajectory = setup.prepared.trajectory
        Delta = setup.prepared.Delta
        x = np.zeros(2 * n)
        xd = np.zeros(2 * n)
        theta_hat = controller.theta_hat(context)
        theta_hat_dot = np.zeros_like(theta_hat)
        first_wall = t0 = t_last = published = None
        V_initial = None
        subtract_gravity = setup.robot_compensates_gravity
        while True:
            # The watchdog waits for a new status: repeats do not feed it.
            got = self._Wait(None if t0 is None else published)
            if got is None:
                if self._stop_signal:
                    return (
                        "interrupted",
                        f"interrupted (Ctrl-C) at t = {_t(t_last)}",
                        V_initial,
                    )
                waited = (
                    self._first_status_timeout
                    if self._received == 0
                    else self._watchdog
                )
                return (
                    "watchdog",
                    f"no {setup.robot.status_channel} for {waited:g} s "
                    f"({_since(t_last, self._received)}): stopped commanding",
                    V_initial,
                )
            data, received = got
            try:
                t_status = self._decoder.Decode(data)
            except RuntimeError as error:
                return "failed", f"a status that does not decode: {error}", V_initial
            if first_wall is None:
                first_wall = received
            if received - first_wall < START_GUARD:
                continue
            if t0 is None:
                t0 = t_status
            elif t_status - t0 <= t_last:
                continue  # a status already answered (repeated, or late)
            else:
                theta_hat += (t_status - t0 - t_last) * theta_hat_dot
            t = t_status - t0
            if t > setup.duration + 1e-9 or log.count >= log.t.size:
                return "ok", "", V_initial
            t_last = t
            q, v = self._decoder.q, self._decoder.v
            qd, qd_dot, qd_ddot = trajectory.Eval(t)
            e = qd - q
            crossed = np.abs(e) >= Delta
            if crossed.any():
                i = int(np.argmax(np.abs(e) / Delta))
                return (
                    "barrier_crossed",
                    f"|e_{i + 1}| = {abs(e[i]):.6g} reached Δ_{i + 1} = {Delta[i]:g} "
                    f"at t = {seconds(t)} s: stopped commanding",
                    V_initial,
                )
            x[:n], x[n:] = q, v
            xd[:n], xd[n:] = qd, qd_dot
            context.SetTime(t)
            self._x.FixValue(context, x)
            self._xd.FixValue(context, xd)
            self._qdd.FixValue(context, qd_ddot)
            tau, theta_hat_dot = controller.CalcLaw(context, theta_hat)
            command = tau
            if subtract_gravity:
                command = tau - gravity_compensation(
                    self._gravity_plant, self._gravity_context, q
                )
            stamp = t_status if setup.robot.name == "iiwa" else time.time()
            self._lcm.HandleSubscriptions(0)  # the next status already here: missed
            missed = self._NewerStatusWaiting(status_utime(data))
            self._lcm.Publish(
                setup.robot.command_channel, self._encoder.Encode(command, stamp)
            )
            published = time.perf_counter()
            if V_initial is None:
                V_initial = controller.CalcLyapunovValue(context)
            times.Record(received, published, missed)
            k = log.count
            log.t[k] = t
            log.q[k], log.v[k] = q, v
            log.tau_law[k], log.tau_commanded[k] = tau, command
            log.tau_measured[k] = self._decoder.tau_measured
            log.theta_hat[k] = theta_hat
            log.count = k + 1


def _t(t: float | None) -> str:
    return "-" if t is None else f"{seconds(t)} s"


def _since(t_last: float | None, received: int) -> str:
    if received == 0:
        return "no status at all"
    if t_last is None:
        return f"{received} statuses, before the first command"
    return f"the last commanded at t = {seconds(t_last)} s"


def RunHardware(
    setup: HardwareSetup,
    lcm: DrakeLcm | None = None,
    *,
    watchdog: float | None = None,
    idle: Callable[[], None] | None = None,
    first_status_timeout: float = FIRST_STATUS_TIMEOUT,
) -> HardwareRunResult:
    """Runs the law of ``setup`` against the robot on ``lcm`` (default: a
    ``DrakeLcm`` of ``setup.lcm_url``) until done or stopped (see the
    module): the Python form of ``python -m blf_drake hardware``."""
    if lcm is None:
        lcm = DrakeLcm(setup.lcm_url)
    return HardwareLoop(
        setup,
        lcm,
        watchdog=watchdog,
        idle=idle,
        first_status_timeout=first_status_timeout,
    ).Run()
