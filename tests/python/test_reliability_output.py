"""Nothing lost: ``bench`` and ``experiment`` check ``--out`` before any work, append each
finished episode at once, stop cleanly on SIGINT and SIGTERM with the summary of what
finished, ``--resume`` an interrupted run to the records of an uninterrupted one, and never
mix two runs in one folder; ``--workers 2`` gives the records of ``--workers 1``."""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from hig_env.__main__ import main
from hig_env.bench import run_bench
from hig_env.bench.output import EpisodeJournal, OutputFolderError, prepare_out_dir, read_journal
from hig_env.errors import SyntheticDataWarning

ENV = "HomotopicTracking-Sim3-v0"
BENCH = [
    sys.executable,
    "-m",
    "hig_env",
    "bench",
    "--env",
    ENV,
    "--policies",
    "mcts-homotopic,greedy,random",
    "--episodes",
    "12",
    "--iterations",
    "300",
    "--no-progress",
    "--no-plots",
]
EXPERIMENT = [
    sys.executable,
    "-W",
    "ignore::UserWarning",  # the synthetic-data warning: stderr holds only the command's lines
    "-m",
    "hig_env",
    "experiment",
    "--scene",
    "sim3",
    "--planner",
    "mcts",
    "exact",
    "--episodes",
    "20",
    "--iterations",
    "300",
    "--no-progress",
    "--no-plots",
]


def run(argv: list[str], timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout)


