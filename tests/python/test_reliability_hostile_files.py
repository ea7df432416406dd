"""A property test of the readers of user files with hostile bytes: a bench journal
(``episodes.jsonl``), a model's ``.npz`` weights, its ``config.yml`` and a data file each
either read or refused with one of the project's errors (:class:`hig_env.errors.HigEnvError`),
never another exception, a hang or a crash. Bytes are random, or a valid file with bytes
flipped, cut, repeated or inserted. 2,400 examples in all."""

from __future__ import annotations

import io
import json
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hig_env import _core
from hig_env.bench.learned import model_config
from hig_env.bench.recording import finished_records
from hig_env.errors import HigEnvError
from hig_env.mlp import MLPWeights, load_weights


def examples(n: int) -> settings:
    """``n`` examples, no deadline (a file system is slow at times), no saved examples."""
    return settings(
        max_examples=n, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
    )


def _valid_npz() -> bytes:
    rng = np.random.default_rng(0)
    w = MLPWeights(
        [
            (rng.normal(size=(4, 3)), rng.normal(size=4)),
            (rng.normal(size=(18, 4)), rng.normal(size=18)),
        ],
        {"activation": "tanh"},
    )
    buf = io.BytesIO()
    arrays = {
        f"{n}{k}": a.astype(np.float32)
        for k, layer in enumerate(w.layers)
        for n, a in zip("wb", layer, strict=True)
    }
    np.savez(buf, meta=np.array(json.dumps({"activation": "tanh", "format": 1})), **arrays)
    return buf.getvalue()


VALID_NPZ = _valid_npz()
VALID_CONFIG = (
    b"env_id: HomotopicTracking-Sim3-v0\nenv_kwargs:\n  t_len: 12\n  obs_mode: dict\n"
    b"  gain_map: false\nalgo: ppo\nseed: 3\n"
)
VALID_JOURNAL = (
    json.dumps({"policy": "random", "episode": 0, "seed": 0, "trajectory": 0}).encode() + b"\n"
)
VALID_DATA = (
    b"1351040400.991,9551000,-22.174,2.548,0.781,1.971\n"
    b"1351040401.991,9551000,-22.074,2.548,0.781,1.971\n"
    b"1351040402.991,9551000,-21.974,2.548,0.781,1.971\n"
)


@st.composite
def hostile(draw: st.DrawFn, valid: bytes) -> bytes:
    """Random bytes, or ``valid`` damaged: bytes flipped, cut at a point, a slice repeated,
    random bytes inserted."""
    kind = draw(st.sampled_from(["random", "flip", "cut", "repeat", "insert"]))
    if kind == "random":
        return draw(st.binary(max_size=512))
    data = bytearray(valid)
    if kind == "flip":
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(data) - 1))
            data[i] ^= draw(st.integers(1, 255))
    elif kind == "cut":
        data = data[: draw(st.integers(0, len(data)))]
    elif kind == "repeat":
        i = draw(st.integers(0, len(data) - 1))
        j = draw(st.integers(i, min(len(data), i + 64)))
        data[i:i] = data[i:j] * draw(st.integers(1, 50))
    else:
        i = draw(st.integers(0, len(data)))
        data[i:i] = draw(st.binary(min_size=1, max_size=64))
    return bytes(data)


@pytest.fixture(scope="module")
def folder():
    d = Path(tempfile.mkdtemp(prefix="hig-hostile-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


def _read_or_refuse(read, *args) -> None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a DataFileWarning for a file not read is fine
            read(*args)
    except HigEnvError as e:
        assert "\n" not in str(e).strip(), str(e)


@examples(800)
@given(data=hostile(VALID_NPZ))
def test_weights_reader(folder, data):
    p = folder / "w.npz"
    p.write_bytes(data)
    _read_or_refuse(load_weights, p)


@examples(600)
@given(data=hostile(VALID_CONFIG))
def test_model_config_reader(folder, data):
    (folder / "config.yml").write_bytes(data)
    _read_or_refuse(model_config, folder / "w.npz")


@examples(500)
@given(data=hostile(VALID_JOURNAL))
def test_journal_reader(folder, data):
    (folder / "episodes.jsonl").write_bytes(data)
    _read_or_refuse(finished_records, folder)


@examples(500)
@given(data=hostile(VALID_DATA))
def test_data_file_reader(folder, data):
    d = folder / "data"
    d.mkdir(exist_ok=True)
    (d / "atc-hour.csv").write_bytes(data)
    _read_or_refuse(lambda: _core.load_dataset("atc", data_dir=d, cache=False))
