"""Run logs (blf_drake.model.run_log): the format round trip, every refusal
of a bad or hostile file, a log of another arm refused, ``run --log`` whose
τ is explained by Drake's inverse dynamics of the true simulated arm, the
measured state under noise, the applied τ under a torque limit, the
hardware log read as a run log, and the command line's refusals."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from numpy.lib import format as npy_format
from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces

from blf_drake.cli.main import main
from blf_drake.hardware.loop import HardwareLoop
from blf_drake.hardware.records import LOG_FORMAT, write_log
from blf_drake.hardware.setup import MakeHardwareSetup
from blf_drake.hardware.sim_robot import SimulatedRobot
from blf_drake.model import run_log
from blf_drake.model.arms import add_arm
from blf_drake.model.run_log import FORMAT, RunLog, check_log_against, load
from blf_drake.scenario import find_scenario, load_scenario, prepare, run_design
from blf_drake.scenario.run_logs import simulation_run_log
from blf_drake.systems.faults import noise_sample

N, NAMES, UNITS = 6, ["joint_1", "joint_2"], [("rad", "N*m")] * 2


def _fields(**changes) -> dict:
    rng = np.random.default_rng(3)
    fields = dict(
        t=np.arange(N) * 1e-3,
        q=rng.normal(size=(N, 2)),
        v=rng.normal(size=(N, 2)),
        tau=rng.normal(size=(N, 2)),
        torque="applied",
        joint_names=NAMES,
        units=UNITS,
        source="simulation",
    )
    return fields | changes


def _one_line(message: str) -> str:
    assert "\n" not in message
    return message


def test_round_trip_keeps_every_field_and_needs_no_pickle(tmp_path):
    path = tmp_path / "log"  # saved as named: no ".npz" added
    RunLog(**_fields()).save(path)
    assert path.is_file()
    log = load(path)
    for key in ("t", "q", "v", "tau"):
        np.testing.assert_array_equal(getattr(log, key), _fields()[key])
    assert (log.torque, log.source) == ("applied", "simulation")
    assert list(log.joint_names) == NAMES
    assert [tuple(u) for u in log.units] == UNITS
    with np.load(path, allow_pickle=False) as raw:
        assert str(raw["run_log_format"]) == FORMAT
        assert raw["units"].shape == (2, 2) and raw["units"].dtype.kind == "U"
    assert (log.num_samples, log.num_joints) == (N, 2)


def test_source_is_optional(tmp_path):
    arrays = run_log.run_log_arrays(**_fields())
    del arrays["source"]
    np.savez(tmp_path / "log.npz", **arrays)
    assert load(tmp_path / "log.npz").source == ""


def _bad(key, value):
    fields = _fields()
    if callable(value):
        fields[key] = value(fields[key])
    else:
        fields[key] = value
    return fields


def _at(key, k, i, value):
    def change(array):
        array = np.array(array, dtype=float)
        array[k, i] = value
        return array

    return _bad(key, change)


def _t_repeated():
    t = np.arange(N) * 1e-3
    t[3] = t[2]
    return _bad("t", t)


REFUSED = {
    "q-shape": (
        _bad("q", np.zeros((N, 3))),
        "q: shape (6, 3), expected (N, n) = (6, 2)",
    ),
    "tau-rows": (_bad("tau", np.zeros((N - 1, 2))), "tau: shape (5, 2)"),
    "t-2d": (_bad("t", np.zeros((N, 1))), "t: shape (6, 1), expected (N,)"),
    "t-repeated": (_t_repeated(), "t[3] = 0.002 s is not after t[2] = 0.002 s"),
    "t-backwards": (
        _bad("t", [0.0, 1e-3, 3e-3, 2e-3, 4e-3, 5e-3]),
        "t[3] = 0.002 s is not after t[2] = 0.003 s",
    ),
    "t-nan": (_bad("t", [0.0, np.nan, 2, 3, 4, 5]), "t[1] = nan: samples must be"),
    "v-nan": (_at("v", 2, 1, np.nan), "v[2, 1] = nan (t = 0.002 s, joint 'joint_2')"),
    "tau-inf": (_at("tau", 4, 0, np.inf), "tau[4, 0] = inf (t = 0.004 s, joint"),
    "one-sample": (
        _fields(t=[0.0], q=np.zeros((1, 2)), v=np.zeros((1, 2)), tau=np.zeros((1, 2))),
        "t: 1 samples; a run log needs at least 2",
    ),
    "torque-kind": (_bad("torque", "motor"), "torque = 'motor': choose 'applied'"),
    "units-degrees": (
        _bad("units", [("rad", "N*m"), ("deg", "N*m")]),
        "units[1] = ('deg', 'N*m') (joint 'joint_2'): choose",
    ),
    "units-mixed": (
        _bad("units", [("rad", "N"), ("rad", "N*m")]),
        "units[0] = ('rad', 'N')",
    ),
    "units-shape": (_bad("units", ["rad", "rad"]), "units: a <U3 array of shape (2,)"),
    "q-strings": (_bad("q", np.full((N, 2), "x")), "q: a <U1 array, not real numbers"),
    "name-empty": (_bad("joint_names", ["joint_1", ""]), "joint_names[1] = ''"),
}


@pytest.mark.parametrize("fields, expected", REFUSED.values(), ids=REFUSED.keys())
def test_a_bad_log_is_refused_naming_the_field_and_value(tmp_path, fields, expected):
    with pytest.raises(ValueError) as made:
        RunLog(**fields)
    assert expected in _one_line(str(made.value))
    # The same arrays written unchecked (as a robot's own writer might) are
    # refused on reading, with the path first.
    path = tmp_path / "bad.npz"
    np.savez(path, **run_log.run_log_arrays(**fields))
    with pytest.raises(ValueError) as loaded:
        load(path)
    message = _one_line(str(loaded.value))
    assert message.startswith(f"{path}: ") and expected in message


def _write(path, **arrays):
    np.savez(path, **arrays)
    return path


def test_a_missing_key_and_another_version_are_refused(tmp_path):
    arrays = run_log.run_log_arrays(**_fields())
    without_tau = {k: v for k, v in arrays.items() if k != "tau"}
    with pytest.raises(ValueError, match=r"no key 'tau': a run log has the keys"):
        load(_write(tmp_path / "a.npz", **without_tau))
    old = arrays | {"run_log_format": np.array("blf_drake.run_log/0")}
    with pytest.raises(
        ValueError,
        match=r"run_log_format = 'blf_drake.run_log/0': this blf_drake reads "
        r"'blf_drake.run_log/1'",
    ):
        load(_write(tmp_path / "b.npz", **old))
    number = arrays | {"torque": np.array(1.0)}
    with pytest.raises(ValueError, match=r"torque: a float64 array of shape \(\), not"):
        load(_write(tmp_path / "c.npz", **number))
    hardware_only = without_tau | {"format": np.array(LOG_FORMAT)}
    its_format = r"its 'format' is 'blf_drake\.hardware_log/1'"
    with pytest.raises(ValueError, match=its_format):
        load(_write(tmp_path / "d.npz", **hardware_only))


def _lying_header(path):
    """An .npz whose one array's header declares 8 TB of data it lacks."""
    with zipfile.ZipFile(path, "w") as archive, archive.open("t.npy", "w") as member:
        npy_format.write_array_header_1_0(
            member, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
        )
        member.write(b"\0" * 64)
    return path


