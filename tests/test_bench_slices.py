"""The bench's sliced rounds: contestants take turns slice by slice, each
contestant's time is its slices' and its finish's, and cutting a run in
slices does not change what it computes."""

from __future__ import annotations

import gc
import itertools
import math

import numpy as np
import pytest

from blf_drake.bench.costs import _PerSample
from blf_drake.bench.loops import INTEGRATORS, _LoopRun, make_drake_idc_loop
from blf_drake.bench.slices import SLICE_QUANTUM_S, interleave_slices, slice_boundaries
from blf_drake.scenario import load_scenario, prepare


class _Recorded:
    """A sliced run that records what ran, on a fake clock it advances."""

    def __init__(self, name, log, clock, slices, cost=1.0):
        self.name, self.log, self.clock, self.cost = name, log, clock, cost
        self.slices = slices
        log.append((name, "setup", slices))

    def advance(self, k):
        self.log.append((self.name, k, gc.isenabled()))
        self.clock[0] += self.cost

    def finish(self):
        self.log.append((self.name, "finish", None))
        self.clock[0] += 10 * self.cost
        return {"mine": self.name}


@pytest.fixture
def fake_clock(monkeypatch):
    clock = [0.0]
    import blf_drake.bench.rounds as rounds
    import blf_drake.bench.slices as slices

    monkeypatch.setattr(rounds.time, "perf_counter", lambda: clock[0])
    monkeypatch.setattr(rounds.time, "process_time", lambda: clock[0] / 2)
    assert slices.time is rounds.time
    return clock


def test_contestants_take_turns_slice_by_slice(fake_clock):
    log = []
    costs = {"a": 1.0, "b": 2.0, "c": 3.0}
    cases = {
        name: (lambda n, s, cost=cost: _Recorded(n, log, fake_clock, s, cost))
        for name, cost in costs.items()
    }
    cases = {name: (lambda s, n=name, f=make: f(n, s)) for name, make in cases.items()}
    entries, warm = interleave_slices(cases, rounds=lambda spent: 2, slices=3)

    # The warm-up: each case set up for one slice, run whole, in order.
    warmup, log[:] = log[:9], log[9:]
    assert warmup == [
        *[(n, "setup", 1) for n in "abc"],
        *[(n, 0, False) for n in "abc"],
        *[(n, "finish", None) for n in "abc"],
    ]
    assert warm["a"]["mine"] == "a" and warm["a"]["slices"] == 1
    # Round 0 forward, round 1 backward; within a round, slice k of every
    # case before slice k + 1 of any, the order turning every slice.
    per_round = 3 + 3 * 3 + 3
    for k, entry in enumerate(entries):
        ran = log[k * per_round : (k + 1) * per_round]
        order = list("abc") if k % 2 == 0 else list("cba")
        assert entry["order"] == order and entry["round"] == k
        slices = [step for step in ran if isinstance(step[1], int)]
        assert slices == [
            (n, j, False)
            for j in range(3)
            for n in (order if j % 2 == 0 else order[::-1])
        ]
        assert [n for n, what, _ in ran if what == "finish"] == order
        for name, cost in costs.items():
            # Three slices and the finish of the case's own cost, nothing else.
            assert entry["wall_s"][name] == pytest.approx(3 * cost + 10 * cost)
            assert entry["cpu_s"][name] == pytest.approx(entry["wall_s"][name] / 2)
            result = entry["results"][name]
            assert result["advance_wall_s"] == pytest.approx(3 * cost)
            assert result["finish_wall_s"] == pytest.approx(10 * cost)
            assert result["slices"] == 3 and result["mine"] == name
        began = entry["began_s"]
        assert sorted(began, key=began.get) == order
    assert gc.isenabled()


def test_the_round_count_comes_from_the_warmup(fake_clock):
    spent = []

    def rounds(seconds):
        spent.append(seconds)
        return 1

    make = {n: (lambda s, n=n: _Recorded(n, [], fake_clock, s, 2.0)) for n in "ab"}
    entries, _ = interleave_slices(make, rounds, slices=4)
    assert spent == [pytest.approx(2 * (2.0 + 20.0))] and len(entries) == 1
    entries, warm = interleave_slices(make, 3, slices=4, warmup=False)
    assert len(entries) == 3 and warm == {}
    with pytest.raises(ValueError, match="slices = 0"):
        interleave_slices(make, 1, slices=0)


@pytest.mark.parametrize("duration", [10.0, 0.2, 0.0105, 3.3333, 1e-4])
def test_slice_boundaries_lie_on_the_grid_and_end_at_the_duration(duration):
    times = slice_boundaries(duration, 100)
    assert times[-1] == duration
    assert 1 <= len(times) <= 100
    # The count a round runs gives these times again; one slice, the end.
    assert slice_boundaries(duration, len(times)) == times
    assert slice_boundaries(duration, 1) == [duration]
    assert all(b > a for a, b in itertools.pairwise(times))
    for t in times[:-1]:
        assert t / SLICE_QUANTUM_S == pytest.approx(round(t / SLICE_QUANTUM_S))
    if duration >= 100 * SLICE_QUANTUM_S:
        assert len(times) == 100
        gaps = np.diff([0.0, *times])
        assert gaps.max() - gaps.min() <= SLICE_QUANTUM_S + 1e-12


@pytest.mark.parametrize("duration", [0.0, -1.0, math.inf, math.nan])
def test_slice_boundaries_refuse_a_duration_that_is_not_a_length(duration):
    with pytest.raises(ValueError, match="duration"):
        slice_boundaries(duration)


def test_per_sample_slices_run_every_sample_once():
    seen = []
    arguments = [(i,) for i in range(103)]
    run = _PerSample(seen.append, arguments, 20)
    for k in range(20):
        run.advance(k)
    assert seen == list(range(103))
    assert run.finish() == {"samples": 103}


@pytest.mark.parametrize("integrator", list(INTEGRATORS))
def test_a_run_cut_in_slices_ends_where_the_whole_run_ends(integrator):
    """Slicing only adds boundaries where a step ends: Drake's loop on the
    iiwa14 ends 1 s later in the same state, cut in 100 slices or not."""
    prepared = prepare(load_scenario("iiwa14"))
    source = prepared.scenario.arm_source()
    diagram, plant = make_drake_idc_loop(source, prepared.trajectory)
    duration = 1.0
    boundaries = slice_boundaries(duration, 100)
    settings = INTEGRATORS[integrator]
    states, steps = [], []
    for slices in (1, len(boundaries)):
        run = _LoopRun(
            diagram, plant, prepared.q0, prepared.v0, duration, settings, None, slices
        )
        for k in range(slices):
            run.advance(k)
        stats = run.finish()
        context = run.simulator.get_context()
        assert context.get_time() == duration
        states.append(
            plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context))
        )
        steps.append(stats["steps"])
    np.testing.assert_allclose(states[1], states[0], rtol=0, atol=1e-6)
    # At most one step more per boundary.
    assert steps[0] <= steps[1] <= steps[0] + len(boundaries)
