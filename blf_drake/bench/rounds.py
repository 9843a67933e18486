"""How the bench times its contestants: interleaved rounds, ratios per round.

A comparison (a closed loop against Drake's, a run with its analysis
against the state-only run, a sweep on 2 workers against 1) is timed in
*rounds*: every round runs each contestant once, in turn, and its ratios
are computed within the round, from runs a few seconds apart. A shared
machine's load drifts over minutes and weighs on a round's contestants
alike; a burst lands in one round. The reported ratio is the median of the
rounds' ratios, with their spread ([min, max], the interquartile range,
every round's ratio): one disturbed round moves the spread, not the median.

The rounds alternate their order (forward, then backward: a drift that is
linear in time weighs on each contestant alike over two rounds), and each
round's order is recorded. Every contestant is treated alike:

- one untimed warm-up run of each first (:func:`interleave`'s ``warmup``);
- before each timed run ``gc.collect()``; during it the collector is off
  (:func:`quiet_gc`), so that a collection pause does not land in one
  contestant's run: it is noise of the process, not the contestant's cost;
- wall time (``time.perf_counter``) and CPU time (``time.process_time``:
  this process's, every thread) of the same span (:class:`Stopwatch`).
"""

from __future__ import annotations

import contextlib
import gc
import math
import statistics
import time
from collections.abc import Callable, Iterator

#: At least this many rounds of every comparison (but ``--quick``).
MIN_ROUNDS = 5
#: At most this many rounds (short cases get more, up to this).
MAX_ROUNDS = 15
#: Rounds are added until the timed rounds take about this long [s].
ROUND_BUDGET_S = 15.0


class Stopwatch:
    """Wall and CPU time of a ``with`` block: ``wall_s``, ``cpu_s``."""

    wall_s: float = math.nan
    cpu_s: float = math.nan

    def __enter__(self) -> Stopwatch:
        self._wall, self._cpu = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc) -> None:
        self.wall_s = time.perf_counter() - self._wall
        self.cpu_s = time.process_time() - self._cpu


@contextlib.contextmanager
def quiet_gc() -> Iterator[None]:
    """``gc.collect()``, then the collector off for the block (and back on,
    if it was on, after it)."""
    was_on = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


def rounds_for(
    round_s: float,
    minimum: int = MIN_ROUNDS,
    maximum: int = MAX_ROUNDS,
    budget_s: float = ROUND_BUDGET_S,
) -> int:
    """How many rounds of ``round_s`` seconds each: enough to fill
    ``budget_s``, within [minimum, maximum]."""
    wanted = math.ceil(budget_s / round_s) if round_s > 0 else maximum
    return max(minimum, min(maximum, wanted))


def round_orders(cases: list[str], rounds: int) -> list[list[str]]:
    """Each round's order: ``cases`` forward in even rounds, backward in odd."""
    return [list(cases) if k % 2 == 0 else list(reversed(cases)) for k in range(rounds)]


def interleave(
    cases: dict[str, Callable[[], dict]],
    rounds: int | Callable[[float], int],
    warmup: bool | dict[str, Callable[[], dict]] = True,
    gc_off: bool = True,
) -> list[dict]:
    """Runs ``cases`` in rounds; returns one entry per round.

    Each case is a call returning a dict with at least ``wall_s`` and
    ``cpu_s`` (what it timed itself: a simulation times its
    ``AdvanceTo``, not the building of its diagram); every call runs
    inside :func:`quiet_gc` (``gc_off`` false: after a ``gc.collect()``,
    the collector left as it is). ``warmup``: whether each case runs once
    untimed first, or {case: a cheaper call warming it up}. ``rounds``: a
    count, or a function of the warm-up's seconds (e.g.
    :func:`rounds_for`). A round's entry:
    ``{"round", "order", "began_s": {case: s since the first round began},
    "wall_s": {case: s}, "cpu_s": {case: s}, "results": {case: what the
    call returned}}``.
    """
    names = list(cases)
    run = _run if gc_off else _run_collected
    spent = math.nan
    if warmup:
        first = warmup if isinstance(warmup, dict) else cases
        spent = sum(run(first[name])["wall_s"] for name in names)
    count = rounds(spent) if callable(rounds) else rounds
    origin = time.perf_counter()
    entries = []
    for k, order in enumerate(round_orders(names, count)):
        began, results = {}, {}
        for name in order:
            began[name] = time.perf_counter() - origin
            results[name] = run(cases[name])
        entries.append(
            {
                "round": k,
                "order": order,
                "began_s": {name: began[name] for name in names},
                "wall_s": {name: results[name]["wall_s"] for name in names},
                "cpu_s": {name: results[name]["cpu_s"] for name in names},
                "results": results,
            }
        )
    return entries


