"""The command line: argparse-style one-line errors with exit code 2, ``--version``, help for
every option, case-insensitive scenes, and ``experiment`` writing a folder like ``bench``."""

from __future__ import annotations

import csv
import json
import math
import sys
import warnings

import pytest

import hig_env
from hig_env.__main__ import build_parser, main
from hig_env.errors import SyntheticDataWarning

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")


def fails(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2, argv
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error:" in err[0], err
    return err[0]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["bench", "--env", "Foo-v0"], "unknown env id 'Foo-v0'"),
        (["bench", "--policies", "mcts-homotopic,foo"], "unknown policy 'foo'"),
        (["bench", "--policies", ","], "at least one policy"),
        (["bench", "--episodes", "0"], "must be >= 1"),
        (["bench", "--episodes", "two"], "expected an integer"),
        (["bench", "--data-dir", "/nonexistent"], "'/nonexistent' does not exist"),
        (["bench", "--model", "/nonexistent/model.zip"], "does not exist"),
        (["bench", "--iterations", "-5"], "must be >= 1"),
        (["experiment", "--scene", "mars"], "unknown scene 'mars'"),
        (["experiment", "--threshold", "5"], "must be in [0, 1]"),
        (["experiment", "--episodes", "0"], "must be >= 1"),
        (["experiment", "--data-dir", "/nonexistent"], "does not exist"),
    ],
)
def test_bad_options_are_one_line_errors(argv, needle, capsys):
    assert needle in fails(argv, capsys)


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"hig-env {hig_env.__version__}"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (
            ["bench", "--polices", "x"],
            "unrecognized arguments: --polices x (did you mean '--policies'?)",
        ),
        (
            ["bench", "--episode", "5"],
            "unrecognized arguments: --episode 5 (did you mean '--episodes'?)",
        ),
        (["bench", "--iter=5"], "(did you mean '--iterations'?)"),
        (["bnech"], "invalid choice: 'bnech' (did you mean 'bench'?)"),
        (["bench", "--reward-mode", "homotopc"], "'homotopc' (did you mean 'homotopic'?)"),
        (
            ["bench", "--policies", "mcts-homotopc"],
            "'mcts-homotopc' (did you mean 'mcts-homotopic'?)",
        ),
        (
            ["bench", "--env", "HomotopicTracking-Sim33-v0"],
            "(did you mean 'HomotopicTracking-Sim3-v0'?)",
        ),
        (["experiment", "--scene", "atx"], "unknown scene 'atx' (did you mean 'atc'?)"),
        (
            ["experiment", "--gain", "homotopc"],
            "unknown gain 'homotopc' (did you mean 'homotopic'?)",
        ),
        (["experiment", "--planner", "exakt"], "(did you mean 'exact'?)"),
    ],
)
def test_misspelt_options_and_values_name_the_closest(argv, needle, capsys):
    line = fails(argv, capsys)
    assert needle in line
    # The command the option was given to reports it, under the program's name.
    command = "" if argv[0] == "bnech" else f" {argv[0]}"
    assert line.startswith(f"python -m hig_env{command}: error: "), line


def test_options_are_not_matched_by_prefix(capsys):
    for argv in (
        ["bench", "--episode", "5"],
        ["bench", "--no-plot"],
        ["experiment", "--iter", "9"],
    ):
        assert "unrecognized arguments" in fails(argv, capsys)
    args = build_parser().parse_args(["bench", "--episodes", "5", "--no-plots"])
    assert args.episodes == 5 and args.no_plots


