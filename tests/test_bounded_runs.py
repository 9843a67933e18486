"""Runs end in bounded time and memory: budgets checked before a run, a step
budget during it, progress on a terminal, an accuracy that resolves the
bound, and a fixed step that is the step taken.
"""

import io
import resource
import subprocess
import sys
import time

import numpy as np
import pytest

from blf_drake.cli.main import main
from blf_drake.model.desired_regressor import DesiredRegressorTable
from blf_drake.scenario import (
    ScenarioError,
    build_loop,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    run_design,
)
from blf_drake.scenario.budgets import ACCURACY_PER_DELTA, TABLE_PERIOD, log_values
from blf_drake.scenario.schema import DEFAULT_MAX_LOG_MEGABYTES, SimulatorSettingsConfig
from blf_drake.systems import barrier_monitor, integrators
from blf_drake.systems.diagram import MakeRegressor

PAPER = find_scenario("paper").read_text()


def scenario(*extra: str, duration: float = 20.0, **edits: str) -> str:
    text = PAPER.replace("duration: 20.0", f"duration: {duration}")
    for old, new in edits.values():
        assert old in text, old
        text = text.replace(old, new)
    return text + "".join(extra)


def refused(text: str, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        prepare(parse_scenario(text))


def test_the_budgets_defaults_are_stated():
    settings = SimulatorSettingsConfig()
    assert settings.max_steps == integrators.DEFAULT_MAX_STEPS == 500_000
    assert settings.max_log_megabytes == DEFAULT_MAX_LOG_MEGABYTES == 2000.0
    prepared = prepare(parse_scenario(PAPER))
    assert prepared.integrator.max_steps == 500_000
    text = scenario("simulator: {max_steps: 100000, max_log_megabytes: 100}\n")
    assert prepare(parse_scenario(text)).integrator.max_steps == 100000


# ------------------------------------------------------- refused beforehand


@pytest.mark.parametrize(
    "duration, match",
    [
        (
            "1e300",
            r"duration = 1e\+300: the run would hold 3.52e\+299 MB, more than "
            r"simulator.max_log_megabytes = 2000 \(its log: 1e\+303 samples every "
            r"0.001 s x 24 values x 8 bytes",
        ),
        ("100000", r"duration = 100000: the run would hold 3.52e\+04 MB"),
    ],
)
def test_a_huge_duration_is_refused_before_allocating(duration, match):
    start = time.perf_counter()
    refused(PAPER.replace("duration: 20.0", f"duration: {duration}"), match)
    assert time.perf_counter() - start < 5.0


def test_duration_on_the_command_line_is_refused_in_a_small_address_space():
    """``--duration 100000`` allocated 5.6 GB before a MemoryError; now it is
    refused with 2 GB of address space (a 20 s run fits in it)."""

    def limit_memory():
        resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))

    done = subprocess.run(
        [sys.executable, "-m", "blf_drake", "run", "paper", "--duration", "100000"],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=limit_memory,
    )
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "duration = 100000: the run would hold" in lines[0]
    assert "simulator.max_log_megabytes = 2000" in lines[0]


