"""The output folder of a run (``bench``, ``experiment``): checked before any work, the run's
identity in ``run.json``, and the journal of finished episodes.

* :func:`prepare_out_dir` refuses, at once, an ``--out`` that is not a folder (a file, a FIFO,
  a device), one that cannot be created or written, and a folder that already holds another
  run's files (unless ``overwrite``, which removes only the files a run writes, or ``resume``
  of the same run, whose ``run.json`` must match field for field).
* :class:`EpisodeJournal` appends one line per finished episode to ``episodes.csv`` and
  ``episodes.jsonl``: each line is built whole and handed to one ``write`` on a file opened
  for appending (so a killed run leaves only complete lines, and the kernel has every line a
  finished episode wrote); signals are held back while a line is written
  (:func:`hig_env.bench.stopping.held_signals`).
* :func:`read_journal` reads the JSON lines back (a last line without its newline, the trace
  of a kill in the middle of a write, is cut off), for ``--resume``.
"""

from __future__ import annotations

import csv
import io
import json
import os
import stat
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import FileAccessError
from .stopping import held_signals

__all__ = [
    "RUN_FILES",
    "EpisodeJournal",
    "OutputFolderError",
    "discard_if_unused",
    "prepare_out_dir",
    "read_journal",
    "replace_file",
]

#: The files a run writes into its folder (and the only ones ``overwrite`` removes).
RUN_FILES = (
    "run.json",
    "episodes.csv",
    "episodes.jsonl",
    "summary.json",
    "table.txt",
    "measurements.png",
    "de_t.png",
    "sensing_heatmap.png",
    "heatcube.png",
)


class OutputFolderError(FileAccessError):
    """An output folder that cannot be used: not a folder, not writable, or holding another
    run; the message names the folder and what to do."""


def _kind(mode: int) -> str:
    if stat.S_ISREG(mode):
        return "a regular file"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a folder"


def _stat(path: Path, what: str) -> os.stat_result | None:
    """``os.stat`` (through links) of ``path``, None when nothing is there; never opens it."""
    try:
        return os.stat(path)
    except FileNotFoundError:
        if os.path.islink(path):
            raise OutputFolderError(f"{what} {path} is a link to nothing") from None
        return None
    except OSError as e:
        raise OutputFolderError(f"{what} {path} cannot be used: {e.strerror}") from None


