"""The figures show the logged data: lines equal the results, bounds sit at ±Δ,
the gain curves equal the designs, and the V̇ bound is −β‖x‖², the paper's
eq. (33). Axes carry the joints' units (m and N on a prismatic joint), and θ
entries their meaning: the paper's p1, p2, p3 are checked against the arm."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.image import imread

from blf_drake.cli.main import format_table
from blf_drake.model.parameter_labels import parameter_description
from blf_drake.outputs import gain_plots, parameter_plots, plots
from blf_drake.outputs.plot_layout import DPI, FactorInLabels, decimate
from blf_drake.scenario import (
    build_loop,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.systems.diagram import MakeRegressor

DURATION = 1.0


@pytest.fixture(scope="module")
def paper():
    prepared = prepare(load_scenario("paper"))
    results = {
        name: run_design(prepared, name, duration=DURATION) for name in prepared.designs
    }
    return prepared, results


def _visible_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def _data_lines(ax):
    """The time-series lines of an axes (not the axhline bounds)."""
    return [line for line in ax.get_lines() if line.get_linestyle() == "-"]


def _stopped_early(result, fraction=0.5):
    """The same run as if it had stopped part-way, logged without analysis."""
    end = int(len(result.t) * fraction)
    series = {k: getattr(result, k)[:end] for k in ("t", "q", "v", "qd", "qd_dot")}
    series.update(tau=result.tau[:end], theta_hat=result.theta_hat[:end])
    return dataclasses.replace(
        result,
        status="barrier_crossed",
        e=None,
        r=None,
        Ke=None,
        V=None,
        Vdot=None,
        **series,
    )


def test_write_scenario_figures_writes_every_png(paper, tmp_path):
    prepared, results = paper
    folder = tmp_path / "figures"
    paths = plots.write_scenario_figures(prepared, results, folder)
    expected = {"tracking_error", "torques", "gain_designs", "certified_bounds"}
    for name in prepared.designs:
        expected |= {f"parameters_{name}", f"lyapunov_{name}"}
    assert {path.stem for path in paths} == expected
    assert sorted(folder.iterdir()) == sorted(paths)
    for path in paths:
        image = imread(path)
        assert image.ndim == 3 and image.shape[2] in (3, 4), path.name
        assert image.shape[0] > 300 and image.shape[1] > 500, path.name
        rgb = np.round(image[..., :3] * 255).astype(np.uint32)
        colors = np.unique(rgb[..., 0] << 16 | rgb[..., 1] << 8 | rgb[..., 2])
        assert colors.size > 20, f"{path.name} looks blank"


def test_tracking_error_lines_are_the_logged_errors(paper):
    prepared, results = paper
    Delta = prepared.designs["log"].Delta
    fig = plots.plot_tracking_errors(results, Delta, "paper")
    axes = _visible_axes(fig)
    assert len(axes) == len(Delta)
    assert "paper" in fig.get_suptitle()
    for i, ax in enumerate(axes):
        lines = _data_lines(ax)
        assert [line.get_label() for line in lines] == list(results)
        for line, result in zip(lines, results.values(), strict=True):
            np.testing.assert_allclose(line.get_xdata(), result.t)
            np.testing.assert_allclose(line.get_ydata(), result.e[:, i])
        bounds = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        levels = sorted(float(line.get_ydata()[0]) for line in bounds)
        np.testing.assert_allclose(levels, [-Delta[i], Delta[i]])
        assert ax.get_ylabel() == f"e_{i + 1} [rad]"


def test_a_run_that_stopped_early_without_analysis_is_plotted(paper, tmp_path):
    prepared, results = paper
    short = {name: _stopped_early(r) for name, r in results.items()}
    fig = plots.plot_tracking_errors(short, prepared.designs["log"].Delta, "paper")
    for i, ax in enumerate(_visible_axes(fig)):
        for line, result in zip(_data_lines(ax), short.values(), strict=True):
            np.testing.assert_allclose(line.get_ydata(), (result.qd - result.q)[:, i])
            assert len(line.get_xdata()) == len(results["log"].t) // 2
    assert _data_lines(fig.axes[0])[0].get_label() == "log (barrier_crossed)"
    paths = plots.write_scenario_figures(prepared, short, tmp_path)
    assert not [path for path in paths if path.stem.startswith("lyapunov")]
    with pytest.raises(ValueError, match="logged no e, r, Ke, V, Vdot"):
        plots.plot_lyapunov(short["log"], prepared.gains, "paper")


@pytest.mark.parametrize("joint", [0, 1])
def test_gain_design_curves_are_the_designs_gains(paper, joint):
    prepared, _ = paper
    fig = gain_plots.plot_gain_designs(prepared.designs, joint=joint)
    ax_K, ax_U = fig.axes
    assert ax_K.get_yscale() == "log"
    lines = ax_K.get_lines()
    assert len(lines) == len(prepared.designs)
    for line, (name, design) in zip(lines, prepared.designs.items(), strict=True):
        assert line.get_label().startswith(f"{name}, k = ")
        s = np.asarray(line.get_xdata())
        assert s.min() > -1.0 and s.max() < 1.0
        for index in (0, 57, s.size // 2, s.size - 1):
            e = np.zeros(design.k.size)
            e[joint] = s[index] * design.Delta[joint]
            np.testing.assert_allclose(
                line.get_ydata()[index], design.gain(e)[joint], rtol=1e-12
            )
    # The barrier term is 0 at e = 0 and grows with |e|.
    for line in ax_U.get_lines():
        y = np.asarray(line.get_ydata())
        np.testing.assert_allclose(y[y.size // 2], 0.0, atol=1e-15)
        assert np.all(np.diff(y[y.size // 2 :]) > 0)


@pytest.mark.parametrize("design", ["log", "tan", "const"])
def test_lyapunov_rate_bound_is_minus_beta_x_squared(paper, design):
    prepared, results = paper
    result, gains = results[design], prepared.gains
    fig = plots.plot_lyapunov(result, gains, "paper")
    ax_V, ax_Vdot = fig.axes
    np.testing.assert_allclose(ax_V.get_lines()[0].get_ydata(), result.V)
    measured, bound_line = ax_Vdot.get_lines()
    np.testing.assert_allclose(measured.get_ydata(), result.Vdot)
    bound = np.asarray(bound_line.get_ydata())
    # β of the paper's eq. (32), per sample; eq. (33) with ‖x‖² = ‖r‖² + ‖e‖².
    beta = np.minimum(
        gains.Kr.min(), (result.Ke * gains.alpha).min(axis=1) - 1 / (4 * gains.kn)
    )
    x_squared = (result.r**2).sum(axis=1) + (result.e**2).sum(axis=1)
    np.testing.assert_allclose(bound, -beta * x_squared, rtol=1e-12)
    assert np.all(bound <= 0.0)
    np.testing.assert_allclose(bound_line.get_xdata(), result.t)


def test_parameter_estimates_against_the_controllers_theta(paper):
    prepared, results = paper
    theta, names = plots.true_parameters(prepared)
    np.testing.assert_allclose(theta, build_loop(prepared, "log").controller.theta)
    result = results["tan"]
    fig = plots.plot_parameter_estimates(result, theta, names, "paper")
    axes = _visible_axes(fig)
    assert len(axes) == len(names) == result.theta_hat.shape[1]
    for j, ax in enumerate(axes):
        estimate, true = ax.get_lines()
        np.testing.assert_allclose(estimate.get_ydata(), result.theta_hat[:, j])
        np.testing.assert_allclose(true.get_ydata(), [theta[j], theta[j]])
        assert names[j] in estimate.get_label()


def test_many_parameters_are_grouped_each_drawn_once(paper):
    """50 parameters of no known body: 5 axes of 10 errors θ̂_j − θ_j each,
    every parameter once, lines equal to the errors where drawn."""
    _, results = paper
    result = results["log"]
    p = 50
    theta = np.arange(p, dtype=float)
    many = dataclasses.replace(result, theta_hat=np.outer(result.t, theta))
    names = [f"theta{j}" for j in range(p)]
    fig = plots.plot_parameter_estimates(many, theta, names, "arm")
    axes = _visible_axes(fig)
    assert len(axes) == 5
    drawn = _grouped_lines(axes, names)
    assert sorted(drawn) == list(range(p))
    for j, line in drawn.items():
        _assert_samples_of(line, result.t, many.theta_hat[:, j] - theta[j])
    assert axes[0].get_title() == "parameters (1/5): peak 9"
    _assert_texts_fit(fig)
    with pytest.raises(ValueError, match="do not match"):
        plots.plot_parameter_estimates(many, theta, names[:-1], "arm")


def _grouped_lines(axes, names) -> dict:
    """{j: the line of parameter j} over the grouped figure's axes, each
    parameter in the axes of its group, under its short name."""
    groups = parameter_plots.parameter_groups(names)
    assert len(groups) == len(axes)
    drawn = {}
    for ax, (heading, members, shorts) in zip(axes, groups, strict=True):
        assert ax.get_title().startswith(f"{heading}: peak ")
        lines = _data_lines(ax)
        assert [line.get_label() for line in lines] == [
            short if len(short) <= 24 else f"{short[:12]}…{short[-11:]}"
            for short in shorts
        ]
        assert [line.get_label() for line in ax.get_legend().get_lines()] == [
            line.get_label() for line in lines
        ]
        (zero,) = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        np.testing.assert_array_equal(zero.get_ydata(), [0.0, 0.0])
        drawn.update(zip(members, lines, strict=True))
    return drawn


def _assert_samples_of(line, t, y):
    """The line draws samples of (t, y) in time order, with y's max and min
    (and its first and last sample) exactly: at most two a pixel column."""
    x, drawn = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    index = np.searchsorted(t, x)
    np.testing.assert_array_equal(t[index], x)
    assert np.all(np.diff(index) > 0)
    np.testing.assert_array_equal(drawn, y[index])
    assert drawn.max() == y.max() and drawn.min() == y.min()
    assert index[0] == 0 and index[-1] == len(t) - 1
    assert len(x) <= max(len(t), 2 * parameter_plots.LINE_BUCKETS + 2)


def _drawn_texts(fig) -> list:
    """[(owner axes or None, text, its box in pixels)] of every text the
    rendered figure shows: titles, axis labels, the tick labels inside the
    limits, the axes' factors (×10⁻⁶), legends, the figure's own texts."""
    fig.set_dpi(DPI)  # as written
    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    found = [(None, text) for text in fig.texts]  # the suptitle among them
    for legend in fig.legends:
        found += [(None, t) for t in (legend.get_title(), *legend.get_texts())]
    for ax in _visible_axes(fig):
        texts = [ax.title, ax.xaxis.label, ax.yaxis.label]
        texts += [ax.xaxis.get_offset_text(), ax.yaxis.get_offset_text()]
        for axis, limits in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            low, high = sorted(limits)
            slack = 1e-9 * (high - low)
            texts += [
                tick.label1
                for tick in axis.get_major_ticks()
                if low - slack <= tick.get_loc() <= high + slack
            ]
        if ax.get_legend() is not None:
            legend = ax.get_legend()
            texts += [legend.get_title(), *legend.get_texts()]
        found += [(ax, text) for text in texts]
    return [
        (owner, text, text.get_window_extent(renderer))
        for owner, text in found
        if text.get_visible() and text.get_text().strip()
    ]


def _overlap(a, b, slack=0.5) -> bool:
    return (
        min(a.x1, b.x1) - max(a.x0, b.x0) > slack
        and min(a.y1, b.y1) - max(a.y0, b.y0) > slack
    )


def _assert_texts_fit(fig):
    """Every text inside the figure, none over another, none over an axes
    but its own (tick labels touch theirs)."""
    texts = _drawn_texts(fig)
    assert len(texts) > 10
    frame = fig.bbox
    axes = _visible_axes(fig)
    for k, (owner, text, box) in enumerate(texts):
        shown = repr(text.get_text())
        assert frame.x0 - 0.5 <= box.x0 and box.x1 <= frame.x1 + 0.5, shown
        assert frame.y0 - 0.5 <= box.y0 and box.y1 <= frame.y1 + 0.5, shown
        for ax in axes:
            if ax is not owner:
                assert not _overlap(box, ax.bbox), f"{shown} over {ax.get_title()}"
        for _, other, other_box in texts[k + 1 :]:
            assert not _overlap(box, other_box), f"{shown} over {other.get_text()!r}"


@pytest.fixture(scope="module")
def iiwa14():
    """The 7-dof arm's 55 base parameters, a 2.5 s tan run (2501 samples:
    more than the figure's lines keep)."""
    prepared = prepare(load_scenario("iiwa14"))
    return prepared, {"tan": run_design(prepared, "tan", duration=2.5)}


