"""A sweep's JSON lines file: its header identifies the experiment by content
(resuming another experiment's file is refused, naming what differs), a line
cut short is removed on resume so that the file stays valid JSON lines, and
a truncated header is one clear error. No simulation is needed for most of
these: the files are written by hand, as a killed sweep leaves them."""

from __future__ import annotations

import json

import pytest

from blf_drake.cli.main import main
from blf_drake.scenario import ScenarioError, find_scenario, load_scenario
from blf_drake.scenario import parse_scenario as parse
from blf_drake.sweep.monte_carlo import run_sweep
from blf_drake.sweep.records import SweepFile, SweepSettings, sweep_header

PAPER = find_scenario("paper").read_text()
RECORD = {"run": 0, "design": "tan", "draws": {}, "error": "ValueError: x"}


def settings(seed=7, duration=0.2, designs=("tan",), name="paper"):
    return SweepSettings(name, seed, duration, designs)


def header(scenario=None, **changes):
    return sweep_header(scenario or load_scenario("paper"), settings(**changes))


def write(path, *lines, end="\n"):
    path.write_text("\n".join(lines) + end)


@pytest.mark.parametrize(
    "theirs, mine, expected",
    [
        ({}, {"seed": 8}, "seed: 7 in the file, 8 here"),
        ({}, {"duration": 0.5}, "duration: 0.2 in the file, 0.5 here"),
        ({}, {"designs": ("tan", "log")}, 'designs: ["tan"] in the file, ["tan", "lo'),
        (
            {},
            {"scenario": parse(PAPER.replace("[0.1, 0.1]", "[0.2, 0.2]"))},
            "controller.Delta: [0.1, 0.1] in the file, [0.2, 0.2] here",
        ),
        (
            {},
            {"scenario": parse(PAPER + "sweep: {initial_error: 0.5}\n")},
            "sweep.initial_error: 0.9 in the file, 0.5 here",
        ),
    ],
    ids=["seed", "duration", "designs", "scenario text", "draws"],
)
def test_another_experiment_is_refused_naming_what_differs(
    tmp_path, theirs, mine, expected
):
    path = tmp_path / "runs.jsonl"
    write(path, json.dumps(header(**theirs)), json.dumps(RECORD))
    with pytest.raises(ScenarioError, match="holds another experiment") as refused:
        SweepFile(path, header(**mine)).read()
    assert expected in str(refused.value)
    assert len(str(refused.value).splitlines()) == 1


def test_the_same_experiment_reads_back_its_records(tmp_path):
    path = tmp_path / "runs.jsonl"
    write(path, json.dumps(header()), json.dumps(RECORD))
    assert SweepFile(path, header()).read() == [RECORD]


def test_a_line_cut_short_is_removed_on_resume(tmp_path):
    path = tmp_path / "runs.jsonl"
    second = {**RECORD, "run": 1}
    write(path, json.dumps(header()), json.dumps(RECORD), '{"run": 1, "desi', end="")
    sweep_file = SweepFile(path, header())
    assert sweep_file.read() == [RECORD] and sweep_file.cut_short
    sweep_file.open()
    sweep_file.append(second)
    sweep_file.close()
    lines = path.read_text().splitlines()
    assert [json.loads(line) for line in lines] == [header(), RECORD, second]


def test_a_whole_last_record_without_its_newline_is_kept(tmp_path):
    path = tmp_path / "runs.jsonl"
    write(path, json.dumps(header()), json.dumps(RECORD), end="")
    sweep_file = SweepFile(path, header())
    assert sweep_file.read() == [RECORD]
    sweep_file.open()
    sweep_file.append({**RECORD, "run": 1})
    sweep_file.close()
    assert [json.loads(x) for x in path.read_text().splitlines()][1:] == [
        RECORD,
        {**RECORD, "run": 1},
    ]


@pytest.mark.parametrize(
    "text, expected",
    [
        ('{"sweep": {"scenario": "pa', "its first line is not a whole sweep header"),
        ("[1, 2]\n", "its first line is not a whole sweep header"),
        ("{}\n", "its first line is not a whole sweep header"),
    ],
    ids=["truncated header", "not a header", "no sweep key"],
)
def test_a_file_that_is_no_sweep_file_is_one_clear_error(tmp_path, text, expected):
    path = tmp_path / "runs.jsonl"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=expected):
        SweepFile(path, header()).read()


def test_a_bad_line_inside_the_file_is_named(tmp_path):
    path = tmp_path / "runs.jsonl"
    write(path, json.dumps(header()), "not json", json.dumps(RECORD))
    with pytest.raises(ScenarioError, match="line 2 is not JSON"):
        SweepFile(path, header()).read()


def test_a_file_of_an_older_sweep_names_what_its_header_lacks(tmp_path):
    path = tmp_path / "runs.jsonl"
    old = {"sweep": {k: v for k, v in header()["sweep"].items() if k != "draws"}}
    write(path, json.dumps(old))
    with pytest.raises(ScenarioError, match=r"sweep: not in the file"):
        SweepFile(path, header()).read()


def test_resuming_an_edited_scenario_is_refused_by_run_sweep(tmp_path):
    """The audit's case: Δ edited from 0.1 to 0.2 between two sweeps."""
    path = tmp_path / "runs.jsonl"
    options = dict(seed=3, duration=0.2, designs=["tan"], path=path)
    run_sweep(load_scenario("paper"), 1, **options)
    edited = parse(PAPER.replace("[0.1, 0.1]", "[0.2, 0.2]"))
    edited.name = "paper"
    with pytest.raises(ScenarioError, match=r"controller.Delta: \[0.1, 0.1\] in"):
        run_sweep(edited, 2, **options)
    assert len(path.read_text().splitlines()) == 2  # untouched


@pytest.mark.parametrize(
    "scenario, seed, expected",
    [
        ("compare", "0", 'scenario: "paper" in the file, "compare" here'),
        ("paper", "8", "seed: 0 in the file, 8 here"),
    ],
)
def test_the_command_line_refuses_another_scenario_or_seed(
    tmp_path, capsys, scenario, seed, expected
):
    path = tmp_path / "runs.jsonl"
    paper = load_scenario("paper")
    mine = SweepSettings("paper", 0, paper.duration, tuple(paper.controller.designs))
    write(path, json.dumps(sweep_header(paper, mine)))
    argv = ["sweep", scenario, "--runs", "1", "--seed", seed, "--json", str(path)]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1
    assert "holds another experiment" in err and expected in err


def test_the_command_line_names_a_truncated_header(tmp_path, capsys):
    path = tmp_path / "runs.jsonl"
    path.write_text('{"sweep": {"scen')
    assert main(["sweep", "paper", "--runs", "1", "--json", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "not a whole sweep header" in err
