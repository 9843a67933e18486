"""Monte Carlo sweeps and faults: seeded, executor-independent, resumable.

Short horizons (0.3 s) and two designs keep every sweep here to seconds.
"""

import copy
import json
import pickle
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from blf_drake.cli.main import main
from blf_drake.model.desired_regressor import DesiredRegressorTable
from blf_drake.model.true_arm import add_payload
from blf_drake.scenario import (
    ScenarioError,
    check,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.sweep import monte_carlo as sweep_module
from blf_drake.sweep.monte_carlo import draw_run, run_sweep
from blf_drake.sweep.records import without_timing
from blf_drake.sweep.summary import summarize
from blf_drake.systems.faults import Faults, MeasurementNoise, noise_sample

DURATION = 0.3
DESIGNS = ("tan", "idc_nominal")
COMPARE = find_scenario("compare").read_text()


def sweep(executor=None, path=None, runs=3):
    return run_sweep(
        load_scenario("compare"),
        runs,
        seed=7,
        duration=DURATION,
        designs=DESIGNS,
        executor=executor,
        path=path,
    )


@pytest.fixture(scope="module")
def serial():
    return sweep()


def test_draws_are_seeded_and_inside_the_bounds():
    scenario = load_scenario("compare")
    a, draws_a = draw_run(scenario, 7, 2)
    _, draws_b = draw_run(scenario, 7, 2)
    _, draws_c = draw_run(scenario, 7, 3)
    assert draws_a == draws_b and draws_a != draws_c
    e0 = np.array(draws_a["e0"])
    assert np.all(np.abs(e0) <= 0.6 * 0.1)
    # q0 = qd(0) − e0 with qd(0) = 0 on this trajectory.
    np.testing.assert_allclose(a.initial_state.q, -e0)
    assert 0.25 <= a.theta_hat0_scale <= 1.0
    assert scenario.initial_state.q == [0.05, -0.05]  # the original is unchanged


def test_same_records_whichever_executor(serial):
    with ProcessPoolExecutor(2) as pool:
        pooled = sweep(pool)
    with ThreadPoolExecutor(2) as pool:
        threaded = sweep(pool)
    assert [(r["run"], r["design"]) for r in serial] == [
        (run, d) for run in range(3) for d in DESIGNS
    ]
    assert without_timing(pooled) == without_timing(serial)
    assert without_timing(threaded) == without_timing(serial)
    # The draws matter: the runs differ from each other.
    assert len({tuple(r["draws"]["e0"]) for r in serial}) == 3
    assert len({tuple(r["report"]["final_abs_e"]) for r in serial}) == len(serial)


def test_dask_executor(serial):
    """Dask's threads (the test extra installs it; a LocalCluster of worker
    processes is tested in test_sweep_cluster.py)."""
    import distributed

    from blf_drake.sweep.dask_pool import without_dashboard

    with distributed.Client(
        processes=False, n_workers=1, **without_dashboard()
    ) as client:
        records = sweep(client.get_executor())
    assert without_timing(records) == without_timing(serial)


def test_sweep_file_is_resumed_not_redone(tmp_path, serial, monkeypatch):
    path = tmp_path / "sweep.jsonl"
    sweep(path=path, runs=2)
    lines = path.read_text().splitlines()
    assert json.loads(lines[0])["sweep"]["seed"] == 7
    assert len(lines) == 1 + 2 * len(DESIGNS)
    path.write_text(path.read_text() + '{"run": 2, "design": "ta')  # killed mid-line
    calls = []
    real_run_one = sweep_module.run_one

    def counting(*args):
        calls.append(args[2:4])
        return real_run_one(*args)

    monkeypatch.setattr(sweep_module, "run_one", counting)
    records = sweep(path=path, runs=3)
    assert calls == [(2, "tan"), (2, "idc_nominal")]
    assert without_timing(records) == without_timing(serial)
    # The line cut short is gone: the file is valid JSON lines again.
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert without_timing(lines[1:]) == without_timing(serial)
    with pytest.raises(ScenarioError, match=r"holds another experiment \(seed: 7"):
        run_sweep(load_scenario("compare"), 3, seed=8, duration=DURATION, path=path)


def test_a_failed_run_is_recorded_with_its_reason(monkeypatch):
    real = sweep_module.run_design

    def flaky(prepared, design, duration=None):
        if design == "tan" and prepared.scenario.theta_hat0_scale > 0.5:
            raise RuntimeError("solver gave up")
        return real(prepared, design, duration)

    monkeypatch.setattr(sweep_module, "run_design", flaky)
    records = sweep(runs=4)
    failed = [r for r in records if "error" in r]
    assert failed and all(r["design"] == "tan" for r in failed)
    assert all(r["error"] == "RuntimeError: solver gave up" for r in failed)
    (tan, nominal) = summarize(records, DESIGNS)
    assert tan.failures == len(failed) and nominal.failures == 0
    assert tan.runs == nominal.runs == 4


def test_summary_against_the_records(serial):
    for summary in summarize(serial, DESIGNS):
        reports = [r["report"] for r in serial if r["design"] == summary.design]
        assert summary.runs == 3 and summary.failures == 0
        assert summary.violation_rate == np.mean([r["violated"] for r in reports])
        assert summary.worst_max_abs_e_over_delta == max(
            max(r["max_abs_e_over_delta"]) for r in reports
        )
    tan, nominal = summarize(serial, DESIGNS)
    assert tan.vdot_nonpositive_fraction == 1.0  # the theorem holds on these
    assert nominal.vdot_nonpositive_fraction is None  # no Lyapunov function


def test_sweep_command_line(tmp_path, capsys):
    path = tmp_path / "out" / "sweep.jsonl"
    argv = ["sweep", "compare", "--runs", "2", "--duration", "0.2"]
    argv += ["--designs", "idc_exact", "--json", str(path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "idc_exact" in out and "left the" in out
    assert len(path.read_text().splitlines()) == 3
    assert main(["sweep", "compare", "--runs", "0"]) == 2
    assert "--runs = 0: must be in [1, 1000000]" in capsys.readouterr().err


def test_noise_is_a_function_of_seed_and_sample():
    a, b = noise_sample(2, 0.1, 1.0, 3, 5), noise_sample(2, 0.1, 1.0, 3, 5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, noise_sample(2, 0.1, 1.0, 3, 6))
    many = np.array([noise_sample(2, 0.1, 1.0, 3, k) for k in range(4000)])
    np.testing.assert_allclose(many.std(axis=0), [0.1, 0.1, 1.0, 1.0], rtol=0.05)
    np.testing.assert_allclose(many.mean(axis=0), 0.0, atol=0.05)
    noise = MeasurementNoise(2, Faults(noise_q=0.1, noise_v=1.0, noise_seed=3))
    context = noise.CreateDefaultContext()
    np.testing.assert_array_equal(
        noise.GetOutputPort("noise").Eval(context), noise_sample(2, 0.1, 1.0, 3, 0)
    )


def faulty(extra: str):
    return prepare(parse_scenario(COMPARE + extra))


def test_torque_limit_is_applied_and_breaks_the_barrier():
    """Joint 1 needs about 6.5 N·m: at 5 N·m the barrier cannot hold."""
    prepared = faulty("faults: {torque_limit: [5.0, 1.5]}\n")
    result = run_design(prepared, "tan", 2.0)
    report = report_design(prepared, result)
    assert np.all(np.abs(result.tau) <= [5.0, 1.5])
    np.testing.assert_allclose(np.abs(result.tau).max(axis=0), [5.0, 1.5])
    assert result.status == "barrier_crossed"
    assert "torque limits [5.0, 1.5]" in report["message"]
    # V̇ along the true state with the applied torque: it grows before the end.
    assert report["max_Vdot"] > 0


def test_noise_reaches_the_controller_and_is_reproducible():
    prepared = faulty("faults: {noise_q: 0.002, noise_v: 0.02, noise_seed: 4}\n")
    a = run_design(prepared, "idc_exact", 0.5)
    b = run_design(prepared, "idc_exact", 0.5)
    clean = run_design(prepare(load_scenario("compare")), "idc_exact", 0.5)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert np.max(np.abs(a.tau - clean.tau)) > 0.1  # kp σ_q M ~ 0.2 N·m
    # The loggers see the true state: e(0) is the file's, not a noisy one.
    np.testing.assert_allclose(a.qd[0] - a.q[0], [-0.05, 0.05])


@pytest.mark.parametrize(
    "extra, match",
    [
        ("faults: {noise_q: -0.1}\n", r"faults.noise_q = -0.1: must be >= 0"),
        ("faults: {torque_limit: [5.0]}\n", r"faults.torque_limit = \[5.0\]: must"),
        ("faults: {noise_period: 0.0}\n", r"faults.noise_period = 0.0: must be > 0"),
        ("faults: {gremlins: 1}\n", r"unknown key 'faults.gremlins'"),
    ],
)
def test_bad_faults_are_refused(extra, match):
    with pytest.raises(ScenarioError, match=match):
        faulty(extra)


def test_bad_sweep_section_is_refused():
    text = COMPARE.replace("initial_error: 0.6", "initial_error: 1.0")
    scenario = parse_scenario(text)
    with pytest.raises(ScenarioError, match=r"sweep.initial_error = 1.0: must be in"):
        run_sweep(scenario, 2, duration=DURATION)


def test_payload_adds_m_JpT_Jp_to_the_mass_matrix(two_link_plant):
    """M(q) with a point mass m at P: M + m J_Pᵀ J_P (J_P from Drake)."""
    plant = two_link_plant
    context = plant.CreateDefaultContext()
    q = np.array([0.4, -0.9])
    plant.SetPositions(context, q)
    M_before = plant.CalcMassMatrix(context)
    link = plant.GetBodyByName("link_2")
    p_BoP_B = np.array([0.5, 0.02, 0.0])
    J_P = plant.CalcJacobianTranslationalVelocity(
        context,
        JacobianWrtVariable.kV,
        link.body_frame(),
        p_BoP_B,
        plant.world_frame(),
        plant.world_frame(),
    )
    add_payload(plant, context, link, 1.5, p_BoP_B)
    np.testing.assert_allclose(
        plant.CalcMassMatrix(context), M_before + 1.5 * J_P.T @ J_P, rtol=1e-12
    )
    with pytest.raises(ValueError, match=r"payload mass = -1.0: must be >= 0"):
        add_payload(plant, context, link, -1.0, p_BoP_B)


def test_a_sweep_prepares_its_arm_once_and_its_runs_as_if_fresh(monkeypatch):
    """A serial sweep of 3 runs parses the arm and builds the Yd table once
    (every run of a worker is prepared like the scenario, which its draws
    leave as it is); each record is the one a fresh ``prepare`` of the drawn
    scenario gives."""
    parsed, tables = [], []
    real_plant, real_table = check.make_plant, DesiredRegressorTable.__init__

    def counting_plant(source):
        parsed.append(source)
        return real_plant(source)

    def counting_table(self, *args, **kwargs):
        tables.append(args)
        real_table(self, *args, **kwargs)

    monkeypatch.setattr(check, "make_plant", counting_plant)
    monkeypatch.setattr(DesiredRegressorTable, "__init__", counting_table)
    records = sweep(runs=3)
    assert len(records) == 3 * len(DESIGNS)
    assert len(parsed) == 1 and len(tables) == 1
    scenario = load_scenario("compare")
    parsed.clear()
    for record in records[-2:]:
        drawn, draws = draw_run(scenario, 7, record["run"], prepare(scenario))
        fresh = prepare(drawn)
        report = report_design(fresh, run_design(fresh, record["design"], DURATION))
        assert draws == record["draws"]
        assert without_timing([{"report": report}])[0]["report"] == (
            without_timing([record])[0]["report"]
        )
    assert len(parsed) == 4  # each fresh run: its own arm, twice


def test_prepared_once_knows_a_scenario_by_its_values():
    """A copy (as a worker is sent) is the same scenario; another value is
    another scenario; nothing is kept after forget_prepared."""
    paper = load_scenario("paper")
    first = sweep_module.prepared_once(paper)
    assert sweep_module.prepared_once(pickle.loads(pickle.dumps(paper))) is first
    other = copy.deepcopy(paper)
    other.controller.Kr = [2.0, 2.0]
    second = sweep_module.prepared_once(other)
    assert second is not first and second.gains.Kr.tolist() == [2.0, 2.0]
    sweep_module.forget_prepared()
    assert sweep_module.prepared_once(other) is not second
    sweep_module.forget_prepared()