def test_the_iiwa14s_55_parameters_in_nine_readable_axes(iiwa14):
    """One axes per body (link_2 … link_ee, the joints' damping, their
    reflected inertia), at most 10 lines each, the whole figure on a screen
    at 100 %; each line s_j (θ̂_j − θ_j), its max and min exact."""
    prepared, results = iiwa14
    result = results["tan"]
    (fig,) = parameter_plots.parameter_figures(prepared, results, "iiwa14").values()
    axes = _visible_axes(fig)
    assert len(axes) == 9
    width, height = fig.get_size_inches() * DPI
    assert width <= 1920 and height <= 1080
    theta, names = plots.true_parameters(prepared)
    assert len(names) == 55
    scale = parameter_plots.torque_scale(prepared, result.t)
    drawn = _grouped_lines(axes, names)
    assert sorted(drawn) == list(range(55))
    error = (result.theta_hat - theta) * scale
    for j, line in drawn.items():
        _assert_samples_of(line, result.t, error[:, j])
        assert len(line.get_xdata()) < len(result.t)  # thinned
    titles = [ax.get_title() for ax in axes]
    assert titles[0].startswith("link_2: peak ")
    assert titles[-2].startswith("joint damping: peak ")
    assert titles[-1].startswith("reflected inertia: peak ")
    peak = np.abs(error[:, [j for j, _ in _members(names, "link_2")]]).max()
    assert titles[0] == f"link_2: peak {peak:.2g} N·m"
    assert [ax.get_ylabel() for ax in axes[::3]] == ["s_j (θ̂_j − θ_j) [N·m]"] * 3
    (note,) = [text for text in fig.texts if text.get_text() != fig.get_suptitle()]
    assert "RMS over the run of ‖Yd_j(t)‖" in note.get_text().replace("\n", " ")
    assert "theta_hat_final" in note.get_text()
    _assert_texts_fit(fig)


