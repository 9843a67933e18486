"""The monitor of a closed loop's simulation: after every accepted step,
the step budget, a progress line on a terminal, and |e_i| < Δ_i (see
:mod:`blf_drake.systems.simulation`)."""

from __future__ import annotations

import math
import multiprocessing
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from blf_drake.formatting import seconds
from blf_drake.law.barriers import BARRIER_CAP_MARGIN
from blf_drake.systems.diagram import ClosedLoop
from blf_drake.systems.faults import FaultyController

#: A run's progress shows on a terminal once it has taken this long [s],
#: then at most once every PROGRESS_EVERY_S.
PROGRESS_AFTER_S = 3.0
PROGRESS_EVERY_S = 1.0

#: A collapsed step: the monitor takes the mean step of every window of
#: COLLAPSE_WINDOW steps; when at that mean step the run would need more than
#: COLLAPSE_FACTOR × its step budget, in COLLAPSE_WINDOWS windows in a row,
#: the run stops at once (status failed, saying so) instead of spending the
#: budget: it could finish only if its step grew by more than the factor and
#: stayed there. A transient of small steps (near the barrier, where the
#: error control shrinks the step) is shorter than the windows.
COLLAPSE_WINDOW = 5_000
COLLAPSE_WINDOWS = 4
COLLAPSE_FACTOR = 10.0


class Progress:
    """The simulated time and steps of a long run, on one line of a terminal."""

    def __init__(self, name: str, duration: float, max_steps: int, stream):
        self._text = f"  {name}: t = {{:.4g}} of {duration:g} s, {{}} steps"
        self._text += f" (budget {max_steps})"
        self._stream = stream
        self._next = time.perf_counter() + PROGRESS_AFTER_S
        self._width = 0

    def update(self, t: float, steps: int) -> None:
        now = time.perf_counter()
        if now < self._next:
            return
        self._next = now + PROGRESS_EVERY_S
        line = self._text.format(t, steps)
        self._stream.write("\r" + line.ljust(self._width))
        self._stream.flush()
        self._width = len(line)

    def clear(self) -> None:
        if self._width:
            self._stream.write("\r" + " " * self._width + "\r")
            self._stream.flush()
            self._width = 0


def terminal():
    """stderr if it is a terminal and this is the main process (not a worker
    of a pool, whose lines would mix with the pool's progress bar), else None."""
    try:
        tty = sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced, or closed
        return None
    return sys.stderr if tty and multiprocessing.parent_process() is None else None


