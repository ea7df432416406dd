"""The output folder of a run (``bench``, ``experiment``): checked before any work, the run's
identity in ``run.json``, and the journal of finished episodes.

* :func:`claim_out_dir` refuses, at once, an ``--out`` that is not a folder (a file, a FIFO,
  a device), one that cannot be created or written, a folder another run is using (each run
  holds an exclusive lock on its folder for its whole life), and a folder that already holds
  another run's files (unless ``overwrite``, which first checks that every file a run writes
  can be replaced and then removes only those, or ``resume`` of the same run, whose
  ``run.json`` must match field for field). The :class:`RunFolder` it returns holds the lock;
  its :meth:`RunFolder.discard` removes only what the same run created.
* :class:`EpisodeJournal` appends one line per finished episode to ``episodes.csv`` and
  ``episodes.jsonl``: each line is built whole and handed to one ``write`` on a file opened
  for appending (so a killed run leaves only complete lines, and the kernel has every line a
  finished episode wrote); signals are held back while a line is written
  (:func:`hig_env.bench.stopping.held_signals`); a write that fails (a full disk) is cut off
  again, so no partial line stays, and raises an ``OSError`` naming the file.
* :func:`read_journal` reads the JSON lines back (a last line without its newline, the trace
  of a kill in the middle of a write, is cut off), for ``--resume``; a run file that is not a
  regular file (a FIFO) is refused before it is opened.
* Every other file is written through a temporary file renamed into place
  (:func:`replace_file`, which writes through a symbolic link); a failed write leaves no
  temporary file.
"""

from __future__ import annotations

import csv
import errno
import fcntl
import io
import json
import os
import re
import shutil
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
    "RunFolder",
    "claim_out_dir",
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

#: The lock file of a folder whose file system cannot lock the folder itself.
LOCK_FILE = ".hig-env.lock"

#: The temporary files and folders of a run (``.run.json.<pid>.tmp``, ``.summary-<pid>``,
#: ``.overwrite-<pid>``, ``.write-test-*``): what a run killed in the middle of a write
#: leaves; removed by the next run that claims the folder.
_LEFTOVER = re.compile(
    r"^\.(?:(?:"
    + "|".join(re.escape(n) for n in RUN_FILES)
    + r")\.\d+\.tmp|summary-\d+|overwrite-\d+|write-test-.*)$"
)

#: The largest ``run.json`` read back (a run's identity is a few kilobytes).
MAX_MANIFEST_BYTES = 1 << 20


class OutputFolderError(FileAccessError):
    """An output folder that cannot be used: not a folder, not writable, in use by another
    run, or holding another run; the message names the folder and what to do."""


def _kind(mode: int) -> str:
    if stat.S_ISREG(mode):
        return "a regular file"
    if stat.S_ISDIR(mode):
        return "a folder"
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