def _members(names, group):
    return [
        (j, short)
        for heading, members, shorts in parameter_plots.parameter_groups(names)
        if heading == group
        for j, short in zip(members, shorts, strict=True)
    ]


def test_the_torque_scale_is_the_rms_of_each_desired_regressor_column(iiwa14):
    prepared, results = iiwa14
    t = results["tan"].t[:40]
    regressor = MakeRegressor(prepared.plant, prepared.scenario.regressor)
    Yd = np.array([regressor.calc(*prepared.trajectory.Eval(tk)) for tk in t])
    expected = np.sqrt(np.mean(np.sum(Yd**2, axis=1), axis=0))
    np.testing.assert_allclose(
        parameter_plots.torque_scale(prepared, t), expected, rtol=1e-9, atol=1e-12
    )
    assert expected.min() > 0.0  # every base parameter acts along the path


def test_long_and_unknown_names_still_fit(paper):
    """Names far longer than a legend or a title holds are cut, with "…"; a
    body of 14 parameters is split in two axes; axes factors ×10⁻⁷ and
    ×10⁴; nothing overlaps."""
    body = "a_body_with_a_name_much_longer_than_any_axes_title"
    kinds = ["m", "mcx", "mcy", "mcz"]
    kinds += [f"I{axes}" for axes in ("xx", "yy", "zz", "xy", "xz", "yz")]
    names = [f"{body}.{kind}" for kind in kinds]
    names += [f"{body}.{kind} + 0.5*other.m" for kind in kinds[:4]]
    names += [f"an_unknown_parameter_with_a_long_name_{k}" for k in range(3)]
    t = np.linspace(0.0, 3.0, 3001)
    theta = np.linspace(1e-7, 2e4, len(names))
    theta[:10] = 1e-7  # one axes of errors of 1e-7, the others up to 1e4
    theta_hat = theta * (1.0 + np.outer(np.sin(7.0 * t), np.ones(len(names))))
    result = dataclasses.replace(paper[1]["tan"], t=t, theta_hat=theta_hat)
    scale = np.ones(len(names))
    fig = plots.plot_parameter_estimates(result, theta, names, "arm", scale=scale)
    axes = _visible_axes(fig)
    assert len(axes) == 3
    drawn = _grouped_lines(axes, names)
    assert sorted(drawn) == list(range(len(names)))
    for j, line in drawn.items():
        _assert_samples_of(line, t, theta_hat[:, j] - theta[j])
    assert axes[0].get_title().startswith("a_body_with_a…y_axes_title (1/2): peak")
    assert drawn[16].get_label() == "an_unknown_p…long_name_2"
    _assert_texts_fit(fig)
    # Each y tick label is its value, the power of ten in it (1.0e-7, 1e4).
    for ax in axes:
        labels = [t for _, t, _ in _drawn_texts(fig) if t in ax.get_yticklabels()]
        assert len(labels) >= 3
        for label in labels:
            value = float(label.get_text().replace("\N{MINUS SIGN}", "-"))
            assert value == pytest.approx(label.get_position()[1], abs=1e-12)
    assert "1.0e-7" in {t.get_text() for t in axes[0].get_yticklabels()}


