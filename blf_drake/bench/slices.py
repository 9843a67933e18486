"""Rounds in slices: the contestants of a round take turns every few milliseconds.

:func:`blf_drake.bench.rounds.interleave` runs each contestant of a round
whole, one after the other: its ratios compare runs a second or more
apart. On a virtual machine whose CPU speed moves by itself from one
second to the next (measured here: the CPU time of one deterministic run
moved by up to 45 % between rounds, and within a round (a)'s and (b)'s
times correlated by only 0.36–0.93), that is too far apart: a round's
ratio scattered by 7–15 %, and three bench runs did not agree within 10 %.

:func:`interleave_slices` cuts every contestant's run into the same number
of slices (a simulation advanced to the next boundary, a chunk of
samples) and runs slice k of every contestant before slice k + 1 of any,
the order alternating from slice to slice (forward, backward). Each
contestant's time is the sum of its slices' (and of its ``finish``): the
contestants of a round see the machine at the same moments, so its speed
weighs on them alike and the round's ratio is that of the work. Setting a
run up (a Simulator made, its state set) is not timed; what a case
reports is what a user waits for once it is set up.

A case is a function of the slice count returning a :class:`SlicedRun`.
The garbage collector is off for the round (after a ``gc.collect()``), as
in :func:`~blf_drake.bench.rounds.quiet_gc`; the warm-up is one untimed
run of each case in one slice (what a run not cut in slices gives: the
step counts a user sees). The entries have the format of
:func:`~blf_drake.bench.rounds.interleave`'s, so every summary of
:mod:`blf_drake.bench.rounds` reads them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Protocol

from blf_drake.bench.rounds import Stopwatch, quiet_gc

#: Slices per run of a closed loop.
SLICES = 100
#: A simulation's slice boundaries are multiples of this [s] (the fixed
#: step and the error-controlled integrator's largest step). A boundary
#: still ends one step early about every other time (the steps' times
#: are sums of 1e-3, a boundary its multiple): about 50 steps in 10,000.
SLICE_QUANTUM_S = 1e-3


class SlicedRun(Protocol):
    """One contestant's run of one round, set up (untimed), in slices."""

    def advance(self, k: int) -> None:
        """Runs slice ``k`` (0, 1, ... in order; timed)."""

    def finish(self) -> dict:
        """What is left after the last slice (timed); returns the run's
        results (steps, counts, parts: the case's own keys)."""


SlicedCase = Callable[[int], SlicedRun]


def slice_boundaries(
    duration: float, slices: int = SLICES, quantum: float = SLICE_QUANTUM_S
) -> list[float]:
    """The times a simulation of ``duration`` s is advanced to, one per
    slice: about ``duration / slices`` apart, on the ``quantum`` grid,
    increasing, the last ``duration`` itself (fewer than ``slices`` when
    the grid is coarser; one slice: ``[duration]``). Asked again for as
    many slices as it gave, it gives the same times (a case made for the
    count :func:`interleave_slices` runs advances to ``duration``)."""
    if not (duration > 0.0 and math.isfinite(duration)):
        raise ValueError(f"duration = {duration!r}: must be finite and > 0")
    steps = max(1, round(duration / quantum))
    marks = sorted({max(1, round(steps * (k + 1) / slices)) for k in range(slices)})
    times = [min(duration, mark * quantum) for mark in marks[:-1]]
    return [t for t in times if t < duration] + [duration]


def interleave_slices(
    cases: dict[str, SlicedCase],
    rounds: int | Callable[[float], int],
    slices: int,
    warmup: bool = True,
) -> tuple[list[dict], dict[str, dict]]:
    """Runs ``cases`` in ``rounds`` rounds of ``slices`` slices each.

    Returns (entries, warm-up results): one entry per round, as
    :func:`~blf_drake.bench.rounds.interleave` makes them (``round``,
    ``order``, ``began_s`` (when its first slice began), ``wall_s``,
    ``cpu_s``, ``results``), a case's ``results`` being its ``finish()``
    dict plus ``slices``, ``advance_wall_s`` (its slices' wall time) and
    ``finish_wall_s`` (the two add up to its ``wall_s``); and {case: its
    warm-up's results} (one slice each; empty without ``warmup``).
    ``rounds``: a count, or a function of the warm-up's seconds (e.g.
    :func:`~blf_drake.bench.rounds.rounds_for`).
    """
    if slices < 1:
        raise ValueError(f"slices = {slices}: must be at least 1")
    names = list(cases)
    spent, warm = math.nan, {}
    if warmup:
        entry = _round(cases, names, 1, time.perf_counter())
        warm = entry["results"]
        spent = sum(entry["wall_s"].values())
    count = rounds(spent) if callable(rounds) else rounds
    origin = time.perf_counter()
    entries = []
    for k in range(count):
        order = names if k % 2 == 0 else names[::-1]
        entry = _round(cases, order, slices, origin)
        entry["round"] = k
        entries.append(entry)
    return entries, warm


def _round(
    cases: dict[str, SlicedCase], order: list[str], slices: int, origin: float
) -> dict:
    runs = {name: cases[name](slices) for name in order}  # set up, untimed
    wall = dict.fromkeys(order, 0.0)
    cpu = dict.fromkeys(order, 0.0)
    began, results = {}, {}
    with quiet_gc():
        for k in range(slices):
            for name in order if k % 2 == 0 else order[::-1]:
                if k == 0:
                    began[name] = time.perf_counter() - origin
                with Stopwatch() as clock:
                    runs[name].advance(k)
                wall[name] += clock.wall_s
                cpu[name] += clock.cpu_s
        advanced = dict(wall)
        for name in order:
            with Stopwatch() as clock:
                results[name] = dict(runs[name].finish())
            wall[name] += clock.wall_s
            cpu[name] += clock.cpu_s
            results[name].update(
                slices=slices,
                advance_wall_s=advanced[name],
                finish_wall_s=clock.wall_s,
            )
    return {
        "order": list(order),
        "began_s": began,
        "wall_s": wall,
        "cpu_s": cpu,
        "results": results,
    }