def _probe_writable(folder: Path, what: str) -> None:
    """Create and remove a file in ``folder`` (permissions, read-only mounts, ACLs)."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".write-test-")
        os.close(fd)
        os.unlink(name)
    except OSError as e:
        raise OutputFolderError(f"{what} {folder} is not writable: {e.strerror}") from None


def _check_target(path: Path, what: str) -> os.stat_result | None:
    st = _stat(path, what)
    if st is not None and not stat.S_ISDIR(st.st_mode):
        raise OutputFolderError(f"{what} {path} is {_kind(st.st_mode)}, not a folder")
    return st


def _create(path: Path, what: str) -> None:
    """Create ``path`` (and its missing parents) after checking the nearest existing one is a
    writable folder."""
    parent = path.absolute().parent
    while _stat(parent, what) is None:
        parent = parent.parent
    st = _stat(parent, what)
    assert st is not None
    if not stat.S_ISDIR(st.st_mode):
        raise OutputFolderError(f"{what} {path} cannot be created: {parent} is {_kind(st.st_mode)}")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputFolderError(f"{what} {path} cannot be created: {e.strerror}") from None


def _first_difference(old: Mapping[str, Any], new: Mapping[str, Any]) -> str | None:
    for key in sorted(set(old) | set(new)):
        if old.get(key) != new.get(key):
            return f"{key} {old.get(key)!r} there, {new.get(key)!r} now"
    return None


def prepare_out_dir(
    path: str | os.PathLike[str],
    run: Mapping[str, Any],
    *,
    resume: bool = False,
    overwrite: bool = False,
    what: str = "--out",
    resumable: bool = True,
) -> Path:
    """Check and set up the output folder of a run before any work; return it.

    ``run`` is the run's identity (JSON-able: the command and every argument that changes a
    record). A new or empty folder gets ``run.json``; ``resume`` needs the folder's
    ``run.json`` to equal ``run``; a folder with files and neither flag is refused;
    ``overwrite`` removes the files of :data:`RUN_FILES` first and refuses a folder holding
    any other file; ``resumable=False`` (a command without ``--resume``) leaves it out of the
    advice. Raises :class:`OutputFolderError` (one line, naming the folder).
    """
    if resume and overwrite:
        raise OutputFolderError("--resume and --overwrite exclude each other")
    out = Path(path)
    run = json.loads(json.dumps(run, default=str))  # what run.json will read back
    st = _check_target(out, what)
    if st is None:
        if resume:
            raise OutputFolderError(f"--resume: {what} {out} does not exist")
        _create(out, what)
    _probe_writable(out, what)
    manifest = out / "run.json"
    present = sorted(os.listdir(out))
    if resume:
        if "run.json" not in present:
            raise OutputFolderError(f"--resume: {what} {out} holds no run (no run.json)")
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError) as e:
            raise OutputFolderError(f"--resume: {manifest} cannot be read: {e}") from None
        diff = _first_difference(old, run) if isinstance(old, dict) else "not a run's record"
        if diff is not None:
            raise OutputFolderError(
                f"--resume: {what} {out} holds another run ({diff}); give its own arguments "
                "or another folder"
            )
        return out
    if present:
        if not overwrite:
            held = "another run" if "run.json" in present else f"{len(present)} files"
            advice = "pass --resume to continue it, " if resumable else "pass "
            raise OutputFolderError(
                f"{what} {out} already holds {held}: {advice}--overwrite to replace it, "
                "or another folder"
            )
        foreign = [n for n in present if n not in RUN_FILES]
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise OutputFolderError(
                f"--overwrite: {what} {out} holds files no run writes ({shown}); "
                "choose another folder"
            )
        for name in present:
            try:
                (out / name).unlink()
            except OSError as e:
                raise OutputFolderError(f"--overwrite: cannot remove {out / name}: {e}") from None
    replace_file(manifest, json.dumps(run, indent=2, sort_keys=True) + "\n")
    return out


def discard_if_unused(folder: Path) -> None:
    """Remove what :func:`prepare_out_dir` and an empty :class:`EpisodeJournal` put into
    ``folder`` (and the folder, if that leaves it empty) when no episode was written: a run
    that failed before its first episode leaves no trace."""
    try:
        present = set(os.listdir(folder))
    except OSError:
        return
    ours = {"run.json", "episodes.csv", "episodes.jsonl"}
    if not present <= ours:
        return
    jsonl = folder / "episodes.jsonl"
    if jsonl.exists() and jsonl.stat().st_size:
        return
    csv_path = folder / "episodes.csv"
    if csv_path.exists() and csv_path.read_text().count("\n") > 1:
        return
    for name in present:
        (folder / name).unlink(missing_ok=True)
    try:
        folder.rmdir()
    except OSError:
        pass


def replace_file(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file renamed over it (readers and a
    killed run see the old file or the new one, never part of one)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with held_signals():
        tmp.write_text(text)
        os.replace(tmp, path)


def _csv_line(fields: Sequence[str], row: Mapping[str, Any] | None) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n")
    if row is None:
        w.writeheader()
    else:
        w.writerow(row)
    return buf.getvalue()


def _append(fd: int, line: str) -> None:
    data = line.encode()
    while data:
        n = os.write(fd, data)
        data = data[n:]


def _complete_lines(path: Path) -> bytes:
    """The bytes of ``path`` up to its last newline; a trailing partial line is cut off the
    file too."""
    if not path.exists():
        return b""
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end != len(data):
        with open(path, "r+b") as f:
            f.truncate(end)
    return data[:end]


def read_journal(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The JSON objects of ``folder/episodes.jsonl``, one per complete line."""
    path = Path(folder) / "episodes.jsonl"
    out = []
    for k, line in enumerate(_complete_lines(path).splitlines(), 1):
        try:
            out.append(json.loads(line))
        except ValueError as e:
            raise OutputFolderError(f"{path}, line {k}: not a record ({e})") from None
    return out


class EpisodeJournal:
    """``episodes.csv`` (the CSV row of each finished episode, ``fields`` its columns) and
    ``episodes.jsonl`` (everything of it, one JSON object a line) in ``folder``, appended per
    episode. ``rows`` and ``lines`` are written first (a resumed run's, in order), replacing
    whatever the files held."""

    def __init__(
        self,
        folder: str | os.PathLike[str],
        fields: Sequence[str],
        rows: Iterable[Mapping[str, Any]] = (),
        lines: Iterable[Mapping[str, Any]] = (),
    ) -> None:
        self.folder = Path(folder)
        self.fields = list(fields)
        self.csv_path = self.folder / "episodes.csv"
        self.jsonl_path = self.folder / "episodes.jsonl"
        replace_file(
            self.csv_path,
            _csv_line(self.fields, None) + "".join(_csv_line(self.fields, r) for r in rows),
        )
        replace_file(self.jsonl_path, "".join(_json_line(obj) for obj in lines))
        flags = os.O_WRONLY | os.O_APPEND
        self._csv = os.open(self.csv_path, flags)
        self._jsonl = os.open(self.jsonl_path, flags)

    def append(self, row: Mapping[str, Any], obj: Mapping[str, Any]) -> None:
        """One finished episode: its JSON line, then its CSV row."""
        with held_signals():
            _append(self._jsonl, _json_line(obj))
            _append(self._csv, _csv_line(self.fields, row))

    def close(self) -> None:
        for fd in (self._csv, self._jsonl):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> EpisodeJournal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _json_line(obj: Mapping[str, Any]) -> str:
    return json.dumps(obj, default=str) + "\n"