def _pickles(key):
    def make(path):
        things = np.array([{"a": 1}, None], dtype=object)
        np.savez(path, **(run_log.run_log_arrays(**_fields()) | {key: things}))
        return path

    return make


def _text(path):
    path.write_text("t,q\n0,1\n")
    return path


def _npy(path):
    with open(path, "wb") as stream:  # a lone .npy array named .npz
        np.save(stream, np.zeros(3))
    return path


def _zip_head(path):
    """A zip's first bytes and nothing after (no central directory)."""
    path.write_bytes(b"PK\x03\x04" + b"\0" * 40)
    return path


def _corrupt(path):
    """A real run log with bytes of one array's data flipped (a bad CRC)."""
    RunLog(**_fields()).save(path)
    data = bytearray(path.read_bytes())
    at = data.index(b"\x93NUMPY", data.index(b"q.npy")) + 200
    data[at : at + 8] = bytes(255 - b for b in data[at : at + 8])
    path.write_bytes(bytes(data))
    return path


HOSTILE = {
    "folder": (lambda p: p.mkdir() or p, "is a folder, not a run log file"),
    "missing": (lambda p: p, "no such file"),
    "text": (_text, "not an .npz file (a zip archive of .npy arrays)"),
    "npy": (_npy, "not an .npz file"),
    "pickles": (_pickles("q"), "q: an array of pickled Python objects (object)"),
    "pickles-beside": (_pickles("notes"), "notes: an array of pickled Python"),
    "header": (_lying_header, "t: its header declares 8000000000000 bytes of data"),
    "corrupt": (_corrupt, "not a readable .npz file (Bad CRC-32 for file 'q.npy')"),
    "zip-head-only": (_zip_head, "not an .npz file"),
}