def _create(path: Path, what: str) -> bool:
    """Create ``path`` (and its missing parents) after checking the nearest existing one is a
    writable folder; True if this call created ``path`` itself (not another process)."""
    parent = path.absolute().parent
    while _stat(parent, what) is None:
        parent = parent.parent
    st = _stat(parent, what)
    assert st is not None
    if not stat.S_ISDIR(st.st_mode):
        raise OutputFolderError(f"{what} {path} cannot be created: {parent} is {_kind(st.st_mode)}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.mkdir()
    except FileExistsError:
        return False
    except OSError as e:
        raise OutputFolderError(f"{what} {path} cannot be created: {e.strerror}") from None
    return True


def _first_difference(old: Mapping[str, Any], new: Mapping[str, Any]) -> str | None:
    for key in sorted(set(old) | set(new)):
        if old.get(key) != new.get(key):
            return f"{key} {old.get(key)!r} there, {new.get(key)!r} now"
    return None


def _same_file(a: os.stat_result, b: os.stat_result) -> bool:
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _lock(out: Path, what: str) -> int:
    """An exclusive lock held on the folder ``out`` (its file descriptor; closing it releases
    the lock), or :class:`OutputFolderError` at once when another run holds it. The folder
    itself is locked (``flock`` of the folder), else, where the file system cannot lock a
    folder, the file :data:`LOCK_FILE` in it."""
    busy = (
        f"{what} {out} is in use by another run (it holds the folder's lock): wait for it to "
        "end, or choose another folder"
    )
    for _ in range(5):
        try:
            fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
        except OSError as e:
            raise OutputFolderError(f"{what} {out} cannot be opened: {e.strerror}") from None
        target, lock_path = out, None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputFolderError(busy) from None
        except OSError as e:
            os.close(fd)
            if e.errno not in (errno.EBADF, errno.EINVAL, errno.ENOLCK, errno.EOPNOTSUPP):
                raise OutputFolderError(f"{what} {out} cannot be locked: {e.strerror}") from None
            target = lock_path = out / LOCK_FILE
            try:
                fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e2:
                raise OutputFolderError(
                    f"{what} {out} cannot be locked: {lock_path}: {e2.strerror}"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise OutputFolderError(busy) from None
            except OSError as e2:
                os.close(fd)
                raise OutputFolderError(f"{what} {out} cannot be locked: {e2.strerror}") from None
        # The folder (or lock file) may have been removed or replaced by the run that held
        # it between our open and our lock: then the lock is on something no longer there.
        try:
            if _same_file(os.stat(target), os.fstat(fd)):
                return fd
        except OSError:
            pass
        os.close(fd)
        if lock_path is None and not out.is_dir():
            raise OutputFolderError(f"{what} {out} was removed by another run meanwhile")
    raise OutputFolderError(f"{what} {out} keeps being replaced by another process")


def _leftovers(names: Sequence[str]) -> list[str]:
    return [n for n in names if _LEFTOVER.match(n)]


def _remove_leftovers(out: Path, names: Sequence[str]) -> None:
    """Remove temporary files of earlier runs (safe: this run holds the folder's lock)."""
    for name in names:
        path = out / name
        try:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
        except OSError as e:
            raise OutputFolderError(f"cannot remove the leftover {path}: {e.strerror}") from None


def _regular(path: Path, what: str) -> os.stat_result | None:
    """``os.stat`` of a run file that must be a regular file (never opened before this
    check: a FIFO would block the reader); None if it does not exist."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    except OSError as e:
        raise OutputFolderError(f"{what}: {path} cannot be used: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise OutputFolderError(f"{what}: {path} is {_kind(st.st_mode)}, not a regular file")
    return st


def _clear_for_overwrite(out: Path, present: Sequence[str], what: str) -> None:
    """Remove the run files ``present`` in ``out``, after checking each can be: every one a
    regular file (or a link), every one moved aside first (``.overwrite-<pid>``); if any
    cannot be moved, those moved go back and nothing is removed."""
    for name in present:
        path = out / name
        try:
            st = os.lstat(path)
        except OSError as e:
            raise OutputFolderError(
                f"--overwrite: {path} cannot be used: {e.strerror}; nothing removed"
            ) from None
        if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
            raise OutputFolderError(
                f"--overwrite: {path} is {_kind(st.st_mode)}, not a file a run writes; nothing "
                "removed (choose another folder, or remove it)"
            )
    trash = out / f".overwrite-{os.getpid()}"
    try:
        trash.mkdir()
    except OSError as e:
        raise OutputFolderError(f"--overwrite: cannot create {trash}: {e.strerror}") from None
    moved: list[str] = []
    try:
        for name in present:
            os.rename(out / name, trash / name)
            moved.append(name)
    except OSError as e:
        for name in reversed(moved):
            try:
                os.rename(trash / name, out / name)
            except OSError:
                pass
        try:
            trash.rmdir()
        except OSError:
            pass
        raise OutputFolderError(
            f"--overwrite: {out / (present[len(moved)])} cannot be replaced: {e.strerror}; "
            "nothing removed"
        ) from None
    shutil.rmtree(trash, ignore_errors=True)


class RunFolder:
    """A run's claim on its output folder (:func:`claim_out_dir`): ``path``, the exclusive
    lock held until :meth:`release`, and what this run created there (``created_folder``:
    the folder itself; ``resumed``: the run files were an earlier part's)."""

    def __init__(self, path: Path, fd: int, created_folder: bool, resumed: bool) -> None:
        self.path = path
        self._fd: int | None = fd
        self.created_folder = created_folder
        self.resumed = resumed
        #: The records the folder held when it was claimed (an earlier part's, on resume).
        self.initial_records = 0
        #: Whether every run file in the folder is this run's (set once the folder held none
        #: of another run's: empty, or cleared by ``overwrite``).
        self.owns_run_files = False

    def records(self) -> int:
        """The complete lines of the folder's ``episodes.jsonl`` (0 when it is missing or
        not a regular file)."""
        path = self.path / "episodes.jsonl"
        try:
            if not stat.S_ISREG(os.stat(path).st_mode):
                return 0
            with open(path, "rb") as f:
                return sum(chunk.count(b"\n") for chunk in iter(lambda: f.read(1 << 20), b""))
        except OSError:
            return 0

    def discard(self) -> None:
        """Undo the claim of a run that wrote no record: remove the run files it created
        (``run.json`` and its empty journal; nothing of a resumed run) and its temporary
        files, and the folder if this run created it and it is empty."""
        if self.resumed or self.records():
            return
        try:
            names = os.listdir(self.path) if self.owns_run_files else []
        except OSError:
            return
        ours = {"run.json", "episodes.csv", "episodes.jsonl"}
        for name in names:
            if name in ours or _LEFTOVER.match(name) or name == LOCK_FILE:
                path = self.path / name
                try:
                    if path.is_dir() and not path.is_symlink():
                        shutil.rmtree(path, ignore_errors=True)
                    else:
                        path.unlink()
                except OSError:
                    pass
        if self.created_folder:
            try:
                self.path.rmdir()
            except OSError:
                pass

    def release(self) -> None:
        """Release the folder's lock (idempotent)."""
        if self._fd is not None:
            try:
                os.close(self._fd)
            except OSError:
                pass
            self._fd = None

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def claim_out_dir(
    path: str | os.PathLike[str],
    run: Mapping[str, Any],
    *,
    resume: bool = False,
    overwrite: bool = False,
    what: str = "--out",
    resumable: bool = True,
) -> RunFolder:
    """Check and set up the output folder of a run before any work, and lock it for the
    run's life (:class:`RunFolder`; :meth:`RunFolder.release` at the run's end).

    ``run`` is the run's identity (JSON-able: the command and every argument that changes a
    record). A new or empty folder gets ``run.json``; ``resume`` needs the folder's
    ``run.json`` to equal ``run`` (and its run files to be regular files); a folder with files
    and neither flag is refused; ``overwrite`` refuses a folder holding any file no run writes
    and one whose run files cannot all be replaced, and removes them only then;
    ``resumable=False`` (a command without ``--resume``) leaves it out of the advice. A folder
    another run holds is refused and left as it is. Temporary files that killed runs left are
    removed. Raises :class:`OutputFolderError` (one line, naming the folder or the file).
    """
    if resume and overwrite:
        raise OutputFolderError("--resume and --overwrite exclude each other")
    out = Path(path)
    run = json.loads(json.dumps(run, default=str))  # what run.json will read back
    st = _check_target(out, what)
    created = False
    if st is None:
        if resume:
            raise OutputFolderError(f"--resume: {what} {out} does not exist")
        created = _create(out, what)
    fd = _lock(out, what)
    folder = RunFolder(out, fd, created, resume)
    try:
        _setup(folder, run, resume=resume, overwrite=overwrite, what=what, resumable=resumable)
        if resume:
            folder.initial_records = folder.records()
    except BaseException:
        if not resume:
            folder.discard()
        folder.release()
        raise
    return folder


def _setup(
    folder: RunFolder,
    run: dict[str, Any],
    *,
    resume: bool,
    overwrite: bool,
    what: str,
    resumable: bool,
) -> None:
    out = folder.path
    _probe_writable(out, what)
    manifest = out / "run.json"
    try:
        names = sorted(os.listdir(out))
    except OSError as e:
        raise OutputFolderError(f"{what} {out} cannot be listed: {e.strerror}") from None
    leftovers = _leftovers(names)
    present = [n for n in names if n not in leftovers and n != LOCK_FILE]
    if resume:
        if "run.json" not in present:
            raise OutputFolderError(f"--resume: {what} {out} holds no run (no run.json)")
        for name in RUN_FILES:
            _regular(out / name, "--resume")
        st = _regular(manifest, "--resume")
        assert st is not None
        if st.st_size > MAX_MANIFEST_BYTES:
            raise OutputFolderError(
                f"--resume: {manifest} holds {st.st_size} bytes, not a run's record"
            )
        try:
            old = json.loads(manifest.read_bytes())
        except (OSError, ValueError, RecursionError) as e:
            raise OutputFolderError(f"--resume: {manifest} cannot be read: {e}") from None
        diff = _first_difference(old, run) if isinstance(old, dict) else "not a run's record"
        if diff is not None:
            raise OutputFolderError(
                f"--resume: {what} {out} holds another run ({diff}); give its own arguments "
                "or another folder"
            )
        _remove_leftovers(out, leftovers)
        return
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
        _clear_for_overwrite(out, present, what)
    _remove_leftovers(out, leftovers)
    folder.owns_run_files = True
    try:
        replace_file(manifest, json.dumps(run, indent=2, sort_keys=True) + "\n")
    except OSError as e:
        raise OutputFolderError(f"{what}: cannot write {manifest}: {e.strerror}") from None


def prepare_out_dir(
    path: str | os.PathLike[str],
    run: Mapping[str, Any],
    *,
    resume: bool = False,
    overwrite: bool = False,
    what: str = "--out",
    resumable: bool = True,
) -> Path:
    """:func:`claim_out_dir` without keeping the lock: check and set up the folder, return
    its path."""
    with claim_out_dir(
        path, run, resume=resume, overwrite=overwrite, what=what, resumable=resumable
    ) as folder:
        return folder.path


def discard_if_unused(folder: Path) -> None:
    """Remove what :func:`prepare_out_dir` and an empty :class:`EpisodeJournal` put into
    ``folder`` (and the folder, if that leaves it empty) when no episode was written; a folder
    another run holds (its lock) is left as it is."""
    try:
        fd = _lock(folder, "--out")
    except OutputFolderError:
        return
    claim = RunFolder(folder, fd, created_folder=True, resumed=False)
    claim.owns_run_files = True
    try:
        try:
            names = set(os.listdir(folder))
        except OSError:
            return
        ours = {"run.json", "episodes.csv", "episodes.jsonl", LOCK_FILE}
        if not names - set(_leftovers(sorted(names))) <= ours:
            return
        for name in ("episodes.csv", "episodes.jsonl"):
            path = folder / name
            try:
                st = os.lstat(path)
            except OSError:
                continue
            if not stat.S_ISREG(st.st_mode):
                return
            if name == "episodes.csv" and st.st_size > 0:
                with open(path, "rb") as f:
                    if f.read(1 << 16).count(b"\n") > 1:
                        return
        claim.discard()
    finally:
        claim.release()


def _write(fd: int, data: bytes) -> int:
    """One ``os.write`` (every run file's bytes go through here)."""
    return os.write(fd, data)


def _write_all(fd: int, data: bytes, path: Path) -> None:
    """Write all of ``data``; an ``OSError`` names ``path``."""
    try:
        while data:
            n = _write(fd, data)
            data = data[n:]
    except OSError as e:
        raise OSError(e.errno, e.strerror or str(e), str(path)) from None


def replace_file(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file renamed over it (readers and a
    killed run see the old file or the new one, never part of one). A link is written
    through (its target replaced, the link kept). A failed write removes the temporary file
    and raises an ``OSError`` naming ``path``."""
    path = Path(path)
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with held_signals():
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError as e:
            raise OSError(e.errno, e.strerror, str(path)) from None
        try:
            try:
                _write_all(fd, text.encode(), path)
            finally:
                os.close(fd)
            try:
                os.replace(tmp, path)
            except OSError as e:
                raise OSError(e.errno, e.strerror, str(path)) from None
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise


def _csv_line(fields: Sequence[str], row: Mapping[str, Any] | None) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n")
    if row is None:
        w.writeheader()
    else:
        w.writerow(row)
    return buf.getvalue()


def _complete_lines(path: Path) -> bytes:
    """The bytes of ``path`` up to its last newline; a trailing partial line is cut off the
    file too. A path that is not a regular file is an :class:`OutputFolderError` (checked
    before opening it)."""
    if _regular(path, "--resume") is None:
        return b""
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end != len(data):
        with open(path, "r+b") as f:
            f.truncate(end)
    return data[:end]


def read_journal(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The JSON objects of ``folder/episodes.jsonl``, one per complete line (a line that is
    not a JSON object is an :class:`OutputFolderError` naming the file and the line)."""
    path = Path(folder) / "episodes.jsonl"
    out = []
    for k, line in enumerate(_complete_lines(path).splitlines(), 1):
        try:
            obj = json.loads(line)
        except (ValueError, RecursionError) as e:
            raise OutputFolderError(f"{path}, line {k}: not a record ({e})") from None
        if not isinstance(obj, dict):
            raise OutputFolderError(
                f"{path}, line {k}: not a record (a JSON {type(obj).__name__}, not an object)"
            )
        out.append(obj)
    return out


class EpisodeJournal:
    """``episodes.csv`` (the CSV row of each finished episode, ``fields`` its columns) and
    ``episodes.jsonl`` (everything of it, one JSON object a line) in ``folder``, appended per
    episode. ``rows`` and ``lines`` are written first (a resumed run's, in order), replacing
    whatever the files held. A failed append leaves both files as they were before it; an
    append after the folder was removed or replaced raises an ``OSError`` naming it."""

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
        self._fds: list[int] = []
        self._folder_stat = os.stat(self.folder)
        replace_file(
            self.csv_path,
            _csv_line(self.fields, None) + "".join(_csv_line(self.fields, r) for r in rows),
        )
        replace_file(self.jsonl_path, "".join(_json_line(obj) for obj in lines))
        flags = os.O_WRONLY | os.O_APPEND
        for path in (self.jsonl_path, self.csv_path):
            try:
                self._fds.append(os.open(path, flags))
            except OSError as e:
                self.close()
                raise OSError(e.errno, e.strerror, str(path)) from None

    def _check_folder(self) -> None:
        try:
            same = _same_file(os.stat(self.folder), self._folder_stat)
        except OSError:
            same = False
        if not same:
            raise OSError(
                errno.ENOENT,
                "the run's folder was removed or replaced during the run",
                str(self.folder),
            )

    def append(self, row: Mapping[str, Any], obj: Mapping[str, Any]) -> None:
        """One finished episode: its JSON line, then its CSV row."""
        self.append_many([row], [obj])

    def append_many(
        self, rows: Sequence[Mapping[str, Any]], objs: Sequence[Mapping[str, Any]]
    ) -> None:
        """Several lines at once (one write per file): all of them or none."""
        jsonl = "".join(_json_line(o) for o in objs).encode()
        csv_text = "".join(_csv_line(self.fields, r) for r in rows).encode()
        self._check_folder()
        with held_signals():
            sizes = [os.fstat(fd).st_size for fd in self._fds]
            try:
                _write_all(self._fds[0], jsonl, self.jsonl_path)
                _write_all(self._fds[1], csv_text, self.csv_path)
            except OSError:
                for fd, size in zip(self._fds, sizes, strict=True):
                    try:
                        os.ftruncate(fd, size)
                    except OSError:
                        pass
                raise

    def close(self) -> None:
        for fd in self._fds:
            try:
                os.close(fd)
            except OSError:
                pass
        self._fds = []

    def __enter__(self) -> EpisodeJournal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _json_line(obj: Mapping[str, Any]) -> str:
    return json.dumps(obj, default=str) + "\n"