def test_errors_name_the_program_the_user_typed(monkeypatch, capsys):
    import subprocess

    monkeypatch.setattr(sys, "argv", ["/usr/local/bin/hig-env", "bench", "--polices", "x"])
    assert fails(sys.argv[1:], capsys).startswith("hig-env bench: error: unrecognized")
    out = subprocess.run(
        [sys.executable, "-m", "hig_env", "bench", "--polices", "x"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    assert out.stderr.startswith("python -m hig_env bench: error: unrecognized"), out.stderr


def test_the_unknown_policy_message_lists_each_commands_policies_once(capsys):
    from hig_env.bench.multi import MULTI_POLICIES
    from hig_env.bench.policies import POLICY_NAMES

    line = fails(["bench", "--policies", "foo"], capsys)
    single, multi = line.split("; bench: ")[1].split("; bench --multi: ")
    multi = multi.removesuffix(" (see --help)")
    assert single.split(", ") == list(POLICY_NAMES)
    assert multi.split(", ") == list(MULTI_POLICIES)
    assert len(set(POLICY_NAMES)) == len(POLICY_NAMES)


@pytest.mark.parametrize("command", ["demo", "experiment", "bench"])
def test_every_command_has_version(command, capsys):
    with pytest.raises(SystemExit) as e:
        main([command, "--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"hig-env {hig_env.__version__}"


def test_every_option_has_help():
    parser = build_parser()
    subs = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, sub in subs.choices.items():
        for action in sub._actions:
            if action.option_strings:
                assert action.help, f"{name} {action.option_strings} has no help"


def test_scene_names_are_case_insensitive():
    args = build_parser().parse_args(["experiment", "--scene", "ATC"])
    assert args.scene == "atc"
    args = build_parser().parse_args(["experiment", "--scene", "Sim3"])
    assert args.scene == "sim3"


def test_bench_model_without_the_train_extra_names_it(tmp_path, monkeypatch, capsys):
    model = tmp_path / "model.zip"
    model.write_bytes(b"PK")
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    line = fails(
        ["bench", "--env", "HomotopicTracking-Sim3-v0", "--model", str(model), "--no-progress"],
        capsys,
    )
    assert "pip install '.[train]'" in line and line.startswith("python -m hig_env bench: error:")


def test_runtime_errors_are_one_line_too(tmp_path, capsys):
    # An existing folder without the scene's data: the loader's error, not a traceback.
    line = fails(
        ["experiment", "--scene", "thor", "--data-dir", str(tmp_path), "--no-progress"], capsys
    )
    assert "error:" in line


def test_experiment_writes_a_folder_like_bench(tmp_path, capsys):
    out_e, out_b = tmp_path / "exp", tmp_path / "bench"
    common = ["--episodes", "3", "--iterations", "200", "--no-progress"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        assert (
            main(
                ["experiment", "--scene", "SIM3", "--planner", "mcts", "exact", "--out", str(out_e)]
                + common
                + ["--json", str(tmp_path / "all.jsonl")]
            )
            == 0
        )
        assert (
            main(
                ["bench", "--env", "HomotopicTracking-Sim3-v0", "--policies", "greedy,random"]
                + ["--out", str(out_b)]
                + common
            )
            == 0
        )
    printed = capsys.readouterr().out
    assert "mcts-homotopic@experiment" in printed and "exact-homotopic@experiment" in printed
    for name in ("episodes.csv", "summary.json", "table.txt", "measurements.png", "de_t.png"):
        assert (out_e / name).is_file(), name
    assert (out_e / "sensing_heatmap.png").is_file()
    with open(out_e / "episodes.csv") as f:
        exp_rows = list(csv.DictReader(f))
    with open(out_b / "episodes.csv") as f:
        bench_rows = list(csv.DictReader(f))
    assert list(exp_rows[0]) == list(bench_rows[0])
    # The experiment's methods are named apart from bench's policies (another protocol).
    names = {"mcts-homotopic@experiment", "exact-homotopic@experiment"}
    assert {r["policy"] for r in exp_rows} == names
    bench_names = {r["policy"] for r in bench_rows}
    assert {"greedy", "random"} <= bench_names
    assert not any(n.endswith("@experiment") for n in bench_names)
    exp_summary = json.loads((out_e / "summary.json").read_text())["summary"]
    bench_summary = json.loads((out_b / "summary.json").read_text())["summary"]
    assert list(exp_summary[0]) == list(bench_summary[0])
    assert {r["policy"] for r in exp_summary} == names
    # The return is the env's reward net of its cost: the experiment runs no env, so it has
    # none (its realised gain stays in the JSON lines' kl_reward).
    assert all(r["ret"] == "nan" for r in exp_rows)
    assert all(math.isnan(r["mean_return"]) for r in exp_summary)
    assert all(not math.isnan(r["mean_return"]) for r in bench_summary)
    table = (out_e / "table.txt").read_text()
    assert all(n in table for n in names)
    lines = (out_e / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 6
    first = json.loads(lines[0])
    assert first["planner"] == "mcts" and len(first["de"]) == 100
    assert (tmp_path / "all.jsonl").read_text().splitlines() == lines


def test_experiment_methods_are_bench_names_with_the_protocol_suffix():
    from hig_env.bench import POLICY_NAMES
    from hig_env.experiment_cli import bench_name, method_name

    assert method_name("homotopic", "mcts") == "mcts-homotopic@experiment"
    assert method_name("metric", "exact", "paper") == "exact-metric@experiment"
    assert method_name("homotopic", "mcts", "paper") == "mcts-paper-homotopic@experiment"
    assert method_name("trajectory:1:0.1", "mcts") == "mcts-trajectory:1:0.1@experiment"
    for gain in hig_env.GAINS:
        for planner, variant in (("mcts", "tuned"), ("mcts", "paper"), ("exact", "tuned")):
            name = method_name(gain, planner, variant)
            assert name not in POLICY_NAMES and bench_name(name) in POLICY_NAMES
    assert not any(n.endswith("@experiment") for n in POLICY_NAMES)
    assert bench_name("mcts-homotopic") is None and bench_name("@experiment") is None


@pytest.mark.parametrize(
    "policies", ["mcts-homotopic@experiment", "greedy,exact-metric@experiment"]
)
def test_bench_refuses_an_experiment_method_naming_the_command(policies, capsys):
    line = fails(["bench", "--policies", policies], capsys)
    name = next(p for p in policies.split(",") if p.endswith("@experiment"))
    assert f"policy {name!r} is a method of the experiment protocol" in line
    assert "`python -m hig_env experiment`" in line
    assert f"as {name.removesuffix('@experiment')!r}" in line


def test_an_unknown_name_with_the_suffix_is_an_unknown_policy(capsys):
    line = fails(["bench", "--policies", "mcts-homotopc@experiment"], capsys)
    assert "unknown policy 'mcts-homotopc@experiment'" in line


def test_run_bench_refuses_an_experiment_method_too():
    from hig_env.bench import run_bench
    from hig_env.errors import InvalidArgumentError

    with pytest.raises(InvalidArgumentError, match="method of the experiment protocol"):
        run_bench("HomotopicTracking-Sim3-v0", policies=["mcts-homotopic@experiment"])