@pytest.mark.parametrize("make, expected", HOSTILE.values(), ids=HOSTILE.keys())
def test_a_hostile_file_is_refused_before_it_is_read(tmp_path, make, expected):
    path = make(tmp_path / "log.npz")
    with pytest.raises(ValueError) as refused:
        load(path)
    message = _one_line(str(refused.value))
    assert message.startswith(f"{path}: ") and expected in message


def test_a_device_is_not_read():
    with pytest.raises(ValueError, match="/dev/zero: not a regular file"):
        load("/dev/zero")


def test_a_file_or_its_arrays_past_the_size_cap_are_refused(tmp_path, monkeypatch):
    huge = tmp_path / "huge.npz"
    with open(huge, "wb") as stream:  # sparse: 2 GiB + 1 of nothing, not read
        stream.truncate(run_log.MAX_FILE_BYTES + 1)
    with pytest.raises(ValueError, match=r"2147483649 bytes, over the 2147483648"):
        load(huge)
    # A compressed archive small on disk whose arrays inflate past the cap.
    bomb = tmp_path / "bomb.npz"
    arrays = run_log.run_log_arrays(**_fields())
    np.savez_compressed(bomb, **arrays, padding=np.zeros(1_000_000))
    assert bomb.stat().st_size < 100_000
    monkeypatch.setattr(run_log, "MAX_FILE_BYTES", 1_000_000)
    with pytest.raises(ValueError, match="uncompressed, over the 1000000 bytes"):
        load(bomb)


def test_a_log_of_another_arm_is_refused(two_link_plant):
    log = RunLog(**_fields())
    check_log_against(log, two_link_plant)  # the shipped two-link arm: accepted
    log.check_arm(two_link_plant)
    three = RunLog(
        **_fields(
            q=np.zeros((N, 3)),
            v=np.zeros((N, 3)),
            tau=np.zeros((N, 3)),
            joint_names=[*NAMES, "joint_3"],
            units=[*UNITS, ("rad", "N*m")],
        )
    )
    with pytest.raises(ValueError, match=r"3 joints .* the arm has 2 \['joint_1'"):
        check_log_against(three, two_link_plant)
    swapped = RunLog(**_fields(joint_names=NAMES[::-1]))
    with pytest.raises(
        ValueError,
        match=r"joint_names\[0\] = 'joint_2'; the arm's joint 0 \(velocity order\) "
        r"is 'joint_1'",
    ):
        check_log_against(swapped, two_link_plant)
    prismatic = RunLog(**_fields(units=[("rad", "N*m"), ("m", "N")]))
    with pytest.raises(
        ValueError,
        match=r"units\[1\] = \('m', 'N'\) for joint 'joint_2'; the arm's are "
        r"\('rad', 'N\*m'\)",
    ):
        check_log_against(prismatic, two_link_plant)


def test_for_plant_takes_the_names_and_units_of_the_arm():
    plant = MultibodyPlant(0.0)
    add_arm(plant, "iiwa14")
    plant.Finalize()
    zeros = np.zeros((2, 7))
    log = RunLog.ForPlant(plant, [0.0, 1e-3], zeros, zeros, zeros, "sensor", "iiwa")
    assert list(log.joint_names) == [f"joint_{i}" for i in range(1, 8)]
    assert [tuple(u) for u in log.units] == [("rad", "N*m")] * 7
    log.check_arm(plant)


