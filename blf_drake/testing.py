"""Assertions for your own tests (pytest or plain ``assert``-style): the
design card's claims on a run, with failure messages that name the joint,
the time, the value and the bound.

    from blf_drake import load_scenario, prepare, report_design, run_design
    from blf_drake.testing import assert_lyapunov_decreasing, assert_within_bounds

    def test_tan_keeps_the_bound():
        prepared = prepare(load_scenario("paper"))
        result = run_design(prepared, "tan")
        assert_within_bounds(result)
        assert_lyapunov_decreasing(result)
        assert_theorem_conditions(report_design(prepared, result))

Each raises ``AssertionError`` (what pytest reports) and returns nothing.
"""

from __future__ import annotations

import numpy as np

from blf_drake.formatting import seconds
from blf_drake.systems.simulation import SimulationResult


def _first(mask: np.ndarray) -> tuple[int, int]:
    """(sample, joint) of the first True of a (N, n) mask."""
    k = int(np.argmax(np.any(mask, axis=1)))
    return k, int(np.argmax(mask[k]))


def assert_within_bounds(result: SimulationResult, Delta=None) -> None:
    """|e_i(t)| < Δ_i at every logged sample of ``result`` (Δ: the run's own
    by default), and the run not stopped at the barrier or failed."""
    name = result.design
    if result.status in ("barrier_crossed", "failed"):
        raise AssertionError(f"{name}: the run ended {result.status}: {result.message}")
    Delta = result.Delta if Delta is None else np.asarray(Delta, dtype=float)
    e = np.abs(result.qd - result.q)
    out = e >= Delta
    if np.any(out):
        k, i = _first(out)
        ratio = e / Delta
        worst = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        raise AssertionError(
            f"{name}: |e_{i + 1}| = {e[k, i]:.6g} >= Δ_{i + 1} = {Delta[i]:.6g} at "
            f"t = {seconds(result.t[k])} s (the first of "
            f"{int(np.count_nonzero(out.any(1)))} samples out; worst "
            f"{ratio[worst]:.6g} Δ_{worst[1] + 1} at t = "
            f"{seconds(result.t[worst[0]])} s)"
        )
    if result.first_violation_time is not None:
        raise AssertionError(
            f"{name}: |e| left the bound between two logged samples, first at "
            f"t = {seconds(result.first_violation_time)} s"
        )


def assert_lyapunov_decreasing(result: SimulationResult, tol: float = 1e-9) -> None:
    """V̇ ≤ ``tol`` at every logged sample, and V never rises between two by
    more than ``tol`` · max(1, V(0)) (V̇ is computed from the state
    derivative, V from the state: two independent checks)."""
    name = result.design
    if result.V is None or result.Vdot is None:
        raise AssertionError(f"{name}: the run has no Lyapunov function logged")
    rising = result.Vdot > tol
    if np.any(rising):
        k = int(np.argmax(rising))
        raise AssertionError(
            f"{name}: V̇ = {result.Vdot[k]:.6g} > {tol:g} at "
            f"t = {seconds(result.t[k])} s "
            f"(the first of {int(np.count_nonzero(rising))} samples; largest "
            f"{np.max(result.Vdot):.6g})"
        )
    slack = tol * max(1.0, abs(float(result.V[0])))
    rise = np.diff(result.V)
    up = rise > slack
    if np.any(up):
        k = int(np.argmax(up))
        raise AssertionError(
            f"{name}: V rose by {rise[k]:.6g} from t = {seconds(result.t[k])} s to "
            f"{seconds(result.t[k + 1])} s (V = {result.V[k]:.6g} -> "
            f"{result.V[k + 1]:.6g};"
            f" allowed {slack:.3g})"
        )


def assert_theorem_conditions(report: dict) -> None:
    """Every premise of the theorem held on the run (a report of
    :func:`blf_drake.report_design`); the message lists each that did not,
    with its detail."""
    premises = report.get("premises")
    if premises is None:
        raise AssertionError(
            "the report has no premises: a baseline's run, which the theorem "
            "does not cover"
        )
    failed = {n: p for n, p in premises.items() if p.get("holds") is not True}
    if failed:
        lines = [
            f"  {n} ({'not decided' if p.get('holds') is None else 'failed'}): "
            f"{p.get('detail', '')}"
            for n, p in failed.items()
        ]
        raise AssertionError(
            f"{len(failed)} of the theorem's {len(premises)} premises did not "
            "hold:\n" + "\n".join(lines)
        )


def assert_within_a_priori_bound(report: dict, Delta) -> None:
    """max_t |e_i| ≤ the bound certified before the run over the scenario's
    ``uncertainty:`` set (the report's ``a_priori_e_bound``), every joint."""
    bound = report.get("a_priori_e_bound")
    if bound is None:
        raise AssertionError(
            "the report has no a_priori_e_bound: the scenario has no "
            "uncertainty: section, or the design no barrier"
        )
    peak = np.asarray(report["max_abs_e_over_delta"]) * np.asarray(Delta, dtype=float)
    over = peak > np.asarray(bound)
    if np.any(over):
        i = int(np.argmax(peak / np.asarray(bound)))
        raise AssertionError(
            f"max |e_{i + 1}| = {peak[i]:.6g} > the a-priori bound {bound[i]:.6g} "
            f"(joints past it: {', '.join(str(j + 1) for j in np.flatnonzero(over))})"
        )
