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
from blf_drake.outputs import gain_plots, plots
from blf_drake.scenario import (
    build_loop,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)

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


def test_many_parameters_get_a_grid_of_small_axes(paper):
    _, results = paper
    result = results["log"]
    p = 50
    theta_hat = np.outer(result.t, np.arange(p))
    many = dataclasses.replace(result, theta_hat=theta_hat)
    names = [f"theta{j}" for j in range(p)]
    fig = plots.plot_parameter_estimates(many, np.arange(p), names, "arm")
    axes = _visible_axes(fig)
    assert len(axes) == p
    assert [ax.get_title() for ax in axes] == names
    with pytest.raises(ValueError, match="do not match"):
        plots.plot_parameter_estimates(many, np.arange(p), names[:-1], "arm")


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
    assert "lc_i: joint i to that centre" in legend.get_title().get_text()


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
    assert plots.parameter_description(name, prismatic) == expected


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
        results["tan"], theta, names, "arm", plant=prepared.plant
    )
    titles = dict(
        zip(names, (ax.get_title() for ax in _visible_axes(fig)), strict=True)
    )
    assert titles["joint_3.damping"] == "joint_3.damping [N·s/m]"
    assert titles["joint_3.reflected_inertia"] == "joint_3.reflected_inertia [kg]"
    assert titles["joint_1.damping"] == "joint_1.damping [N·m·s/rad]"
    assert titles["link_3.mcx"] == "link_3.mcx [kg·m]"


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
