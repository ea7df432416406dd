"""Real ATC data split by hour: the hourly CSV files of a day (``atc-<day>-<hour>_test.csv``
and, where present, ``atc-<day>-<hour>_train.csv``) linked into folders that
:func:`hig_env.run_experiment` and the envs read as ``data_dir`` and ``test_data_dir`` (train
on some hours, test on others; the files themselves are only read)."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from pathlib import Path

from .errors import DataNotFoundError

__all__ = ["hour_files", "hours_label", "link_folder", "parse_hours"]

_HOUR_FILE = re.compile(r"^atc-\d+-(\d+)_(?:test|train)\.csv$")


def hour_files(atc_dir: Path, hours: Iterable[int]) -> list[Path]:
    """The CSV files of ``atc_dir`` that belong to ``hours`` (an error names a missing hour)."""
    want = set(hours)
    found: dict[int, list[Path]] = {}
    for f in sorted(atc_dir.iterdir()):
        m = _HOUR_FILE.match(f.name)
        if m and int(m.group(1)) in want:
            found.setdefault(int(m.group(1)), []).append(f)
    missing = sorted(want - set(found))
    if missing:
        raise DataNotFoundError(f"{atc_dir}: no ATC file for hour(s) {missing}")
    return [f for h in sorted(found) for f in found[h]]


def link_folder(files: Sequence[Path], dest: Path) -> Path:
    """``dest`` (created) holding one symbolic link per file."""
    dest.mkdir(parents=True, exist_ok=False)
    for f in files:
        (dest / f.name).symlink_to(f.resolve())
    return dest


def parse_hours(text: str) -> list[int]:
    """``"9-12"`` or ``"9,11"`` as a list of hours."""
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def hours_label(h: Sequence[int]) -> str:
    """``"9-12"`` for a run of hours, else ``"9,11"``."""
    return (
        f"{min(h)}-{max(h)}"
        if list(h) == list(range(min(h), max(h) + 1))
        else ",".join(map(str, h))
    )
