"""The on-disk cache: one folder variable, checked files, damaged files rebuilt with a warning
naming them (datasets, synthetic tracks, models)."""

from __future__ import annotations

import struct
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest

from hig_env import _core, datasets, synthetic
from hig_env.errors import CacheWarning, InvalidArgumentError, SyntheticDataWarning

# Synthetic fallbacks warn (SyntheticDataWarning); these tests load synthetic data on purpose.
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

HEADER = 24  # magic 8 | version 4 | payload length 8 | CRC-32 4


def _only_file(folder: Path) -> Path:
    files = [p for p in folder.iterdir() if p.suffix == ".bin"]
    assert len(files) == 1, files
    return files[0]


def _load(cache: Path) -> datasets.Dataset:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return datasets.load("sim3", t_len=20, cache=cache)


def _same(a: datasets.Dataset, b: datasets.Dataset) -> None:
    np.testing.assert_array_equal(a.trajectories, b.trajectories)
    np.testing.assert_array_equal(a.class_index, b.class_index)


def test_dataset_cache_bit_flips_and_nan_are_rebuilt_with_one_warning(tmp_path):
    want = _load(tmp_path)
    path = _only_file(tmp_path / "datasets")
    good = path.read_bytes()
    # The header is the documented one, with zlib's CRC-32 of the payload.
    magic, version, length, crc = struct.unpack("<8sIQI", good[:HEADER])
    assert magic == b"HIGENVDS" and length == len(good) - HEADER
    assert crc == zlib.crc32(good[HEADER:])
    rng = np.random.default_rng(3)
    for _ in range(12):
        bad = bytearray(good)
        i = int(rng.integers(12, len(bad)))  # past magic and version
        bad[i] ^= 1 << int(rng.integers(8))
        path.write_bytes(bytes(bad))
        with pytest.warns(CacheWarning) as rec:
            got = _load(tmp_path)
        msgs = [str(w.message) for w in rec if issubclass(w.category, CacheWarning)]
        assert len(msgs) == 1 and str(path) in msgs[0], msgs
        _same(got, want)
        assert path.read_bytes() == good
    # A NaN in place of the first point, with a valid checksum: caught by the data check.
    payload = bytearray(good[HEADER:])
    key_len = struct.unpack("<Q", payload[:8])[0]
    x0 = struct.pack("<d", float(want.trajectories[0, 0, 0]))
    at = payload.index(x0, 8 + key_len)
    payload[at : at + 8] = struct.pack("<d", float("nan"))
    head = struct.pack("<8sIQI", magic, version, len(payload), zlib.crc32(bytes(payload)))
    path.write_bytes(head + bytes(payload))
    with pytest.warns(CacheWarning, match="not finite") as rec:
        got = _load(tmp_path)
    assert str(path) in str(rec[0].message)
    _same(got, want)
    assert np.isfinite(got.trajectories).all()


def test_synthetic_cache_damage_warns_naming_the_file(tmp_path, monkeypatch):
    monkeypatch.setenv("HIG_ENV_CACHE_DIR", str(tmp_path))
    a = synthetic.generate("sim3", seed=1, n_walkers=30)
    path = Path(synthetic.cache_path("sim3", seed=1, n_walkers=30))
    b = bytearray(path.read_bytes())
    b[-5] ^= 0x40
    path.write_bytes(bytes(b))
    with pytest.warns(CacheWarning, match="checksum") as rec:
        again = synthetic.generate("sim3", seed=1, n_walkers=30)
    assert str(path) in str(rec[0].message)
    assert [t.id for t in again] == [t.id for t in a]
    assert all(np.array_equal(x.points, y.points) for x, y in zip(a, again, strict=True))
    # The damaged file was replaced: a valid one now.
    assert synthetic.cache_status("sim3", seed=1, n_walkers=30) == "valid"


def test_model_cache_damage_warns_and_refits(tmp_path):
    from hig_env.experiment import fit_model

    train = _load(tmp_path / "data")
    m = fit_model(train, cache=tmp_path)
    path = _only_file(tmp_path / "models")
    b = bytearray(path.read_bytes())
    b[len(b) // 2] ^= 0x01
    path.write_bytes(bytes(b))
    with pytest.warns(CacheWarning, match="checksum") as rec:
        m2 = fit_model(train, cache=tmp_path)
    assert str(path) in str(rec[0].message)
    np.testing.assert_array_equal(m.means, m2.means)


def test_the_removed_cache_variable_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("HIG_ENV_CACHE", str(tmp_path))
    with pytest.raises(InvalidArgumentError, match="HIG_ENV_CACHE_DIR"):
        synthetic.generate("sim3", seed=1, n_walkers=30)
    with pytest.raises(InvalidArgumentError, match="HIG_ENV_CACHE_DIR"):
        datasets.load("sim3", t_len=20)


def test_core_checksum_matches_zlib(tmp_path):
    p = tmp_path / "m.model"
    train = _load(tmp_path / "data")
    _core.HomotopicModel.fit(train.trajectories, train.labels, "sim3").save(str(p))
    b = p.read_bytes()
    assert struct.unpack("<I", b[20:24])[0] == zlib.crc32(b[HEADER:])
