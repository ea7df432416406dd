"""Every file of a data folder is read or named: a file that looks like data but fits no format
is a warning naming it and why (an error with ``strict=True``); a folder with no data file names
the files it found; the cleaning report counts what reading and cleaning did, and a repeated
row is dropped, not its track."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest

from hig_env import datasets
from hig_env.errors import DataFileWarning, DataFormatError, DataNotFoundError

HOUR = "online-mod_1hz_20121024/atc-1024-10_train.csv"


def load(folder: Path, **kw):
    return datasets.load("atc", data_dir=folder, cache=False, min_class_count=1, **kw)


@pytest.fixture(scope="module")
def hour(shared_data) -> list[str]:
    """The lines of one real ATC hour file (read at test time, never copied into the repo)."""
    return (shared_data / "atc" / HOUR).read_text().splitlines(keepends=True)


@pytest.fixture
def folder(tmp_path, hour) -> Path:
    d = tmp_path / "atc"
    d.mkdir()
    (d / "hour.csv").write_text("".join(hour))
    return tmp_path


def test_a_semicolon_copy_is_named_and_strict_refuses_it(folder, hour):
    base = load(folder)
    (folder / "atc" / "copy.csv").write_text("".join(hour).replace(",", ";"))
    with pytest.warns(DataFileWarning, match=r"copy\.csv not read: fields separated by ';'"):
        ds = load(folder)
    assert len(ds) == len(base)
    assert any(f.endswith("copy.csv") for f, _ in ds.unread_files)
    with pytest.raises(DataFormatError, match=r"copy\.csv: fields separated by ';'"):
        load(folder, strict=True)


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("time,id,x,y,v,angle\n", "a single line and no number"),
        ("foo\n", 'no number on it ("foo")'),
        ("foo\nbar\n", "no number on its first line"),
    ],
)
def test_a_file_that_fits_no_format_is_named(folder, content, needle):
    (folder / "atc" / "odd.csv").write_text(content)
    with pytest.warns(DataFileWarning, match=r"odd\.csv not read: .*" + _re(needle)):
        load(folder)
    with pytest.raises(DataFormatError, match=r"odd\.csv"):
        load(folder, strict=True)


def _re(text: str) -> str:
    import re

    return re.escape(text)


def test_notes_and_other_formats_are_named_without_a_warning(folder):
    (folder / "atc" / "NOTES.md").write_text("where the files come from\n")
    (folder / "atc" / "boundary.csv").write_text("x_m,y_m\n1,2\n3,4\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = load(folder, strict=True)
    reasons = dict((Path(f).name, r) for f, r in ds.unread_files)
    assert reasons["NOTES.md"] == "not a .csv, .txt or .tsv file"
    assert "Implicit-Crowds output" in reasons["boundary.csv"]


def test_no_data_names_every_file_it_looked_at(tmp_path):
    d = tmp_path / "atc"
    d.mkdir()
    (d / "only.csv").write_text("time,id,x,y,v,angle\n")
    with pytest.raises(DataNotFoundError) as e:
        load(tmp_path)
    msg = str(e.value)
    assert str(tmp_path) in msg and "only.csv (a single line and no number" in msg, msg


def test_cleaning_report_counts_a_repeated_row_and_a_resorted_track(folder, hour):
    base = load(folder)
    r0 = base.cleaning
    assert r0["tracks_read"] == r0["tracks_kept"] + sum(r0["tracks_dropped"].values())
    assert r0["tracks_kept"] >= len(base)
    # One row repeated exactly (its next line is another row of the same track) and one
    # track's two first rows swapped.
    k = next(
        i for i in range(1, len(hour) - 1) if hour[i].split(",")[1] == hour[i + 1].split(",")[1]
    )
    lines = hour[: k + 1] + [hour[k]] + hour[k + 1 :]
    pid = lines[0].split(",")[1]
    first_two = [i for i, line in enumerate(lines) if line.split(",")[1] == pid][:2]
    a, b = first_two
    lines[a], lines[b] = lines[b], lines[a]
    (folder / "atc" / "hour.csv").write_text("".join(lines))
    ds = load(folder)
    r = ds.cleaning
    assert r["duplicate_rows_dropped"] == r0["duplicate_rows_dropped"] + 1
    assert r["tracks_resorted"] == r0["tracks_resorted"] + 1
    # The repeated row's track is kept: the same tracks, the same trajectories.
    assert r["tracks_read"] == r0["tracks_read"]
    assert r["tracks_kept"] == r0["tracks_kept"]
    assert r["tracks_dropped"] == r0["tracks_dropped"]
    assert len(ds) == len(base)
    assert (ds.trajectories == base.trajectories).all()


def test_the_report_survives_the_cache(folder, tmp_path):
    cache = tmp_path / "cache"
    a = datasets.load("atc", data_dir=folder, cache=cache, min_class_count=1)
    b = datasets.load("atc", data_dir=folder, cache=cache, min_class_count=1)
    assert a.cleaning == b.cleaning and a.cleaning["tracks_read"] > 0
    shutil.rmtree(cache)
