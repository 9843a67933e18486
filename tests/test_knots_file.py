"""A knots file's errors name the file, the line and what is wrong with it."""

import numpy as np
import pytest

from blf_drake.cli.main import main
from blf_drake.scenario import find_scenario, load_scenario, prepare

PAPER = find_scenario("paper").read_text()
TRAJECTORY = PAPER.splitlines()[3]


def scenario_with_knots(tmp_path, csv_text: str) -> str:
    (tmp_path / "knots.csv").write_text(csv_text)
    text = PAPER.replace(
        TRAJECTORY, "trajectory: {kind: piecewise_polynomial, knots_file: knots.csv}"
    ).replace("duration: 20.0", "duration: 1.0")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    "csv_text, expected",
    [
        (
            "# t, q1, q2\n0, 0, 0\n1, 0.5\n",
            "line 3 of {path} ('1, 0.5'): has 2 values; give t and 2 joint "
            "positions (3 values)",
        ),
        ("0, 0, 0\n\n1, 0.5, oops\n", "line 3 of {path} ('1, 0.5, oops'): not comma"),
        ("0, 0, 0\n1, nan, 0\n", "line 2 of {path} ('1, nan, 0'): every value"),
        ("0, 0, 0\n1, 0, 0\n1, 0, 0\n", "line 3 of {path} ('1, 0, 0'): times must"),
        ("# only a comment\n0, 0, 0\n", "{path} needs two or more rows of knots"),
    ],
)
def test_bad_knots_file_names_its_line(tmp_path, capsys, csv_text, expected):
    path = scenario_with_knots(tmp_path, csv_text)
    assert main(["run", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "trajectory.knots_file = 'knots.csv': " in err[0]
    assert expected.format(path=tmp_path / "knots.csv") in err[0]


def test_comments_and_blank_lines_are_skipped(tmp_path):
    path = scenario_with_knots(
        tmp_path, "# t, q1, q2\n0.0, 0.0, 0.0  # at rest\n\n1.0, 0.01, -0.01\n"
    )
    trajectory = prepare(load_scenario(path)).trajectory
    np.testing.assert_allclose(trajectory.Eval(0.0)[0], [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(trajectory.Eval(1.0)[0], [0.01, -0.01], atol=1e-15)


def test_a_device_or_a_huge_knots_file_is_refused(tmp_path, capsys):
    from blf_drake.scenario.parts import MAX_KNOTS_FILE_BYTES

    big = tmp_path / "big.csv"
    big.write_text("0, 0, 0\n" * (MAX_KNOTS_FILE_BYTES // 8 + 1))
    for name, message in (("/dev/zero", "not a regular file"), (str(big), "bytes")):
        text = PAPER.replace(
            TRAJECTORY,
            f"trajectory: {{kind: piecewise_polynomial, knots_file: {name}}}",
        )
        path = tmp_path / "s.yaml"
        path.write_text(text)
        assert main(["run", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err


def test_knots_given_to_a_sine_ramp_are_refused():
    from blf_drake.scenario import ScenarioError

    s = load_scenario("paper")
    s.trajectory.knots_file = "knots.csv"
    with pytest.raises(ScenarioError, match=r"trajectory.knots_file: a sine_ramp"):
        prepare(s)