class BarrierMonitor:
    """A simulator monitor of ``loop``: after every step, the step budget, the
    progress line, and |e_i| < Δ_i (see the module docstring). ``duration``
    (None: not known) is named where the budget stops a run.

    What it saw between the log's samples: ``crossing`` (the time and every
    |e_i|/Δ_i at the step that stopped a barrier design's run, or None) and,
    for a barrier design, ``cap_times``: the ends of the steps at which the
    error the law read (e, less the measurement noise sample in force) had
    some |e_i| at or past the gain's cap (1 − BARRIER_CAP_MARGIN) Δ_i.
    """

    def __init__(
        self,
        loop: ClosedLoop,
        simulator: Simulator,
        duration: float | None,
        max_steps: int,
        progress: Progress | None = None,
    ):
        self._loop, self._simulator = loop, simulator
        self._duration, self._max_steps = duration, max_steps
        self._progress = progress
        self._last_time = 0.0
        self.first_violation_time: float | None = None
        self.crossing: dict | None = None
        self.cap_times: list[float] = []
        controller = loop.controller
        self._noise = (
            controller.GetSubsystemByName("measurement_noise")
            if isinstance(controller, FaultyController)
            and controller.HasSubsystemNamed("measurement_noise")
            else None
        )
        self._cap = (1.0 - BARRIER_CAP_MARGIN) * loop.Delta
        self.crossing_message: str | None = None
        self.budget_message: str | None = None
        self._window_start = (0, 0.0)
        self._collapsed_windows = 0

    def __call__(self, root_context) -> EventStatus:
        t = root_context.get_time()
        steps = self._simulator.get_num_steps_taken()
        if self._progress is not None:
            self._progress.update(t, steps)
        status = self._check_barrier(root_context, t)
        if status is not None:
            return status
        last_step, self._last_time = t - self._last_time, t
        collapse = self._collapse(root_context, t, steps)
        if steps < self._max_steps and collapse is None:
            return EventStatus.Succeeded()
        of = "" if self._duration is None else f" of {self._duration:g} s"
        self.budget_message = collapse or (
            f"stopped at t = {seconds(t)} s{of}: the step budget "
            f"simulator.max_steps = {self._max_steps} is spent (last step "
            f"{last_step:.3g} s)"
        )
        # Named after the diagram: a Python system here crashes pydrake.
        return EventStatus.ReachedTermination(self._loop.diagram, self.budget_message)

    def _collapse(self, root_context, t: float, steps: int) -> str | None:
        """The message of a run whose step has collapsed (see
        :data:`COLLAPSE_WINDOW`), or None."""
        start_steps, start_time = self._window_start
        if self._duration is None or steps - start_steps < COLLAPSE_WINDOW:
            return None
        self._window_start = (steps, t)
        mean_step = (t - start_time) / (steps - start_steps)
        remaining = max(self._duration - t, 0.0)
        needed = steps + (remaining / mean_step if mean_step > 0 else math.inf)
        if needed <= COLLAPSE_FACTOR * self._max_steps:
            self._collapsed_windows = 0
            return None
        self._collapsed_windows += 1
        if self._collapsed_windows < COLLAPSE_WINDOWS:
            return None
        plant = self._loop.plant
        v = plant.GetVelocities(plant.GetMyContextFromRoot(root_context))
        ratio = np.abs(self._loop.tracking_error(root_context)) / self._loop.Delta
        return (
            f"stopped at t = {seconds(t)} s of {self._duration:g} s: the step size "
            f"collapsed to {mean_step:.3g} s (the mean of the last "
            f"{COLLAPSE_WINDOW} steps, short in {COLLAPSE_WINDOWS} such windows in "
            f"a row), at which the run would need about {needed:.3g} steps, more "
            f"than {COLLAPSE_FACTOR:g} x "
            f"simulator.max_steps = {self._max_steps}; the state ran away "
            f"(|v| up to {np.max(np.abs(v)):.4g}, |e|/Δ up to {np.max(ratio):.4g}): "
            "an initial velocity, a gain or a model far from the scenario's scale?"
        )

    def _check_barrier(self, root_context, t: float) -> EventStatus | None:
        # e = qd − q straight from the source and the plant: reading the
        # controller's port would compute τ once more per step.
        # (ndarray methods, not np.any / np.all: this runs at every step.)
        e = self._loop.tracking_error(root_context)
        Delta = self._loop.Delta
        abs_e = np.abs(e)
        if self._loop.stop_at_barrier:
            read = abs_e
            if self._noise is not None:
                w = self._noise.GetOutputPort("noise").Eval(
                    self._noise.GetMyContextFromRoot(root_context)
                )
                read = np.abs(e - w[: e.size])
            if (read >= self._cap).any():
                self.cap_times.append(t)
        ratio = abs_e / Delta
        if (ratio < 1.0).all():
            return None
        if self.first_violation_time is None:
            self.first_violation_time = t
        if not self._loop.stop_at_barrier and np.all(np.isfinite(e)):
            return None
        i = int(np.nanargmax(ratio)) if np.any(np.isfinite(ratio)) else 0
        self.crossing = {"time": t, "abs_e_over_delta": ratio.tolist()}
        self.crossing_message = (
            f"joint {i + 1} reached the barrier at t = {seconds(t)} s: "
            f"|e| = {abs(e[i]):.6g} >= Delta = {Delta[i]:.6g}"
        )
        # Failed() must name a C++ system (the diagram): naming a Python
        # LeafSystem here crashes the process in pydrake 1.51.
        return EventStatus.Failed(self._loop.diagram, self.crossing_message)
