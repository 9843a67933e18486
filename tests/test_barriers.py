"""The gain designs: gains, barrier terms and certified bounds."""

import numpy as np
import pytest

from blf_drake.law.barriers import (
    ConstantGain,
    LogBarrier,
    TanBarrier,
    make_gain_design,
)

DELTA = np.array([0.1, 0.05, 0.2])
K = np.array([0.5, 2.0, 1.0])
DESIGNS = [LogBarrier, TanBarrier, ConstantGain]


@pytest.mark.parametrize("design_class", DESIGNS)
def test_potential_gradient_is_gain_times_error(design_class, rng):
    """d(barrier term)/de_i = Ke_i(e) e_i: what puts eᵀ Ke ė into V̇."""
    design = design_class(k=K, Delta=DELTA)
    h = 1e-7
    for _ in range(20):
        e = rng.uniform(-0.95, 0.95, 3) * DELTA
        gradient = np.array(
            [
                (design.potential(e + h * unit) - design.potential(e - h * unit))
                / (2 * h)
                for unit in np.eye(3)
            ]
        )
        np.testing.assert_allclose(gradient, design.gain(e) * e, rtol=1e-5, atol=1e-9)


def test_gains_at_hand_computed_points():
    log = LogBarrier(k=K, Delta=DELTA)
    np.testing.assert_allclose(log.gain(np.zeros(3)), K / DELTA**2)
    np.testing.assert_allclose(log.gain(DELTA / 2), K / (0.75 * DELTA**2), rtol=1e-14)
    # tan(π/8) = √2 − 1, so at |e| = Δ/2 the tan gain is k (4 − 2√2).
    tan = TanBarrier(k=K, Delta=DELTA)
    np.testing.assert_allclose(
        tan.gain(DELTA / 2), K * (4 - 2 * np.sqrt(2)), rtol=1e-14
    )
    np.testing.assert_allclose(tan.gain(np.zeros(3)), K)
    np.testing.assert_allclose(ConstantGain(k=K, Delta=DELTA).gain(DELTA / 2), K)


def test_tan_with_unit_k_is_the_papers_second_design(rng):
    e = rng.uniform(-0.9, 0.9, 3) * DELTA
    paper = 1 + np.tan(np.pi / 2 * e**2 / DELTA**2) ** 2
    np.testing.assert_allclose(TanBarrier(k=np.ones(3), Delta=DELTA).gain(e), paper)


def test_barrier_terms_grow_without_bound_at_the_bound():
    """At |e| = (1 − ε) Δ the log term is ≥ (k/2) ln(1/(2ε)) and the tan term
    ≥ (kΔ²/π)(1/(πε) − 1): both grow without bound as ε → 0."""
    log, tan = LogBarrier(k=K, Delta=DELTA), TanBarrier(k=K, Delta=DELTA)
    k, D = K[0], DELTA[0]
    previous = (0.0, 0.0)
    for eps in (1e-2, 1e-4, 1e-6, 1e-8):
        e = np.array([(1 - eps) * D, 0.0, 0.0])
        terms = (log.potential(e), tan.potential(e))
        assert terms[0] >= 0.5 * k * np.log(1 / (2 * eps))
        assert terms[1] >= k * D**2 / np.pi * (1 / (np.pi * eps) - 1)
        assert terms[0] > previous[0] and terms[1] > previous[1]
        previous = terms


@pytest.mark.parametrize("design_class", [LogBarrier, TanBarrier])
@pytest.mark.parametrize("V0", [1e-3, 0.1, 3.0])
def test_certified_bound_is_where_the_barrier_term_reaches_V0(design_class, V0):
    """With all of V(0) in joint i's barrier term, |e_i| sits exactly at the bound."""
    design = design_class(k=K, Delta=DELTA)
    bound = design.certified_bound(V0)
    assert np.all(bound < DELTA)
    for i in range(3):
        e = np.zeros(3)
        e[i] = bound[i]
        np.testing.assert_allclose(design.potential(e), V0, rtol=1e-10)


def test_const_certifies_nothing():
    assert ConstantGain(k=K, Delta=DELTA).certified_bound(1.0) is None
    assert not ConstantGain(k=K, Delta=DELTA).constrains_error
    assert LogBarrier(k=K, Delta=DELTA).constrains_error


def test_bad_design_arguments():
    with pytest.raises(ValueError, match="unknown design 'square'"):
        make_gain_design("square", K, DELTA)
    with pytest.raises(ValueError, match=r"k = \[0.5, -2.0, 1.0\] must be > 0"):
        make_gain_design("log", K * [1, -1, 1], DELTA)
    with pytest.raises(ValueError, match=r"Delta = .* must be > 0"):
        make_gain_design("tan", K, DELTA * 0)
    with pytest.raises(ValueError, match="must match the number of joints"):
        make_gain_design("const", K[:2], DELTA)