def test_the_paper_arms_five_parameters_keep_an_axes_each(paper):
    """θ̂_j against θ_j, titled with what each is, every text clear."""
    prepared, results = paper
    (fig,) = parameter_plots.parameter_figures(
        prepared, {"tan": results["tan"]}, "paper"
    ).values()
    assert len(_visible_axes(fig)) == 5
    assert "parameter estimates" in fig.get_suptitle()
    _assert_texts_fit(fig)


def test_decimated_lines_keep_every_max_and_min():
    rng = np.random.default_rng(7)
    for n, buckets in ((5, 1), (2001, 7), (5001, 500), (30001, 500), (30001, 640)):
        x = np.linspace(0.0, 1.0, n)
        y = np.cumsum(rng.standard_normal(n))
        y[rng.integers(n)] += 50.0  # a spike of one sample
        kept_x, kept_y = decimate(x, y, buckets)
        if n <= 4 * buckets:
            assert kept_x is x and kept_y is y
            continue
        index = np.searchsorted(x, kept_x)
        np.testing.assert_array_equal(y[index], kept_y)
        assert np.all(np.diff(index) > 0) and index[0] == 0 and index[-1] == n - 1
        assert len(index) <= 2 * buckets + 2
        size = -(-n // buckets)
        for start in range(0, n, size):  # each pixel column's extremes
            inside = (index >= start) & (index < start + size)
            assert kept_y[inside].max() == y[start : start + size].max()
            assert kept_y[inside].min() == y[start : start + size].min()
    y = np.arange(10000.0)
    y[17] = np.nan  # a gap: kept whole, as it is drawn
    assert decimate(y, y, 10)[1] is y


@pytest.mark.parametrize(
    "ticks, labels",
    [
        (
            [-1e-6, -5e-7, 0.0, 5e-7, 1e-6],
            ["−1.0e-6", "−0.5e-6", "0", "0.5e-6", "1.0e-6"],
        ),
        ([0.0, 0.25, 0.5], ["0", "0.25", "0.50"]),
        ([-1e4, 0.0, 1e4, 2e4], ["−1e4", "0", "1e4", "2e4"]),
        ([0.2, 0.2001, 0.2002], ["0.2000", "0.2001", "0.2002"]),
        ([-15.0, -10.0, -5.0, 0.0], ["−15", "−10", "−5", "0"]),
    ],
)
def test_tick_labels_carry_their_power_of_ten(ticks, labels):
    assert FactorInLabels().format_ticks(ticks) == labels


def test_the_true_line_follows_the_true_arm(tmp_path):
    """θ scaled by 1.5 from the start and a payload from t = 0.5 s: the
    dashed θ_j is the simulated arm's, the sample at 0.5 s the one before."""
    text = find_scenario("paper").read_text().replace("duration: 20.0", "duration: 1.0")
    faults = (
        "faults: {true_theta_scale: [1.5], payload: {mass: 0.5, time: 0.5, "
        "position: [0.5, 0.02, 0.0]}}\n"
    )
    prepared = prepare(parse_scenario(text + faults))
    result = run_design(prepared, "tan")
    regressor = MakeRegressor(prepared.plant, prepared.scenario.regressor)
    before, after = (regressor.parameters(c) for _, c in prepared.true_segments())
    nominal, names = plots.true_parameters(prepared)
    assert not np.allclose(before, nominal) and not np.allclose(before, after)
    theta = parameter_plots.true_theta(prepared, result.t)
    change = int(np.searchsorted(result.t, 0.5))
    assert result.t[change] == pytest.approx(0.5)
    np.testing.assert_array_equal(theta[: change + 1], np.tile(before, (change + 1, 1)))
    np.testing.assert_array_equal(
        theta[change + 1 :], np.tile(after, (1000 - change, 1))
    )
    fig = plots.plot_parameter_estimates(result, theta, names, "paper")
    for j, ax in enumerate(_visible_axes(fig)):
        _, true = ax.get_lines()
        _assert_samples_of(true, result.t, theta[:, j])
        assert true.get_linestyle() == "--"
    paths = plots.write_scenario_figures(prepared, {"tan": result}, tmp_path)
    assert tmp_path / "parameters_tan.png" in paths


def test_certified_bound_bars(paper):
    prepared, results = paper
    fig = gain_plots.plot_certified_bounds(results, prepared.designs, "paper")
    (ax,) = fig.axes
    filled = [bar for bar in ax.patches if bar.get_fill()]
    hollow = [bar for bar in ax.patches if not bar.get_fill()]
    n = len(prepared.q0)
    simulated, certified = [], []
    for name, result in results.items():
        design = prepared.designs[name]
        simulated += list(np.abs(result.e).max(axis=0) / design.Delta)
        bound = design.certified_bound(result.V_initial)
        if bound is not None:
            certified += list(bound / design.Delta)
    np.testing.assert_allclose([bar.get_height() for bar in filled], simulated)
    np.testing.assert_allclose([bar.get_height() for bar in hollow], certified)
    assert len(filled) == n * len(results)
    assert len(hollow) == n * (len(results) - 1)  # const certifies nothing


def test_an_error_near_its_bound_gets_a_zoomed_inset(paper):
    prepared, results = paper
    Delta = prepared.designs["log"].Delta
    # Scaled so that joint 1 peaks at 0.95 Δ_1 (and joint 2 stays far inside).
    scale = 0.95 * Delta[0] / np.abs(results["log"].e[:, 0]).max()
    near = {k: dataclasses.replace(r, e=r.e * scale) for k, r in results.items()}
    fig = plots.plot_tracking_errors(near, Delta, "paper")
    ax_1, ax_2 = _visible_axes(fig)
    assert not ax_2.child_axes
    (inset,) = ax_1.child_axes
    *zoomed, bound = inset.get_lines()
    for zoom, line in zip(zoomed, _data_lines(ax_1), strict=True):
        np.testing.assert_allclose(zoom.get_ydata(), line.get_ydata())
    np.testing.assert_allclose(np.abs(bound.get_ydata()), Delta[0])
    low, high = sorted(np.abs(inset.get_ylim()))
    peak = max(np.abs(r.e[:, 0]).max() for r in near.values())
    assert low <= 0.8 * Delta[0] + 1e-12 and high >= max(peak, Delta[0])


def test_baselines_join_the_comparison_figures(tmp_path):
    prepared = prepare(load_scenario("compare"))
    results = {name: run_design(prepared, name, 0.3) for name in ("tan", "idc_exact")}
    paths = {p.name for p in plots.write_scenario_figures(prepared, results, tmp_path)}
    assert {
        "tracking_error.png",
        "parameters_idc_exact.png",
        "lyapunov_tan.png",
    } <= paths
    assert "lyapunov_idc_exact.png" not in paths  # no Lyapunov function
    figure = plots.plot_tracking_errors(results, prepared.Delta, "compare")
    labels = {line.get_label() for line in figure.axes[0].get_lines()}
    assert {"tan", "idc_exact"} <= labels


def test_the_lyapunov_rate_axis_says_how_to_read_it(paper):
    prepared, results = paper
    fig = plots.plot_lyapunov(results["tan"], prepared.gains, "paper")
    _, ax_Vdot = fig.axes
    assert ax_Vdot.get_yscale() == "symlog"
    assert "symmetric log axis" in ax_Vdot.get_title()
    assert "lower is a faster decrease" in ax_Vdot.get_title()
    assert "(33)" in ax_Vdot.get_lines()[1].get_label()


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["above", "below"])
@pytest.mark.parametrize("peak_time", [0.15, 0.5, 0.85])
def test_the_zoom_insets_tick_labels_clear_the_bound_and_the_axes(
    paper, peak_time, sign
):
    """Wherever the inset goes, its ticks are labelled on its far side from
    the data, no label sits on the ±Δ line, and every one is inside the axes
    (none clipped by the figure's edge, none over the axes' own labels)."""
    prepared, results = paper
    Delta = prepared.designs["log"].Delta
    result = results["log"]
    e = result.e.copy()
    e[:, 0] = sign * 0.97 * Delta[0] * np.exp(-(((result.t - peak_time) / 0.05) ** 2))
    fig = plots.plot_tracking_errors(
        {"log": dataclasses.replace(result, e=e)}, Delta, "paper"
    )
    FigureCanvasAgg(fig).draw()
    ax = _visible_axes(fig)[0]
    (inset,) = ax.child_axes
    assert inset.xaxis.get_ticks_position() == ("top" if sign > 0 else "bottom")
    bound_y = ax.transData.transform((0.0, sign * Delta[0]))[1]
    (t0, t1), (y0, y1) = inset.get_xlim(), inset.get_ylim()
    labels = [  # those drawn: the locator's ticks inside the inset's limits
        label
        for label in inset.get_xticklabels()
        if label.get_text() and t0 <= label.get_position()[0] <= t1
    ] + [
        label
        for label in inset.get_yticklabels()
        if label.get_text() and y0 <= label.get_position()[1] <= y1
    ]
    assert len(labels) >= 4
    frame = ax.bbox
    for label in labels:
        box = label.get_window_extent()
        assert not box.y0 <= bound_y <= box.y1, label.get_text()
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1, label.get_text()
        assert frame.y0 <= box.y0 and box.y1 <= frame.y1, label.get_text()


