"""The bound V(0) certifies, computed here from the paper's formulas (not by
the library), and whether it reaches the barrier gain's cap (1 − 1e-6) Δ_i
(the ``certificate_margin`` premise)."""

import numpy as np

CAP = 1.0 - 1e-6


def certified_ratio(design: str, V0: float, k, Delta) -> np.ndarray | None:
    """|e_i|/Δ_i ≤ this from V ≤ V(0): log Δ √(1 − exp(−2V(0)/k)) (eq. (23)'s
    barrier term inverted), tan Δ √((2/π) arctan(π V(0)/(k Δ²))) (eq. (24)'s);
    None for const."""
    k, Delta = np.asarray(k, dtype=float), np.asarray(Delta, dtype=float)
    if design == "log":
        return np.sqrt(-np.expm1(-2.0 * V0 / k))
    if design == "tan":
        return np.sqrt(2.0 / np.pi * np.arctan(np.pi * V0 / (k * Delta**2)))
    return None


def margin_expected(design: str, V0: float, k, Delta) -> bool:
    """Whether ``certificate_margin`` must hold: the bound short of the cap."""
    ratio = certified_ratio(design, V0, k, Delta)
    return ratio is None or bool(np.all(ratio < CAP))


def assert_premises(report: dict, prepared, design: str) -> None:
    """Every premise holds but ``certificate_margin``, which holds exactly
    where the certified bound stays short of the cap; the conditions hold
    where all do."""
    gain = prepared.designs[design]
    margin = margin_expected(design, report["V_initial"], gain.k, prepared.Delta)
    premises = report["premises"]
    assert premises["certificate_margin"]["holds"] is margin, premises[
        "certificate_margin"
    ]
    for name, premise in premises.items():
        if name != "certificate_margin":
            assert premise["holds"] is True, (name, premise["detail"])
    assert report["theorem_conditions_hold"] is margin