@pytest.mark.parametrize("design_class", [LogBarrier, TanBarrier])
def test_gain_past_the_bound_is_held_at_the_cap(design_class):
    """Measured |e| ≥ Δ (noise, sampling): the gain is its value at the cap
    (1 − 1e-6) Δ, finite and positive, never the formula's tan branch past
    Δ (finite again) nor the log formula's negative value."""
    design = design_class(k=K, Delta=DELTA)
    cap = (1 - 1e-6) * DELTA
    np.testing.assert_allclose(design.cap, cap, rtol=1e-15)
    if design_class is TanBarrier:  # k (1 + tan²(π/2 (1 − ε)²)), computed here
        at_cap = K * (1 + np.tan(np.pi / 2 * (1 - 1e-6) ** 2) ** 2)
        assert np.all(at_cap > 1e10 * K)
    else:
        at_cap = K / (DELTA**2 * (1 - (1 - 1e-6) ** 2))
    np.testing.assert_allclose(design.gain(cap), at_cap, rtol=1e-9)
    just_below = design.gain((1 - 1e-5) * DELTA)
    for ratio in (1 - 1e-6, 1.0, 1.0 + 1e-9, 1.008, 1.5, 2.0, 10.0):
        for sign in (1.0, -1.0):
            gain = design.gain(sign * ratio * DELTA)
            assert np.all(np.isfinite(gain)) and np.all(gain > 0)
            assert np.all(gain >= just_below)
            np.testing.assert_allclose(gain, at_cap, rtol=1e-9)
            assert np.all(design.held_at_cap(sign * ratio * DELTA))
    # The formula itself past Δ: what the law no longer uses.
    assert np.all(design.gain_formula((1.5 * DELTA) ** 2) < 0.01 * at_cap)
    # Non-decreasing in |e| over 0..2Δ, and held only from the cap on.
    ratios = np.linspace(0.0, 2.0, 4001)
    gains = np.array([design.gain(x * DELTA) for x in ratios])
    assert np.all(np.diff(gains, axis=0) >= 0.0)
    assert not np.any(design.held_at_cap(0.999 * DELTA))


@pytest.mark.parametrize("design_class", DESIGNS)
def test_potential_gradient_is_the_unheld_gain_times_error(design_class, rng):
    """V̇'s barrier term uses the gradient of the potential, unheld."""
    design = design_class(k=K, Delta=DELTA)
    for _ in range(20):
        e = rng.uniform(-0.95, 0.95, 3) * DELTA
        np.testing.assert_allclose(
            design.potential_gradient(e), design.gain(e) * e, rtol=1e-15
        )
    e = (1 - 1e-7) * DELTA  # past the cap, inside Δ: the gradient still grows
    np.testing.assert_allclose(
        design.potential_gradient(e), design.gain_formula(e**2) * e, rtol=1e-15
    )


def test_const_has_no_cap():
    const = ConstantGain(k=K, Delta=DELTA)
    assert np.all(np.isinf(const.cap))
    assert not np.any(const.held_at_cap(10 * DELTA))
    np.testing.assert_allclose(const.gain(10 * DELTA), K)


@pytest.mark.parametrize("design_class", DESIGNS)
def test_potential_of_rows_is_each_rows_potential(design_class, rng):
    """Rows of samples (N, n) give one barrier term per row, as one sample does;
    the hand-computed sum of the per-joint terms for the log design."""
    design = design_class(k=K, Delta=DELTA)
    e = rng.uniform(-0.95, 0.95, (50, 3)) * DELTA
    rows = design.potential(e)
    assert rows.shape == (50,)
    np.testing.assert_allclose(rows, [design.potential(row) for row in e], rtol=1e-14)
    assert isinstance(design.potential(e[0]), float)
    if design_class is LogBarrier:
        by_hand = sum(
            0.5 * K[i] * np.log(DELTA[i] ** 2 / (DELTA[i] ** 2 - e[:, i] ** 2))
            for i in range(3)
        )
        np.testing.assert_allclose(rows, by_hand, rtol=1e-13)


@pytest.mark.parametrize("design_class", [LogBarrier, TanBarrier, ConstantGain])
def test_k_and_delta_are_given_by_name(design_class):
    """Swapped, k and Δ of the same shape would make a design that runs."""
    with pytest.raises(TypeError):
        design_class(K, DELTA)
    np.testing.assert_array_equal(design_class(Delta=DELTA, k=K).k, K)