def test_the_paper_parameters_are_what_their_titles_say(paper):
    """p1 = m1 lc1² + m2 (l1² + lc2²) + I1 + I2, p2 = m2 lc2² + I2,
    p3 = m2 l1 lc2, fd_i the joint damping: from the arm's own links."""
    prepared, results = paper
    plant = prepared.plant
    context = plant.CreateDefaultContext()
    link_1, link_2 = (plant.GetBodyByName(name) for name in ("link_1", "link_2"))
    m1, m2 = (link.default_mass() for link in (link_1, link_2))
    lc1, lc2 = (link.default_com()[0] for link in (link_1, link_2))
    I1, I2 = (
        link.default_spatial_inertia()
        .Shift(link.default_com())
        .CalcRotationalInertia()
        .get_moments()[2]
        for link in (link_1, link_2)
    )
    joint_2 = plant.GetJointByName("joint_2")
    l1 = joint_2.frame_on_parent().GetFixedPoseInBodyFrame().translation()[0]
    damping = [
        plant.GetJointByName(f"joint_{i}").GetDampingVector(context)[0] for i in (1, 2)
    ]
    theta, names = plots.true_parameters(prepared)
    assert names == ["p1", "p2", "p3", "fd1", "fd2"]
    np.testing.assert_allclose(
        theta,
        [
            m1 * lc1**2 + m2 * (l1**2 + lc2**2) + I1 + I2,
            m2 * lc2**2 + I2,
            m2 * l1 * lc2,
            *damping,
        ],
        rtol=1e-12,
    )
    fig = plots.plot_parameter_estimates(results["tan"], theta, names, "paper")
    titles = [ax.get_title() for ax in _visible_axes(fig)]
    assert titles[0] == "p1 [kg·m²]\n= m1 lc1² + m2 (l1² + lc2²) + I1 + I2"
    assert titles[1] == "p2 [kg·m²]\n= m2 lc2² + I2"
    assert titles[2] == "p3 [kg·m²]\n= m2 l1 lc2"
    assert titles[3] == "fd1 [N·m·s/rad]\nviscous friction of joint 1"
    (legend,) = fig.legends
    note = legend.get_title().get_text().replace("\n", " ")
    assert "lc_i: joint i to that centre" in note


