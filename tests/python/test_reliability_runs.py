"""Run folders and run processes under hostile conditions: two runs into one folder, a
``--overwrite`` that cannot replace every file, full disks, vanished and badly named folders,
FIFOs and damaged journals for ``--resume``, huge plans, closed pipes, a missing ``bench``
extra, signals at start-up and during the plots, ``bench --multi`` stopped and resumed, and
a pool worker killed with SIGKILL."""

from __future__ import annotations

import csv
import errno
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hig_env.__main__ import main
from hig_env.bench.output import (
    EpisodeJournal,
    OutputFolderError,
    claim_out_dir,
    prepare_out_dir,
)

ENV = "HomotopicTracking-Sim3-v0"
#: A run of a few seconds: long enough for a second run to start while it plays.
LONG = [
    "bench",
    "--env",
    ENV,
    "--policies",
    "mcts-homotopic,greedy,random",
    "--learned",
    "none",
    "--episodes",
    "12",
    "--iterations",
    "300",
    "--no-progress",
    "--no-plots",
]
#: A run of about a second.
SHORT = [
    "bench",
    "--env",
    ENV,
    "--policies",
    "greedy,random",
    "--learned",
    "none",
    "--episodes",
    "2",
    "--no-progress",
    "--no-plots",
]
PY = [sys.executable, "-W", "ignore::UserWarning"]  # the synthetic-data warning
CLI = [*PY, "-m", "hig_env"]


def run(argv: list[str], timeout: float = 300, **kw) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, **kw)