# -- run --log: the logged τ is the true arm's inverse dynamics -------------

#: The true arm of the logged run: the iiwa14 scenario's arm 20 % heavier
#: (every mass, inertia, damping and rotor inertia × 1.2) than the nominal
#: model the controller starts from, so that only the true arm explains τ.
TRUE_SCALE = 1.2


@pytest.fixture(scope="module")
def iiwa_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("iiwa_log")
    scenario = folder / "iiwa14_heavier.yaml"
    text = find_scenario("iiwa14").read_text()
    scenario.write_text(f"{text}\nfaults: {{true_theta_scale: [{TRUE_SCALE}]}}\n")
    path = folder / "run.npz"
    status = main(["run", str(scenario), "--duration", "0.5", "--log", str(path)])
    return scenario, path, status


def _inverse_dynamics(plant, context, q, v, vd):
    """M(q) vd + C(q, v) v + G(q) + Fd v + I_r vd from Drake's parts:
    CalcInverseDynamics without the rotors (their inertia set to 0 in a
    copy of ``context``), CalcGravityGeneralizedForces, each joint's
    damping and each actuator's reflected inertia, read from ``context``."""
    n = plant.num_velocities()
    reflected, damping = np.zeros(n), np.zeros(n)
    rigid = context.Clone()
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        i = actuator.joint().velocity_start()
        ratio = actuator.gear_ratio(context)
        reflected[i] = actuator.rotor_inertia(context) * ratio**2
        actuator.SetRotorInertia(rigid, 0.0)
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() == 1:
            damping[joint.velocity_start()] = joint.GetDampingVector(context)[0]
    tau = np.empty_like(q)
    for k in range(len(q)):
        plant.SetPositions(rigid, q[k])
        plant.SetVelocities(rigid, v[k])
        tau[k] = (
            plant.CalcInverseDynamics(rigid, vd[k], MultibodyForces(plant))
            - plant.CalcGravityGeneralizedForces(rigid)
            + damping * v[k]
            + reflected * vd[k]
        )
    return tau, reflected


def test_run_log_tau_is_the_true_arms_inverse_dynamics(iiwa_run, capsys):
    scenario, path, status = iiwa_run
    assert status in (0, 1)  # const may leave its bound on the heavier arm
    log = load(path)
    prepared = prepare(load_scenario(str(scenario)))
    plant = prepared.plant
    log.check_arm(plant)
    assert (log.torque, log.source) == ("applied", "simulation")
    assert log.num_samples == 501
    h = 1e-3
    np.testing.assert_allclose(np.diff(log.t), h, rtol=1e-9)
    # Central differences of v on the log's grid, at rows 2 … N − 3.
    v, rows = log.v, slice(2, -2)
    vd = (v[3:-1] - v[1:-3]) / (2 * h)
    jerk = (v[4:] - 2 * v[3:-1] + 2 * v[1:-3] - v[:-4]) / (2 * h**3)
    [(_, true_context)] = prepared.true_segments(0.5)
    q = log.q[rows]
    expected, reflected = _inverse_dynamics(plant, true_context, q, v[rows], vd)
    residual = np.abs(log.tau[rows] - expected)
    # The central difference's error is h²/6 v⃛ (+ O(h⁴)), so τ's is
    # M(q) h²/6 v⃛, with v⃛ from the log itself; 1e-5 N·m covers the O(h⁴)
    # term and the integrator's error (a five-point difference leaves
    # 1.4e-6 N·m). Measured: max residual 2.8e-4 N·m (at the start, where
    # the law's τ moves fastest), 1.0 × the estimate (median; at most 1.4).
    context = true_context.Clone()
    bound = np.empty_like(residual)
    for k, q_k in enumerate(q):
        plant.SetPositions(context, q_k)
        bound[k] = np.abs(plant.CalcMassMatrix(context) @ jerk[k]) * h**2 / 6
    assert np.all(residual <= 2 * bound + 1e-5), np.max(residual - 2 * bound)
    assert residual.max() < 1e-3
    assert np.all(reflected > 1.0)  # the drives' inertia is in the check
    # The check has teeth: the nominal arm does not explain τ (0.47 N·m).
    nominal, _ = _inverse_dynamics(plant, plant.CreateDefaultContext(), q, v[rows], vd)
    assert np.abs(log.tau[rows] - nominal).max() > 100 * residual.max()