@pytest.mark.parametrize(
    "name, prismatic, expected",
    [
        ("link_1.m", (), ("link_1.m", "", "kg")),
        ("link_1.mcy", (), ("link_1.mcy", "", "kg·m")),
        ("link_1.Ixz", (), ("link_1.Ixz", "", "kg·m²")),
        ("joint_1.damping", (), ("joint_1.damping", "", "N·m·s/rad")),
        ("joint_3.damping", ("joint_3",), ("joint_3.damping", "", "N·s/m")),
        (
            "joint_3.reflected_inertia",
            ("joint_3",),
            ("joint_3.reflected_inertia", "", "kg"),
        ),
        (
            "link_2.mcy + 0.2045*link_3.m + link_3.mcz - 0.42*link_4.m",
            (),
            ("link_2.mcy + 3 terms", "", "kg·m"),
        ),
        (
            "joint_1.reflected_inertia + link_1.Izz",
            (),
            ("joint_1.reflected_inertia + 1 term", "", "kg·m²"),
        ),
        ("theta7", (), ("theta7", "", "")),
    ],
)
def test_parameter_descriptions(name, prismatic, expected):
    assert parameter_description(name, prismatic) == expected


THREE_LINK = """directives:
- add_model: {{name: arm, file: package://my_arm/urdf/three_link.urdf}}
package_map: {{my_arm: {models}}}
regressor: automatic
duration: 0.05
trajectory: {{kind: sine_ramp, amplitude: [0.1, 0.1, 0.02], frequency: 1.0,
  offset: [0.0, 0.0, 0.1]}}
initial_state: {{q: [0.01, 0.01, 0.1], v: [0.0, 0.0, 0.0]}}
controller:
  alpha: [2.0, 2.0, 2.0]
  Kr: [1.0, 1.0, 1.0]
  Delta: [0.1, 0.1, 0.05]
  Gamma: [1.0]
  designs: {{tan: {{k: [1.0, 1.0, 1.0]}}}}
"""