def _run(case: Callable[[], dict]) -> dict:
    with quiet_gc():
        return case()


def _run_collected(case: Callable[[], dict]) -> dict:
    gc.collect()
    return case()


def median_of(entries: list[dict], case: str, clock: str = "wall_s") -> float:
    """The median over the rounds of one case's time."""
    return statistics.median(entry[clock][case] for entry in entries)


def ratio_summary(
    entries: list[dict], numerator: str, denominator: str, clock: str = "wall_s"
) -> dict:
    """numerator / denominator per round: ``{"median", "spread": [min, max],
    "iqr": [q1, q3], "rounds": [every round's ratio]}``."""
    ratios = [entry[clock][numerator] / entry[clock][denominator] for entry in entries]
    return summarize(ratios)


def summarize(values: list[float]) -> dict:
    """The median of ``values``, their [min, max], quartiles and the values."""
    return {
        "median": statistics.median(values),
        "spread": [min(values), max(values)],
        "iqr": quartiles(values),
        "rounds": list(values),
    }


def quartiles(values: list[float]) -> list[float]:
    """[q1, q3] (the inclusive method: within [min, max] for any count)."""
    if len(values) < 2:
        return [values[0], values[0]]
    q1, _, q3 = statistics.quantiles(values, n=4, method="inclusive")
    return [q1, q3]


def ratio_keys(name: str, summary: dict, stem: str | None = None) -> dict:
    """A ratio's summary as row keys: ``name`` (the median), and
    ``STEM_spread``, ``STEM_iqr``, ``STEM_rounds`` (``stem``: ``name``
    unless given; a row's headline ratio has the stem ``ratio``)."""
    stem = name if stem is None else stem
    return {
        name: summary["median"],
        f"{stem}_spread": summary["spread"],
        f"{stem}_iqr": summary["iqr"],
        f"{stem}_rounds": summary["rounds"],
    }


def headline_keys(
    entries: list[dict], name: str, numerator: str, denominator: str
) -> dict:
    """A row's headline ratio ``name`` (numerator / denominator, stem
    ``ratio``) and its CPU-time twin ``cpu_NAME`` (stem ``cpu_ratio``)."""
    return {
        **ratio_keys(name, ratio_summary(entries, numerator, denominator), "ratio"),
        **ratio_keys(
            f"cpu_{name}",
            ratio_summary(entries, numerator, denominator, "cpu_s"),
            "cpu_ratio",
        ),
    }


def cpu_share(entries: list[dict]) -> float:
    """The median over every timed run of CPU time / wall time: about 1 on
    a quiet machine for a single-threaded run, less where the machine took
    the core away (the wall time then holds waiting)."""
    return statistics.median(
        entry["cpu_s"][case] / entry["wall_s"][case]
        for entry in entries
        for case in entry["wall_s"]
    )


def rounds_record(entries: list[dict]) -> list[dict]:
    """The rounds as the JSON keeps them: order, start, wall and CPU per case."""
    return [
        {key: entry[key] for key in ("round", "order", "began_s", "wall_s", "cpu_s")}
        for entry in entries
    ]