def records(out: Path) -> list[dict[str, str]]:
    """The CSV rows of a folder without the wall time, in file order."""
    with open(out / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("wall_time", None)
        r.pop("wall", None)
    return rows


def journal(out: Path) -> list[dict[str, object]]:
    lines = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    for r in lines:
        r.pop("wall_time", None)
        r.pop("wall", None)
    return lines


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every entry of ``folder``: a file's bytes, None for anything else."""
    return {
        p.name: (p.read_bytes() if p.is_file() and not p.is_symlink() else None)
        for p in folder.iterdir()
    }


def one_line(p: subprocess.CompletedProcess[str]) -> str:
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert "Traceback" not in p.stderr
    return lines[0]


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> Path:
    """An uninterrupted run of ``LONG``."""
    out = tmp_path_factory.mktemp("whole") / "run"
    p = run([*CLI, *LONG, "--workers", "1", "--out", str(out)])
    assert p.returncode == 0, p.stderr
    return out


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    """A finished run of ``SHORT``."""
    out = tmp_path_factory.mktemp("short") / "run"
    p = run([*CLI, *SHORT, "--out", str(out)])
    assert p.returncode == 0, p.stderr
    return out


def driver(code: str, *argv: str, env: dict[str, str] | None = None) -> list[str]:
    """A child running ``code`` (which may patch the package) then the program on ``argv``."""
    script = (
        "import sys\n"
        + textwrap.dedent(code)
        + f"\nsys.argv = ['hig-env', *{list(argv)!r}]\n"
        + "from hig_env.__main__ import main\nsys.exit(main())\n"
    )
    return [*PY, "-c", script]


# -- one run per folder -------------------------------------------------------------------


def test_a_locked_folder_is_refused_and_released(tmp_path):
    out = tmp_path / "run"
    with claim_out_dir(out, {"command": "bench", "seed": 0}) as held:
        before = snapshot(out)
        with pytest.raises(OutputFolderError, match="in use by another run"):
            claim_out_dir(out, {"command": "bench", "seed": 0}, resume=True)
        with pytest.raises(OutputFolderError, match="in use by another run"):
            claim_out_dir(out, {"command": "bench", "seed": 1}, overwrite=True)
        assert snapshot(out) == before
        held.discard()  # no record: what this claim created goes, folder and all
    assert not out.exists()
    # Released: the folder can be claimed again.
    claim_out_dir(out, {"command": "bench"}).release()
    assert (out / "run.json").is_file()


def test_a_run_into_a_folder_another_run_holds_touches_nothing(tmp_path, short_run):
    out = tmp_path / "run"
    shutil.copytree(short_run, out)
    before = snapshot(out)
    with claim_out_dir(out, json.loads((out / "run.json").read_text()), resume=True):
        for extra in ([], ["--resume"], ["--overwrite"]):
            p = run([*CLI, *SHORT, "--out", str(out), *extra], timeout=120)
            assert p.returncode == 2, p.stderr
            assert "in use by another run" in one_line(p) and str(out) in p.stderr
            assert snapshot(out) == before


def test_two_runs_started_together_into_one_folder(tmp_path, whole):
    out = tmp_path / "run"
    argv = [*CLI, *LONG, "--workers", "1", "--out", str(out)]
    first = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(random.uniform(0.0, 0.4))
    second = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    done = []
    for proc in (first, second):
        o, e = proc.communicate(timeout=300)
        done.append(subprocess.CompletedProcess(argv, proc.returncode, o, e))
    codes = sorted(p.returncode for p in done)
    assert codes == [0, 2], [(p.returncode, p.stderr) for p in done]
    refused = next(p for p in done if p.returncode == 2)
    line = one_line(refused)
    # Refused while the other played (or, had it finished first, as a used folder).
    assert "in use by another run" in line or "already holds another run" in line, line
    assert records(out) == records(whole)
    assert journal(out) == journal(whole)
    assert not [n for n in os.listdir(out) if n.startswith(".")]


def test_overwrite_replaces_nothing_when_a_run_file_is_a_folder(tmp_path, short_run, capsys):
    out = tmp_path / "run"
    shutil.copytree(short_run, out)
    (out / "table.txt").unlink()
    (out / "table.txt").mkdir()
    before = snapshot(out)
    with pytest.raises(SystemExit) as e:
        main([*SHORT, "--out", str(out), "--overwrite"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "table.txt is a folder" in err[0] and "nothing removed" in err[0]
    assert snapshot(out) == before


def test_overwrite_puts_every_file_back_when_one_cannot_be_moved(tmp_path, monkeypatch):
    out = tmp_path / "run"
    out.mkdir()
    for name in ("run.json", "episodes.csv", "episodes.jsonl", "summary.json"):
        (out / name).write_text(name)
    before = snapshot(out)
    real = os.rename
    calls = []

    def rename(a, b):
        calls.append(a)
        if len(calls) == 3:
            raise OSError(errno.EPERM, "Operation not permitted")
        return real(a, b)

    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OutputFolderError, match="cannot be replaced.*nothing removed"):
        prepare_out_dir(out, {"command": "bench"}, overwrite=True)
    monkeypatch.undo()
    assert snapshot(out) == before


def test_leftover_temporary_files_do_not_block_a_folder(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / ".run.json.12345.tmp").write_text("{")
    (out / ".summary-12345").mkdir()
    prepare_out_dir(out, {"command": "bench"})
    assert sorted(os.listdir(out)) == ["run.json"]


# -- writes that fail -----------------------------------------------------------------------

#: Patch the one write of every run file to fail with ENOSPC after ``N`` writes (the
#: failing one writes half its bytes first, as a disk filling up does).
FULL_DISK = """
import errno, os
import hig_env.bench.output as output
real, calls = output._write, [0]
def write(fd, data):
    calls[0] += 1
    if calls[0] > {n}:
        real(fd, data[: len(data) // 2])
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    return real(fd, data)
output._write = write
"""


def test_a_failed_append_leaves_no_partial_line(tmp_path, monkeypatch):
    import hig_env.bench.output as output

    with EpisodeJournal(tmp_path, ["a"]) as j:
        j.append({"a": 1}, {"a": 1})
        before = snapshot(tmp_path)
        real = output._write

        def half(fd, data):
            real(fd, data[: len(data) // 2])
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(output, "_write", half)
        with pytest.raises(OSError) as e:
            j.append({"a": 2}, {"a": 2})
        assert e.value.errno == errno.ENOSPC and e.value.filename.endswith("episodes.jsonl")
        assert snapshot(tmp_path) == before


def test_full_disk_mid_run_keeps_the_finished_episodes(tmp_path, whole):
    out = tmp_path / "run"
    # Two writes set the folder up (run.json, the CSV header), then two per episode (its JSON
    # line and its CSV row): the fifth episode's line fails, four are kept.
    p = run(driver(FULL_DISK.format(n=10), *LONG, "--workers", "1", "--out", str(out)))
    assert p.returncode == 1, p.stderr
    line = one_line(p)
    assert "No space left on device" in line and "episodes." in line, line
    assert "finished episode records are kept" in line and "--resume" in line, line
    got = journal(out)
    assert 0 < len(got) < len(journal(whole))
    assert all(r in journal(whole) for r in got)
    assert (out / "episodes.jsonl").read_text().endswith("\n")
    p = run([*CLI, *LONG, "--workers", "1", "--out", str(out), "--resume"])
    assert p.returncode == 0, p.stderr
    assert journal(out) == journal(whole)


def test_full_disk_from_the_start_leaves_nothing_behind(tmp_path):
    out = tmp_path / "run"
    p = run(driver(FULL_DISK.format(n=0), *SHORT, "--out", str(out)), timeout=120)
    assert p.returncode == 2, p.stderr
    line = one_line(p)
    assert "run.json" in line and "No space left on device" in line, line
    assert not out.exists()
    # The same folder, existing and empty: left empty, then usable.
    out.mkdir()
    p = run(driver(FULL_DISK.format(n=0), *SHORT, "--out", str(out)), timeout=120)
    assert p.returncode == 2 and os.listdir(out) == [], (p.stderr, os.listdir(out))
    assert run([*CLI, *SHORT, "--out", str(out)], timeout=120).returncode == 0


def test_out_removed_mid_run_is_one_line(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*CLI, *LONG, "--workers", "1", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        jsonl = out / "episodes.jsonl"
        if jsonl.exists() and jsonl.stat().st_size > 0:
            break
        time.sleep(0.02)
    shutil.rmtree(out)
    _, err = proc.communicate(timeout=300)
    p = subprocess.CompletedProcess([], proc.returncode, "", err)
    assert p.returncode == 1, err
    line = one_line(p)
    assert str(out) in line and "removed" in line, line


def test_names_over_255_bytes_are_one_line(tmp_path, capsys):
    for out in (tmp_path / ("x" * 300), tmp_path / ("y" * 300) / "run"):
        with pytest.raises(SystemExit) as e:
            main([*SHORT, "--out", str(out)])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "File name too long" in err[0], err


def test_non_utf8_paths(tmp_path):
    bad = os.fsencode(tmp_path) + b"/data-\xff"
    os.mkdir(bad)
    out = tmp_path / "out"
    p = run([*CLI, *SHORT, "--data-dir", os.fsdecode(bad), "--out", str(out)], timeout=120)
    assert p.returncode == 2, p.stderr
    line = one_line(p)
    assert "--data-dir" in line and "data-\\xff" in line and "not valid UTF-8" in line, line
    assert not out.exists()
    # An --out with such a name works, and is printed with the byte escaped.
    out = os.fsdecode(os.fsencode(tmp_path) + b"/out-\xff")
    p = run([*CLI, *SHORT, "--out", out], timeout=120)
    assert p.returncode == 0, p.stderr
    assert "out-\\xff" in p.stdout
    assert (Path(out) / "summary.json").is_file()


# -- --resume over what is not a run ------------------------------------------------------------


@pytest.mark.parametrize("name", ["run.json", "episodes.jsonl"])
def test_resume_refuses_a_fifo_at_once(tmp_path, short_run, name):
    out = tmp_path / "run"
    shutil.copytree(short_run, out)
    (out / name).unlink()
    os.mkfifo(out / name)
    p = run([*CLI, *SHORT, "--out", str(out), "--resume"], timeout=60)
    assert p.returncode == 2, p.stderr
    line = one_line(p)
    assert f"{out / name} is a FIFO, not a regular file" in line, line


def _resume_line(tmp_path, short_run, capsys, line: str) -> str:
    out = tmp_path / "run"
    shutil.copytree(short_run, out)
    lines = (out / "episodes.jsonl").read_text().splitlines()
    lines[1] = line
    (out / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        main([*SHORT, "--out", str(out), "--resume"])
    assert time.perf_counter() - t0 < 1.0  # before any work
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert f"{out / 'episodes.jsonl'}, line 2: not a record" in err[0], err
    return err[0]


def test_resume_checks_every_journal_line_first(tmp_path, short_run, capsys):
    first = json.loads((short_run / "episodes.jsonl").read_text().splitlines()[0])
    cases = {
        "[1, 2]": "not an object",
        '{"a": 1}': "no field 'policy'",
        json.dumps({**first, "episode": "zero"}): "episode = 'zero', expected an integer",
        json.dumps({k: v for k, v in first.items() if k != "de"}): "no field 'de'",
        json.dumps({**first, "measurements": [[0, [1, 2]]]}): "measurements",
        json.dumps({**first, "success": 1}): "success = 1, expected true or false",
        json.dumps({**first, "ret": 10**400}): "ret = 1000",
        "[" * 100000: "not a record",
    }
    for k, (line, needle) in enumerate(cases.items()):
        message = _resume_line(tmp_path / str(k), short_run, capsys, line)
        assert needle in message, (line[:40], message)


def test_resume_refuses_a_record_outside_the_plan(tmp_path, short_run):
    out = tmp_path / "run"
    shutil.copytree(short_run, out)
    lines = (out / "episodes.jsonl").read_text().splitlines()
    stray = {**json.loads(lines[0]), "episode": 50}
    (out / "episodes.jsonl").write_text("\n".join([*lines, json.dumps(stray)]) + "\n")
    before = snapshot(out)
    p = run([*CLI, *SHORT, "--out", str(out), "--resume"], timeout=120)
    assert p.returncode == 2, p.stderr
    line = one_line(p)
    assert "episode 50" in line and "not an episode of this run's plan of 2 episodes" in line
    assert snapshot(out) == before


def test_experiment_resume_checks_every_journal_line_first(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["experiment", "--scene", "sim3", "--episodes", "2", "--iterations", "100",
            "--no-progress", "--no-plots", "--out", str(out)]  # fmt: skip
    p = run([*PY, "-m", "hig_env", *argv], timeout=120)
    assert p.returncode == 0, p.stderr
    first = json.loads((out / "episodes.jsonl").read_text().splitlines()[0])
    cases = {
        "7": "not an object",
        json.dumps({k: v for k, v in first.items() if k != "planner"}): "no field 'planner'",
        json.dumps({**first, "index": "zero"}): "index = 'zero', expected an integer",
        json.dumps({k: v for k, v in first.items() if k != "de"}): "no field 'de'",
    }
    good = (out / "episodes.jsonl").read_text()
    for line, needle in cases.items():
        (out / "episodes.jsonl").write_text(good + line + "\n")
        with pytest.raises(SystemExit) as e:
            main([*argv, "--resume"])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{out / 'episodes.jsonl'}, line 3: not a record" in err[0]
        assert needle in err[0], err


def _journal_lines() -> st.SearchStrategy[bytes]:
    """Hostile journal contents: random bytes, random JSON, and a bench record and an
    experiment line with one field replaced by a random JSON value or removed."""
    from hig_env.bench.episodes import EpisodeRecord

    rec = EpisodeRecord(
        policy="greedy", episode=0, seed=0, trajectory=1, ret=0.5, success=True,
        n_measurements=3, n_detections=2, ade=0.4, weight_kld=0.1, wall_time=0.01,
        true_signature="(+1)", map_signature="(+1)", de=np.array([0.1, 0.2]),
        measurements=[(0, (1.0, 2.0), None), (2, (1.5, 2.5), (1.0, 1.0))],
    ).to_json()  # fmt: skip
    scalars = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=6)
    values = (
        scalars
        | st.lists(scalars, max_size=3)
        | st.dictionaries(st.text(max_size=4), scalars, max_size=3)
        | st.lists(st.lists(scalars, max_size=3), max_size=3)
    )
    experiment = {
        "gain": "homotopic", "planner": "mcts", "variant": "tuned", "index": 3, "episode": 0,
        "measurement_t": [0, 4], "measurement_robot": [[1.0, 2.0], [1.5, 2.5]],
        "measurement_z": [[1.0, 1.0], [None, None]], "weight_kld": [0.2, 0.1],
        "success": True, "n_measurements": 2, "n_detections": 1, "ade": 0.5, "wall_time": 0.1,
        "true_signature_str": "(+1)", "map_signature_str": "(+1)", "de": [0.1, 0.2],
    }  # fmt: skip

    def changed(base: dict[str, object]) -> st.SearchStrategy[bytes]:
        return st.builds(
            lambda key, value, drop: json.dumps(
                {
                    **{k: v for k, v in base.items() if not (drop and k == key)},
                    **({} if drop else {key: value}),
                }
            ).encode(),
            st.sampled_from(sorted(base)),
            values,
            st.booleans(),
        )

    line = (
        st.binary(max_size=80)
        | values.map(lambda v: json.dumps(v).encode())
        | changed(rec)
        | changed(experiment)
    )
    return st.lists(line, min_size=1, max_size=3).map(lambda ls: b"\n".join(ls) + b"\n")


@settings(max_examples=2000, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(data=_journal_lines())
def test_hostile_journals_get_only_the_projects_error(data):
    import tempfile

    from hig_env.bench.cli import _multi_finished
    from hig_env.bench.recording import finished_records
    from hig_env.experiment_cli import _finished_lines

    # A memory file system where there is one: 2,000 examples of file writes on a busy disk
    # are most of the test's time.
    shm = "/dev/shm" if os.access("/dev/shm", os.W_OK) else None
    with tempfile.TemporaryDirectory(dir=shm) as folder:
        (Path(folder) / "episodes.jsonl").write_bytes(data)
        readers = (finished_records, _multi_finished, lambda f: _finished_lines(f, {}, 0))
        for read in readers:
            try:
                read(Path(folder))
            except OutputFolderError as e:
                assert "episodes.jsonl, line" in str(e) and len(str(e)) < 600, str(e)


# -- plans, pipes, extras -------------------------------------------------------------------------


def test_a_plan_larger_than_memory_is_refused_at_once(tmp_path, capsys):
    out = tmp_path / "run"
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        main([*SHORT[:-4], "--episodes", "1000000000", *SHORT[-2:], "--out", str(out)])
    assert time.perf_counter() - t0 < 1.0
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--episodes = 1000000000" in err[0], err
    assert "of memory available" in err[0]
    assert not out.exists()


def test_a_closed_pipe_ends_quietly(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*CLI, *SHORT, "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before the first line
    err = proc.stderr.read().decode()
    proc.stderr.close()
    proc.wait(timeout=120)
    assert proc.returncode == 141, err
    assert err == "", err
    assert (out / "summary.json").is_file()
    # As a shell pipeline.
    p = run(
        ["sh", "-c", f'"$@" --out {tmp_path / "run2"} | head -1', "sh", *CLI, *SHORT], timeout=120
    )
    assert p.returncode == 0 and p.stderr == "", p.stderr


def test_a_missing_bench_extra_is_found_before_any_work(tmp_path):
    shim = tmp_path / "shim" / "matplotlib"
    shim.mkdir(parents=True)
    (shim / "__init__.py").write_text(
        "raise ModuleNotFoundError(\"No module named 'matplotlib'\", name='matplotlib')\n"
    )
    env = {**os.environ, "PYTHONPATH": str(shim.parent)}
    out = tmp_path / "run"
    argv = [a for a in SHORT if a != "--no-plots"]
    t0 = time.monotonic()
    p = run([*CLI, *argv, "--out", str(out)], timeout=120, env=env)
    assert p.returncode == 2, p.stderr
    line = one_line(p)
    assert "pip install 'hig-env[bench]'" in line and "--no-plots" in line, line
    assert not out.exists()
    assert time.monotonic() - t0 < 30
    p = run(
        [
            *CLI,
            "experiment",
            "--scene",
            "sim3",
            "--episodes",
            "1",
            "--no-progress",
            "--out",
            str(out),
        ],
        timeout=120,
        env=env,
    )
    assert p.returncode == 2 and "hig-env[bench]" in one_line(p)
    assert not out.exists()
    # Without the plots the run works.
    p = run([*CLI, *SHORT, "--out", str(out)], timeout=120, env=env)
    assert p.returncode == 0, p.stderr


# -- signals --------------------------------------------------------------------------------------


READY = "import os\nimport hig_env.__main__\nos.write(1, b'ready\\n')\n"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_as_the_program_starts_is_one_line(tmp_path, sig):
    # From 5 ms on: the few bytecodes between the marker and main's first line are not main's.
    for delay in (0.005, 0.05, 0.15, 0.35):
        out = tmp_path / f"run-{delay}"
        proc = subprocess.Popen(
            driver(READY, *LONG, "--out", str(out)),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert proc.stdout is not None
        assert proc.stdout.readline() == "ready\n"
        time.sleep(delay)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 128 + sig, (delay, proc.returncode, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, (delay, err)
        name = signal.Signals(sig).name
        assert "interrupted" in lines[0] or f"stopped by {name}" in lines[0], lines


def test_a_signal_during_the_plots_is_not_swallowed(tmp_path):
    out = tmp_path / "run"
    patch = """
    import os, signal
    import hig_env.bench.plots as plots
    real = plots.plot_measurements
    def plot(result, path):
        os.kill(os.getpid(), signal.SIGTERM)
        return real(result, path)
    plots.plot_measurements = plot
    """
    argv = [a for a in SHORT if a != "--no-plots"]
    p = run(driver(patch, *argv, "--out", str(out)), timeout=120)
    assert p.returncode == 128 + signal.SIGTERM, p.stderr
    line = one_line(p)
    assert "stopped by SIGTERM" in line and "wrote the summary of the 4 finished" in line, line
    assert (out / "summary.json").is_file()
    assert not [n for n in os.listdir(out) if n.startswith(".")]


MULTI = [
    "bench",
    "--multi",
    "2",
    "2",
    "--env",
    ENV,
    "--policies",
    "team-mcts-homotopic,random",
    "--episodes",
    "4",
    "--iterations",
    "100",
    "--no-progress",
]


@pytest.fixture(scope="module")
def whole_multi(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("multi") / "run"
    p = run([*CLI, *MULTI, "--out", str(out)])
    assert p.returncode == 0, p.stderr
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_multi_bench_stops_on_signals_and_resumes(tmp_path, whole_multi, sig):
    name = signal.Signals(sig).name
    for records_first in (False, True):
        out = tmp_path / f"run-{records_first}"
        proc = subprocess.Popen(
            [*CLI, *MULTI, "--out", str(out)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            jsonl = out / "episodes.jsonl"
            if (out / "run.json").exists() and not records_first:
                break
            if jsonl.exists() and jsonl.stat().st_size > 0:
                break
            time.sleep(0.005)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        if proc.returncode != 0:
            assert proc.returncode == 128 + sig, err
            line = one_line(subprocess.CompletedProcess([], 1, "", err))
            assert f"stopped by {name}" in line and "continue with --resume" in line, line
            got = journal(out)
            assert all(r in journal(whole_multi) for r in got)
            if records_first:
                assert got and "wrote the summary of the" in line, line
            p = run([*CLI, *MULTI, "--out", str(out), "--resume"])
            assert p.returncode == 0, p.stderr
        assert records(out) == records(whole_multi)
        assert journal(out) == journal(whole_multi)


# -- a killed worker ------------------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _workers(pid: int) -> list[int]:
    out = []
    for c in _children(pid):
        try:
            cmd = Path(f"/proc/{c}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd:
            out.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc")
def test_a_killed_worker_is_replayed_within_a_minute(tmp_path, whole):
    out = tmp_path / "run"
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [*CLI, *LONG, "--workers", "2", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    victim = None
    while time.monotonic() - t0 < 60 and proc.poll() is None:
        jsonl = out / "episodes.jsonl"
        workers = _workers(proc.pid)
        if jsonl.exists() and jsonl.stat().st_size > 0 and len(workers) == 2:
            victim = workers[0]
            os.kill(victim, signal.SIGKILL)
            break
        time.sleep(0.02)
    assert victim is not None, "no worker to kill"
    _, err = proc.communicate(timeout=max(1.0, 60 - (time.monotonic() - t0)))
    assert time.monotonic() - t0 < 60
    assert proc.returncode == 0, err
    assert records(out) == records(whole)
    assert journal(out) == journal(whole)


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc")
def test_workers_end_with_a_killed_parent(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*CLI, *LONG, "--workers", "2", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while time.monotonic() < deadline and len(workers) < 2 and proc.poll() is None:
        workers = _workers(proc.pid)
        time.sleep(0.05)
    assert len(workers) == 2
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "orphaned workers"


class _Suicidal:
    """A policy factory whose policy kills its worker at its first action."""

    name = "suicidal"

    def __call__(self, env):
        from hig_env.policies import RandomPolicy

        class Die(RandomPolicy):
            def act(self, obs, info):
                os.kill(os.getpid(), signal.SIGKILL)

        return Die(env)


def test_a_worker_dying_on_every_attempt_stops_the_run_naming_the_episode():
    import warnings

    from hig_env.bench.episodes import make_env
    from hig_env.bench.pool import MAX_ATTEMPTS, WorkerLostError, iter_records
    from hig_env.errors import SyntheticDataWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = make_env(ENV)
    tasks = [(0, 0, 0, ("suicidal",)), (1, 1, 1, ("suicidal",))]  # two: a pool, not this process
    t0 = time.monotonic()
    with pytest.raises(WorkerLostError) as e:
        list(iter_records(env, ENV, {}, [("suicidal", _Suicidal())], tasks, workers=2))
    assert time.monotonic() - t0 < 60
    assert f"killed by SIGKILL {MAX_ATTEMPTS} times while playing episode" in str(e.value)


# -- experiment --json through a link --------------------------------------------------------------


def test_experiment_json_writes_through_a_link(tmp_path):
    target = tmp_path / "results" / "all.jsonl"
    target.parent.mkdir()
    link = tmp_path / "latest.jsonl"
    link.symlink_to(target)
    argv = [*CLI, "experiment", "--scene", "sim3", "--episodes", "1", "--iterations", "100",
            "--no-progress", "--no-plots", "--json", str(link)]  # fmt: skip
    p = run([*argv, "--out", str(tmp_path / "a")], timeout=120)
    assert p.returncode == 0, p.stderr
    assert link.is_symlink() and target.is_file()
    first = target.read_text()
    assert json.loads(first.splitlines()[0])["index"] >= 0
    p = run([*argv, "--seed", "1", "--out", str(tmp_path / "b"), "--overwrite"], timeout=120)
    assert p.returncode == 0, p.stderr
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() != first
    assert not [n for n in os.listdir(target.parent) if n.startswith(".")]