@pytest.fixture(scope="module")
def three_link():
    """Revolute joints 1, 2 and the prismatic joint 3 of the test package."""
    models = Path(__file__).parent / "models" / "my_arm_package"
    prepared = prepare(parse_scenario(THREE_LINK.format(models=models)))
    return prepared, {"tan": run_design(prepared, "tan")}


def test_a_prismatic_joint_is_in_metres_and_newtons(three_link, tmp_path):
    prepared, results = three_link
    paths = plots.write_scenario_figures(prepared, results, tmp_path)
    assert {p.stem for p in paths} >= {"tracking_error", "torques", "parameters_tan"}
    units = [("rad", "N·m"), ("rad", "N·m"), ("m", "N")]
    errors = plots.plot_tracking_errors(results, prepared.Delta, "arm", units)
    assert [ax.get_ylabel() for ax in _visible_axes(errors)] == [
        "e_1 [rad]",
        "e_2 [rad]",
        "e_3 [m]",
    ]
    torques = plots.plot_torques(results, "arm", units)
    assert [ax.get_ylabel() for ax in _visible_axes(torques)][2] == "τ_3 [N]"
    gains = gain_plots.plot_gain_designs(prepared.designs, joint=2, joint_units=units)
    assert gains.axes[0].get_ylabel() == "Ke_3(e) [N/m]"
    theta, names = plots.true_parameters(prepared)
    fig = plots.plot_parameter_estimates(
        results["tan"], theta, names, "arm", plant=prepared.plant, grouped=False
    )
    titles = dict(
        zip(names, (ax.get_title() for ax in _visible_axes(fig)), strict=True)
    )
    assert titles["joint_3.damping"] == "joint_3.damping [N·s/m]"
    assert titles["joint_3.reflected_inertia"] == "joint_3.reflected_inertia [kg]"
    assert titles["joint_1.damping"] == "joint_1.damping [N·m·s/rad]"
    assert titles["link_3.mcx"] == "link_3.mcx [kg·m]"
    # Grouped (its 46 parameters' default), unscaled: each entry in its unit.
    fig = plots.plot_parameter_estimates(
        results["tan"], theta, names, "arm", plant=prepared.plant
    )
    labels = {
        ax.get_title().split(":")[0]: [line.get_label() for line in _data_lines(ax)]
        for ax in _visible_axes(fig)
    }
    assert labels["joint damping"] == [
        "joint_1 [N·m·s/rad]",
        "joint_2 [N·m·s/rad]",
        "joint_3 [N·s/m]",
    ]
    assert labels["reflected inertia"][2] == "joint_3 [kg]"
    assert labels["link_3"][1] == "mcx [kg·m]"
    _assert_texts_fit(fig)
    # As written, in N·m: the joints' factor ×10⁻⁶ above the axes, clear.
    (scaled,) = parameter_plots.parameter_figures(prepared, results, "arm").values()
    assert _visible_axes(scaled)[0].get_ylabel() == "s_j (θ̂_j − θ_j) [N·m]"
    _assert_texts_fit(scaled)