def test_log_budget_in_the_cli(capsys):
    assert main(["run", "paper", "--duration", "100000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "more than simulator.max_log_megabytes" in err[0]


def test_a_smaller_memory_budget_is_kept():
    refused(
        scenario("simulator: {max_log_megabytes: 1}\n"),
        r"duration = 20: the run would hold 7.04 MB, more than "
        r"simulator.max_log_megabytes = 1 \(its log: 2e\+04 samples every 0.001 s "
        r"x 24 values x 8 bytes = 3.84 MB; its desired-regressor table: 3.2 MB\)",
    )


def test_the_memory_estimate_is_what_a_run_holds():
    """The estimate's parts computed another way: the loggers' port sizes of a
    built loop, and the table's own nbytes."""
    prepared = prepare(parse_scenario(scenario(duration=0.5)))
    loop = build_loop(prepared, "tan")
    sizes = [sink.get_input_port().size() for sink in loop.loggers.values()]
    p = len(prepared.gains.Gamma)
    assert log_values(prepared.plant, p, analysis=True) == 1 + sum(sizes)
    result = run_design(prepared, "tan")
    assert result.t.size == 501  # samples = duration / 1 ms + 1
    table = DesiredRegressorTable(
        MakeRegressor(prepared.plant, "paper"), prepared.trajectory, 0.5
    )
    n = prepared.plant.num_velocities()
    rows = round(0.5 / TABLE_PERIOD) + 1
    assert table.nbytes == rows * 2 * n * p * 8


@pytest.mark.parametrize(
    "extra, match",
    [
        (
            "simulator: {integrator: runge_kutta2, max_step_size: 1e-12}\n",
            r"simulator.max_step_size = 1e-12: a fixed step of 1e-12 s; over "
            r"duration = 20 s that is 2e\+13 steps, more than simulator.max_steps"
            r" = 500000",
        ),
        (
            "simulator: {max_step_size: 1e-12}\n",
            r"simulator.max_step_size = 1e-12: steps of <= 1e-12 s; over duration"
            r" = 20 s that is 2e\+13 steps",
        ),
        (
            "faults: {noise_q: 0.001, noise_period: 1e-9}\n",
            r"faults.noise_period = 1e-09: a step ends at every noise sample; over "
            r"duration = 20 s that is 2e\+10 steps, more than simulator.max_steps",
        ),
        (
            "simulator: {max_steps: 1000, max_step_size: 0.01}\n",
            r"duration = 20: a step ends at every log sample \(every 0.001 s\); over"
            r" duration = 20 s that is 2e\+04 steps, more than simulator.max_steps "
            r"= 1000",
        ),
    ],
)
def test_a_step_budget_too_small_is_refused(extra, match):
    refused(scenario(extra), match)


def test_controller_sample_period_against_the_step_budget():
    text = scenario(kn=("kn: 0.25", "kn: 0.25\n  sample_period: 1e-9"))
    refused(text, r"controller.sample_period = 1e-09: a step ends at every controller")


def test_noise_period_without_noise_forces_no_steps():
    prepare(parse_scenario(scenario("faults: {noise_period: 1e-9}\n")))


# ------------------------------------------------------------ during a run


# Gamma: [1e8] (steps of 1e-6 s) is now refused before it runs: its loop is
# stiff (tests/test_stiffness.py).
@pytest.mark.parametrize(
    "design, old, new", [("const", "v: [0.0, 0.0]", "v: [1e6, 0]")]
)
def test_a_runaway_run_ends_on_its_step_budget(design, old, new):
    """It ran for hours (steps of 1e-10 s); with the budget it ends with
    status failed and says where it stood."""
    text = scenario("simulator: {max_steps: 3000}\n", duration=1.0, x=(old, new))
    start = time.perf_counter()
    result = run_design(prepare(parse_scenario(text)), design)
    assert time.perf_counter() - start < 60.0
    assert result.status == "failed"
    assert result.steps == 3000
    assert "the step budget simulator.max_steps = 3000 is spent" in result.message
    assert result.message.startswith("stopped at t = ")
    stopped_at = float(result.message.split()[4])
    assert 0.0 < stopped_at < 1.0
    assert result.t[-1] <= stopped_at  # the log holds what ran


def test_the_step_budget_stops_before_a_later_change_of_the_arm():
    text = scenario(
        "simulator: {max_steps: 2000}\n",
        "faults: {payload: {mass: 1.0, time: 0.5}}\n",
        duration=1.0,
        v=("v: [0.0, 0.0]", "v: [1e6, 0]"),
    )
    result = run_design(prepare(parse_scenario(text)), "const")
    assert (result.status, result.steps, result.plant_changes) == ("failed", 2000, [])
    assert "simulator.max_steps = 2000 is spent" in result.message


def test_the_step_budget_through_the_cli(tmp_path, capsys):
    path = tmp_path / "runaway.yaml"
    path.write_text(
        scenario(
            "simulator: {max_steps: 2000}\n",
            duration=1.0,
            v=("v: [0.0, 0.0]", "v: [1e6, 0]"),
        )
    )
    # Not bad input (2): the run ran, and its design failed (1; 0 before the
    # exit status said so).
    assert main(["run", str(path)]) in (0, 1)
    out = capsys.readouterr().out
    assert "const: stopped at t = " in out
    assert "simulator.max_steps = 2000 is spent" in out


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_on_a_terminal(monkeypatch):
    monkeypatch.setattr(barrier_monitor, "PROGRESS_AFTER_S", 0.0)
    monkeypatch.setattr(barrier_monitor, "PROGRESS_EVERY_S", 0.0)
    terminal = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    prepared = prepare(parse_scenario(scenario(duration=0.05)))
    result = run_design(prepared, "tan")
    text = terminal.getvalue()
    assert text.startswith("\r  tan: t = 0 of 0.05 s, 0 steps (budget 500000)")
    updates = text.split("\r")[1:-2]
    assert len(updates) == result.steps + 1  # every step (throttle off) and t = 0
    assert updates[-1].startswith(f"  tan: t = 0.05 of 0.05 s, {result.steps} steps")
    # Cleared at the end: blanks over the line, the cursor back at its start.
    assert text.endswith("\r" + " " * len(updates[-1].rstrip()) + "\r")


def test_progress_is_throttled_and_off_when_not_a_terminal(monkeypatch, capsys):
    monkeypatch.setattr(barrier_monitor, "PROGRESS_AFTER_S", 0.0)
    prepared = prepare(parse_scenario(scenario(duration=0.05)))
    run_design(prepared, "tan")
    assert capsys.readouterr().err == ""  # pytest's stderr is no terminal
    terminal = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    run_design(prepared, "tan")  # once a second: the first line only
    assert terminal.getvalue().count("steps (budget") == 1


# --------------------------------------------------------- accuracy and step


def test_accuracy_must_resolve_the_smallest_bound():
    tight = dict(
        delta=("Delta: [0.1, 0.1]", "Delta: [0.1, 1e-4]"),
        q=("q: [0.05, -0.05]", "q: [0.05, 0.0]"),
    )
    refused(
        scenario(**tight),
        r"simulator.accuracy = 1e-06 cannot resolve the smallest bound "
        r"controller.Delta\[1\] = 0.0001: it must be <= 0.001 x min Delta = 1e-07",
    )
    assert ACCURACY_PER_DELTA == 1e-3
    prepare(parse_scenario(scenario("simulator: {accuracy: 1e-7}\n", **tight)))
    # A fixed step has no accuracy to check.
    prepare(
        parse_scenario(scenario("simulator: {integrator: runge_kutta2}\n", **tight))
    )


@pytest.mark.parametrize(
    "step, log_period",
    [(0.002, 0.002), (0.0007, 0.0014), (1e-4, 1e-3), (1e-3, 1e-3)],
)
def test_a_fixed_step_is_the_step_taken(step, log_period):
    """Drake ends a step at every log sample: a 0.04 s RK2 step took the RK3
    run's 1 ms steps. The log is now at a multiple of the step."""
    duration = 0.2
    text = scenario(
        f"simulator: {{integrator: runge_kutta2, max_step_size: {step}}}\n",
        duration=duration,
    )
    prepared = prepare(parse_scenario(text))
    assert prepared.integrator.fixed_step
    np.testing.assert_allclose(prepared.integrator.log_period, log_period)
    result = run_design(prepared, "tan")
    assert result.status == "ok", result.message
    assert result.steps == int(np.ceil(duration / step - 1e-9))
    np.testing.assert_allclose(np.diff(result.t), log_period, rtol=1e-6)
    assert result.message == ""


def test_a_large_fixed_step_is_taken_and_crosses_the_barrier():
    """RK2 at 0.04 s: three steps, then the barrier (not 1 ms steps that hold)."""
    text = scenario(
        "simulator: {integrator: runge_kutta2, max_step_size: 0.04}\n", duration=1.0
    )
    result = run_design(prepare(parse_scenario(text)), "tan")
    assert result.status == "barrier_crossed"
    assert result.steps == 3
    assert "reached the barrier at t = 0.12 s" in result.message


def test_a_fixed_step_cut_by_noise_samples_says_why():
    text = scenario(
        "simulator: {integrator: runge_kutta2, max_step_size: 0.002}\n",
        "faults: {noise_q: 1e-6, noise_period: 0.001}\n",
        duration=0.2,
    )
    result = run_design(prepare(parse_scenario(text)), "tan")
    assert result.steps == 200
    assert (
        "the fixed step 0.002 s was cut to 200 steps, not 100: Drake ends a step at "
        "every event (a noise sample every 0.001 s)" in result.message
    )


def test_error_controlled_runs_log_every_millisecond():
    prepared = prepare(parse_scenario(scenario("simulator: {max_step_size: 0.01}\n")))
    assert not prepared.integrator.fixed_step
    assert prepared.integrator.log_period == integrators.LOG_PERIOD == 1e-3


def test_a_run_shorter_than_the_log_period_is_one_line(capsys):
    from blf_drake.cli.main import main

    assert main(["run", "paper", "--duration", "0.0005"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "duration = 0.0005 s: shorter than the log period 0.001 s" in err
    s = load_scenario("paper")
    s.duration = 0.0005
    with pytest.raises(ScenarioError, match=r"shorter than the log period"):
        prepare(s)


# ------------------------------------------------- a collapsed step, t = 0


def test_a_collapsed_step_ends_the_run_in_seconds_with_the_cause():
    """v(0) = 1e6 rad/s on an arm without velocity limits: steps of 4e-10 s.
    It spent the whole default budget (500,000 steps, ~80 s); now it stops
    after the collapse windows, naming the step, the need and the state."""
    text = scenario(duration=0.3, v=("v: [0.0, 0.0]", "v: [1e6, 0]"))
    result = run_design(prepare(parse_scenario(text)), "const")
    assert result.status == "failed"
    windows = barrier_monitor.COLLAPSE_WINDOW * barrier_monitor.COLLAPSE_WINDOWS
    assert windows <= result.steps <= windows + barrier_monitor.COLLAPSE_WINDOW
    assert "the step size collapsed to" in result.message
    assert "more than 10 x simulator.max_steps = 500000" in result.message
    assert "|v| up to 1.00" in result.message  # the runaway velocity


def _monitor_of_a_built_loop(duration: float, max_steps: int):
    prepared = prepare(parse_scenario(scenario(duration=duration)))
    loop = build_loop(prepared, "tan")
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(loop.diagram)
    monitor = barrier_monitor.BarrierMonitor(loop, simulator, duration, max_steps)
    return monitor, simulator.get_context()


def test_a_transient_of_small_steps_does_not_stop_a_run():
    """Windows of collapsed steps fewer than COLLAPSE_WINDOWS in a row (as
    near the barrier, where the error control shrinks the step) stop nothing;
    the same number in a row does."""
    window, count = barrier_monitor.COLLAPSE_WINDOW, barrier_monitor.COLLAPSE_WINDOWS
    monitor, context = _monitor_of_a_built_loop(20.0, 500_000)
    t, steps = 0.0, 0

    def advance(step: float) -> str | None:
        nonlocal t, steps
        t, steps = t + window * step, steps + window
        return monitor._collapse(context, t, steps)

    for _ in range(3):
        for _ in range(count - 1):
            assert advance(1e-7) is None  # needs ~2e8 steps: collapsed
        assert advance(1e-3) is None  # recovered: the count starts again
    for _ in range(count - 1):
        assert advance(1e-7) is None
    assert "collapsed to 1e-07 s" in advance(1e-7)


def test_a_run_short_of_its_budget_is_never_called_collapsed():
    """At the budget's own pace (duration / max_steps per step) the run needs
    its budget, not ten times it."""
    monitor, context = _monitor_of_a_built_loop(1.0, 100_000)
    window = barrier_monitor.COLLAPSE_WINDOW
    step = 1.0 / 100_000
    for k in range(1, 20):
        assert monitor._collapse(context, k * window * step, k * window) is None


@pytest.mark.parametrize(
    "old, new, match",
    [
        (
            "amplitude: [0.7, 1.2]",
            "amplitude: [1e300, 1.2]",
            r"trajectory: the torque the arm needs to follow it, τd_1 = nan",
        ),
        ("ramp: 0.3}", "ramp: 1e300}", r"trajectory: qd''_1 = nan rad/s² at t = 0 s"),
        (
            "theta_hat0_scale: 0.0",
            "theta_hat0_scale: 1e300",
            r"theta_hat0_scale = 1e\+300: θ̂\(0\) \(largest entry .*\) puts V\(0\)'s "
            r"parameter term .* at inf",
        ),
    ],
)
def test_values_that_overflow_at_t0_are_refused_naming_the_field(old, new, match):
    """Each ran to NaN at t = 0 with numpy warnings and 'failed'."""
    refused(scenario(x=(old, new)), match)


def test_every_early_time_down_to_1e_300_is_checked():
    from blf_drake.scenario.overflow import sample_times

    times = sample_times(0.5)
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    assert 1e-300 in times and 1e-3 in times and times[-1] == 0.5
    assert np.count_nonzero(times < 1e-3) == 298


def test_an_initial_velocity_past_the_model_limit_is_refused():
    """The iiwa14's joint 1 is limited to 1.4835 rad/s in its model."""
    text = find_scenario("iiwa14").read_text()
    old = "v: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"
    assert old in text
    text = text.replace(old, "v: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]")
    with pytest.raises(
        ScenarioError,
        match=r"initial_state.v\[0\] = 2 rad/s: outside the velocity limits "
        r"\[-1.4835\d*, 1.4835\d*\] of joint 'joint_1'",
    ):
        prepare(parse_scenario(text))