def test_run_log_refusals_are_one_line_and_status_2(tmp_path, capsys):
    for argv, expected in [
        (["--log-design", "log"], "--log-design: give --log too"),
        (["--log", str(tmp_path / "x.npz"), "--log-design", "square"],
         "--log-design = 'square': not a design of the scenario (log, tan, const)"),
        (["--log", str(tmp_path)], f"--log {tmp_path}: is a folder, not a file"),
        (["--log", str(tmp_path / "x.npz"), "--json", str(tmp_path / "x.npz")],
         "--json and --log both name"),
    ]:  # fmt: skip
        assert main(["run", "paper", "--duration", "0.01", *argv]) == 2
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert captured.out == "" and len(lines) == 1, captured
        assert lines[0].startswith("python -m blf_drake: error: ")
        assert expected in lines[0]
    # As a user runs it: the log onto the scenario file it reads.
    scenario = tmp_path / "paper.yaml"
    text = find_scenario("paper").read_text()
    scenario.write_text(text)
    done = subprocess.run(
        [sys.executable, "-m", "blf_drake", "run", str(scenario), "--log",
         str(scenario)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "is the scenario file this command reads" in lines[0]
    assert scenario.read_text() == text


# -- what the simulation logs under faults -----------------------------------


def _paper(**faults):
    scenario = load_scenario("paper")
    scenario.duration = 0.05
    scenario.faults = dataclasses.replace(scenario.faults, **faults)
    return prepare(scenario)


@pytest.mark.parametrize("design", ["tan", "log"])
def test_under_noise_the_log_holds_the_measured_state(design):
    """The state the controller read: the true one plus the noise sample
    held over the interval before each log time."""
    prepared = _paper(noise_q=1e-3, noise_v=1e-2, noise_seed=7)
    result = run_design(prepared, design)
    log, state = simulation_run_log(prepared, design, result)
    assert state == "measured"
    w = np.array([noise_sample(2, 1e-3, 1e-2, 7, max(k - 1, 0)) for k in range(51)])
    np.testing.assert_allclose(log.q - result.q, w[:, :2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(log.v - result.v, w[:, 2:], rtol=0, atol=1e-15)


def test_under_a_torque_limit_the_log_holds_the_saturated_torque():
    limit = 0.5
    prepared = _paper(torque_limit=[limit, limit])
    result = run_design(prepared, "tan")
    log, state = simulation_run_log(prepared, "tan", result)
    assert state == "true"
    np.testing.assert_array_equal(log.tau, result.tau)
    assert np.abs(log.tau).max() == limit  # saturated, and never past the limit


# -- the hardware log is a run log ---------------------------------------------


def _hardware_log(tmp_path, duration):
    setup = MakeHardwareSetup(
        load_scenario("iiwa14"), "iiwa", duration=duration, lcm_url="memq://"
    )
    lcm = DrakeLcm("memq://")
    robot = SimulatedRobot(setup, lcm, lockstep=True, low_pass_hz=0.0, rate_limit=0.0)
    run = HardwareLoop(setup, lcm, idle=robot.Poll, watchdog=5.0).Run()
    path = tmp_path / "hardware.npz"
    write_log(path, setup, run)
    return setup, run, path


def test_the_hardware_log_is_a_run_log_of_the_applied_torque(tmp_path):
    setup, run, path = _hardware_log(tmp_path, 0.02)
    log = load(path)
    log.check_arm(setup.prepared.plant)
    assert (log.torque, log.source, log.num_samples) == ("applied", "iiwa", 21)
    np.testing.assert_array_equal(log.tau, run.log["tau_law"])
    np.testing.assert_array_equal(log.q, run.log["q"])
    with np.load(path, allow_pickle=False) as raw:  # its own keys kept
        assert str(raw["format"]) == LOG_FORMAT
        for key in ("tau_commanded", "tau_measured", "tau_law", "theta_hat"):
            assert key in raw.files