def test_the_table_gives_a_unit_per_cell_for_mixed_joints(three_link):
    prepared, results = three_link
    reports = {"tan": report_design(prepared, results["tan"])}
    _, units, _, row = format_table(reports, prepared).splitlines()
    assert "[rad]" not in units  # RMS e and peak |τ| mix rad and m, N·m and N
    rms = reports["tan"]["rms_e"]
    j = int(np.argmax(rms))
    unit = "m" if j == 2 else "rad"
    assert f"{rms[j]:.2g} {unit} j{j + 1}" in row


def test_the_a_priori_figure_draws_each_joints_bound_over_delta_and_every_run():
    from blf_drake.outputs.sweep_plots import plot_a_priori_per_joint

    Delta = [0.1, 0.05]
    records = [
        {
            "run": k,
            "design": "tan",
            "report": {
                "a_priori_e_bound": [0.08, 0.02],
                "max_abs_e_over_delta": [0.1 * k, 0.05 * k],
                "theorem_conditions_hold": k % 2 == 0,
            },
        }
        for k in range(6)
    ]
    assert plot_a_priori_per_joint(records, ["tan"], "t", None) is None
    fig = plot_a_priori_per_joint(records, ["tan"], "t", Delta)
    ax = fig.axes[0]
    bars = [c for c in ax.collections if c.get_label() == "a-priori bound over the set"]
    heights = sorted(seg[0][1] for seg in bars[0].get_segments())
    np.testing.assert_allclose(heights, [0.4, 0.8])  # 0.02/0.05, 0.08/0.1
    dots = [line for line in ax.get_lines() if "runs)" in line.get_label()]
    assert sum(len(line.get_ydata()) for line in dots) == 6 * 2
    assert {line.get_label() for line in dots} == {
        "conditions held (3 runs)",
        "conditions did not hold (3 runs)",
    }