def records(out: Path) -> list[dict[str, str]]:
    """The CSV rows of a folder without the wall time, in file order."""
    with open(out / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("wall_time")
    return rows


def full_records(out: Path) -> list[dict[str, object]]:
    lines = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    for r in lines:
        for k in ("wall_time", "eval_time", "heatcube_seconds", "plan_seconds"):
            r.pop(k, None)
    return lines


def assert_complete_lines(out: Path) -> int:
    """Every line of the journal files is whole: the CSV's rows have every column, the JSON
    lines parse; returns the number of episodes."""
    text = (out / "episodes.csv").read_text()
    assert text == "" or text.endswith("\n")
    with open(out / "episodes.csv", newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        rows = list(reader)
    if header is not None:
        assert all(len(r) == len(header) for r in rows), rows
    jsonl = (out / "episodes.jsonl").read_text() if (out / "episodes.jsonl").exists() else ""
    assert jsonl == "" or jsonl.endswith("\n")
    for line in jsonl.splitlines():
        json.loads(line)
    return len(rows)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("whole") / "run"
    p = run([*BENCH, "--workers", "1", "--out", str(out)])
    assert p.returncode == 0, p.stderr
    return out


@pytest.fixture(scope="module")
def uninterrupted_experiment(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("whole-exp") / "run"
    p = run([*EXPERIMENT, "--out", str(out)])
    assert p.returncode == 0, p.stderr
    return out


def _fifo(tmp_path: Path) -> Path:
    path = tmp_path / "fifo"
    os.mkfifo(path)
    return path


def _file(tmp_path: Path) -> Path:
    path = tmp_path / "file.txt"
    path.write_text("mine\n")
    return path


def _read_only(tmp_path: Path) -> Path:
    # /proc refuses new files even to root; a chmod-ed folder does not stop root.
    return Path("/proc/hig-env-out")


@pytest.mark.parametrize("command", ["bench", "experiment"])
@pytest.mark.parametrize(
    ("target", "needle"),
    [
        (_file, "is a regular file, not a folder"),
        (_fifo, "is a FIFO, not a folder"),
        (lambda _: Path("/dev/null"), "is a character device, not a folder"),
        (_read_only, "cannot be created"),
    ],
)
def test_out_that_cannot_hold_a_run_fails_at_once(tmp_path, command, target, needle, capsys):
    out = target(tmp_path)
    argv = BENCH if command == "bench" else EXPERIMENT
    p = run([*argv, "--out", str(out)], timeout=60)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and needle in lines[0] and str(out) in lines[0], lines
    # The check itself, timed in this process (an interpreter's start-up on a busy machine
    # is not the command's): well under a second, before any work.
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        main([*argv[argv.index(command) :], "--out", str(out)])
    assert e.value.code == 2
    assert time.perf_counter() - t0 < 1.0
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    if out.name == "file.txt":
        assert out.read_text() == "mine\n"


def test_read_only_folder_is_refused(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        if os.access(folder, os.W_OK):  # root
            folder = Path("/proc")
        with pytest.raises(OutputFolderError, match="not writable"):
            prepare_out_dir(folder, {"command": "bench"})
    finally:
        (tmp_path / "ro").chmod(0o755)


def test_experiment_json_onto_a_fifo_or_a_folder_fails_at_once(tmp_path, capsys):
    argv = EXPERIMENT[EXPERIMENT.index("experiment") :]
    for target, needle in ((_fifo(tmp_path), "not a regular file"), (tmp_path, "is a folder")):
        p = run([*EXPERIMENT, "--out", str(tmp_path / "o"), "--json", str(target)], timeout=60)
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], lines
        t0 = time.perf_counter()
        with pytest.raises(SystemExit):
            main([*argv, "--out", str(tmp_path / "o"), "--json", str(target)])
        assert time.perf_counter() - t0 < 1.0
        capsys.readouterr()
    existing = _file(tmp_path)
    p = run([*EXPERIMENT, "--out", str(tmp_path / "o2"), "--json", str(existing)], timeout=60)
    assert p.returncode == 2 and "exists" in p.stderr
    assert existing.read_text() == "mine\n"


def _interrupt(
    argv: list[str], out: Path, sig: int, delay: float
) -> subprocess.CompletedProcess[str]:
    """Run ``argv`` and send it ``sig`` ``delay`` seconds after its run began (its
    ``run.json`` appeared: the interpreter's start-up is Python's, not the run's)."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "run.json").exists() and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.005)
    time.sleep(delay)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)


def test_the_program_ignores_signals_once_a_run_block_has_ended():
    # The window in which a signal killed a finished run (status -15, no message): after the
    # run's block, while its table prints. As a library the old handlers come back.
    from hig_env.bench import stopping

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with stopping.stop_on_signals():
            assert signal.getsignal(signal.SIGTERM) is stopping._handler
        assert {s: signal.getsignal(s) for s in before} == before
        stopping.ignore_signals_after_runs()
        with stopping.stop_on_signals():
            assert signal.getsignal(signal.SIGTERM) is stopping._handler
        assert all(signal.getsignal(s) == signal.SIG_IGN for s in before)
    finally:
        stopping._state["ignore_after"] = False
        for s, h in before.items():
            signal.signal(s, h)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_at_a_random_moment_keeps_every_finished_episode(tmp_path, uninterrupted, sig):
    out = tmp_path / "run"
    delay = random.uniform(0.0, 5.0)
    p = _interrupt([*BENCH, "--workers", "2", "--out", str(out)], out, sig, delay)
    name = signal.Signals(sig).name
    if p.returncode == 0:  # finished before the signal
        assert records(out) == records(uninterrupted)
        return
    assert p.returncode == 128 + sig, (delay, p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, (delay, lines)
    assert f"stopped by {name}" in lines[0] and str(out.resolve()) in lines[0], lines
    n = assert_complete_lines(out)
    whole = records(uninterrupted)
    got = records(out)
    assert len(got) == n <= len(whole)
    assert all(r in whole for r in got)
    if n:
        summary = json.loads((out / "summary.json").read_text())
        assert sum(s["episodes"] for s in summary["summary"]) == n
    # --resume finishes it with the uninterrupted run's records.
    p = run([*BENCH, "--workers", "2", "--out", str(out), "--resume"])
    assert p.returncode == 0, p.stderr
    assert records(out) == whole
    assert full_records(out) == full_records(uninterrupted)


def test_kill_9_leaves_only_complete_lines_and_resume_completes(tmp_path, uninterrupted):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*BENCH, "--workers", "2", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    # Kill it once some episodes are on disk (or after 30 s).
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        csv_path = out / "episodes.csv"
        if csv_path.exists() and csv_path.read_text().count("\n") >= 4:
            break
        time.sleep(0.02)
    time.sleep(random.uniform(0.0, 0.3))
    proc.kill()
    proc.wait()
    n = assert_complete_lines(out)
    assert 0 < n
    whole = records(uninterrupted)
    assert all(r in whole for r in records(out))
    p = run([*BENCH, "--workers", "1", "--out", str(out), "--resume"])
    assert p.returncode == 0, p.stderr
    assert records(out) == whole
    assert full_records(out) == full_records(uninterrupted)


def test_a_used_folder_is_refused_and_overwrite_leaves_one_run(tmp_path, uninterrupted):
    out = tmp_path / "run"
    short = [*BENCH[: BENCH.index("--episodes")], "--episodes", "2", *BENCH[-4:]]
    assert run([*short, "--out", str(out)]).returncode == 0
    (out / "de_t.png").write_bytes(b"a plot of the first run")
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    # Another run (seed 1) into it: refused, nothing touched.
    p = run([*short, "--seed", "1", "--out", str(out)])
    assert p.returncode == 2 and "already holds another run" in p.stderr, p.stderr
    assert {f.name: f.read_bytes() for f in out.iterdir()} == before
    # --resume of another run: refused too.
    p = run([*short, "--seed", "1", "--out", str(out), "--resume"])
    assert p.returncode == 2 and "holds another run (seed 0 there, 1 now)" in p.stderr, p.stderr
    # --overwrite: only the second run's files.
    p = run([*short, "--seed", "1", "--out", str(out), "--overwrite"])
    assert p.returncode == 0, p.stderr
    assert not (out / "de_t.png").exists()
    assert {r["seed"] for r in records(out)} == {"1", "2"}
    assert json.loads((out / "run.json").read_text())["seed"] == 1
    # A folder holding someone else's file is never cleared.
    (out / "notes.txt").write_text("mine")
    p = run([*short, "--out", str(out), "--overwrite"])
    assert p.returncode == 2 and "notes.txt" in p.stderr
    assert (out / "notes.txt").read_text() == "mine"


def test_resume_of_a_finished_run_keeps_its_records(tmp_path, uninterrupted):
    out = tmp_path / "run"
    short = [*BENCH[: BENCH.index("--episodes")], "--episodes", "2", *BENCH[-4:]]
    assert run([*short, "--out", str(out)]).returncode == 0
    first = full_records(out)
    p = run([*short, "--out", str(out), "--resume"])
    assert p.returncode == 0, p.stderr
    assert full_records(out) == first


def test_experiment_interrupted_then_resumed_equals_uninterrupted(
    tmp_path, uninterrupted_experiment
):
    out = tmp_path / "run"
    p = _interrupt([*EXPERIMENT, "--out", str(out)], out, signal.SIGINT, random.uniform(0, 3))
    if p.returncode != 0:
        assert p.returncode == 130, p.stderr
        assert len(p.stderr.strip().splitlines()) == 1, p.stderr
        assert_complete_lines(out)
        p = run([*EXPERIMENT, "--out", str(out), "--resume"])
        assert p.returncode == 0, p.stderr
    assert records(out) == records(uninterrupted_experiment)
    assert full_records(out) == full_records(uninterrupted_experiment)


def test_two_workers_give_the_records_of_one():
    kw = dict(
        policies=["mcts-homotopic", "mcts-metric", "greedy", "random"],
        episodes=8,
        iterations=300,
        progress=False,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        one = run_bench(ENV, workers=1, **kw)
        two = run_bench(ENV, workers=2, **kw)
    assert list(one.records) == list(two.records)
    for name in one.records:
        a = [r.to_json() for r in one.records[name]]
        b = [r.to_json() for r in two.records[name]]
        for x, y in zip(a, b, strict=True):
            x.pop("wall_time")
            y.pop("wall_time")
        assert a == b, name


def test_resumed_records_are_the_records(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        whole = run_bench(ENV, policies=["greedy", "random"], episodes=4, progress=False)
        part = [r for r in whole.records["greedy"][:2]]
        seen = []
        rest = run_bench(
            ENV,
            policies=["greedy", "random"],
            episodes=4,
            progress=False,
            workers=1,
            finished=part,
            on_record=seen.append,
        )
    assert len(seen) == 6 and all(r.policy != "greedy" or r.episode >= 2 for r in seen)
    for name in whole.records:
        a = [r.to_json() for r in whole.records[name]]
        b = [r.to_json() for r in rest.records[name]]
        for x, y in zip(a, b, strict=True):
            x.pop("wall_time")
            y.pop("wall_time")
        assert a == b


def test_journal_cuts_a_partial_last_line(tmp_path):
    with EpisodeJournal(tmp_path, ["a", "b"]) as j:
        j.append({"a": 1, "b": "x,y"}, {"a": 1})
        j.append({"a": 2, "b": "z"}, {"a": 2})
    with open(tmp_path / "episodes.jsonl", "a") as f:
        f.write('{"a": 3, "b"')  # a write cut by a kill
    assert read_journal(tmp_path) == [{"a": 1}, {"a": 2}]
    assert (tmp_path / "episodes.jsonl").read_text().endswith("}\n")
    assert (tmp_path / "episodes.csv").read_text() == 'a,b\n1,"x,y"\n2,z\n'


def test_a_signal_after_the_command_finished_keeps_its_status():
    # The window the random-moment tests hit only by chance: the command has written all
    # its output, the process has not exited yet.
    code = (
        "import os, signal, sys\n"
        "from hig_env.__main__ import main\n"
        "sys.argv = ['hig-env', 'demo']\n"
        "status = main()\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "os.kill(os.getpid(), signal.SIGTERM)\n"
        "sys.exit(status)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr
