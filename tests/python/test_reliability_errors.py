"""Error classes: the hierarchy under HigEnvError, no panic across the binding, model files
and data files that are corrupt, truncated, of another version, missing or unreadable."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

import hig_env
from hig_env import _core
from hig_env.errors import (
    DataFormatError,
    DataNotFoundError,
    FileAccessError,
    HigEnvError,
    InternalError,
    InvalidActionError,
    InvalidArgumentError,
    ModelFileError,
    ResetNeededError,
    UnknownSceneError,
)

# Synthetic fallbacks warn (SyntheticDataWarning); these tests load synthetic data on purpose.
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

# -- the hierarchy ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("cls", "builtin"),
    [
        (InvalidArgumentError, ValueError),
        (UnknownSceneError, ValueError),
        (InvalidActionError, ValueError),
        (DataFormatError, ValueError),
        (ModelFileError, ValueError),
        (DataNotFoundError, FileNotFoundError),
        (FileAccessError, OSError),
        (ResetNeededError, RuntimeError),
        (InternalError, RuntimeError),
    ],
)
def test_every_error_is_a_higenverror_and_its_builtin(cls, builtin):
    assert issubclass(cls, HigEnvError) and issubclass(cls, builtin)
    assert cls.__name__ in hig_env.errors.__all__


# -- no panic crosses into Python ------------------------------------------------------------


def test_a_forced_panic_surfaces_as_internal_error():
    with pytest.raises(
        InternalError, match="internal error in hig_env core: forced internal error"
    ):
        _core._force_internal_error()
    # `except Exception` catches it (PyO3's PanicException derives from BaseException only).
    try:
        _core._force_internal_error()
    except Exception as e:  # noqa: BLE001
        assert isinstance(e, HigEnvError) and type(e).__name__ == "InternalError"
    # The guard leaves the module usable.
    assert _core.parse_word("(+1)") == [1]


# -- model files -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fitted_model() -> _core.HomotopicModel:
    rng = np.random.default_rng(0)
    scene = _core.Scene.builtin("sim3")
    xs = np.linspace(-9, 9, 4)
    trajs, labels = [], []
    for y in (-6.0, -1.0):
        for _ in range(4):
            tr = np.stack([xs, y + 0.1 * rng.standard_normal(4)], 1)
            trajs.append(tr)
            labels.append(scene.signature(tr))
    return _core.HomotopicModel.fit(np.array(trajs), labels, "sim3", n_components=1)


@pytest.fixture(scope="module")
def model_bytes(fitted_model, tmp_path_factory) -> bytes:
    p = tmp_path_factory.mktemp("model") / "m.model"
    fitted_model.save(str(p))
    return p.read_bytes()


def write(tmp_path: Path, data: bytes, name: str = "m.model") -> str:
    p = tmp_path / name
    p.write_bytes(data)
    return str(p)


def model_header(payload: bytes, version: int = 4) -> bytes:
    """The model-file header of ``payload``, its checksum from zlib's CRC-32 (an independent
    implementation of the core's checksum)."""
    return b"HIGMODEL" + struct.pack("<IQI", version, len(payload), zlib.crc32(payload))


def test_model_file_header_uses_the_standard_crc32(model_bytes):
    payload = model_bytes[24:]
    assert model_bytes[:24] == model_header(payload)


def test_model_file_roundtrip(fitted_model, model_bytes, tmp_path):
    """A saved and loaded model equals the original in every field it exposes, bit for bit,
    and predicts the same: log-likelihoods, word probabilities and a belief's update."""
    m, orig = _core.HomotopicModel.load(write(tmp_path, model_bytes)), fitted_model
    # One component per class, each with its tail part (the default ridge selection).
    assert m.t_len == 4 and m.total_components == 4 and m.shrinkage["tail_weight"] > 0
    fields = ("scene", "t_len", "classes", "total_components", "selection", "sensor", "shrinkage")
    for field in fields:
        assert getattr(m, field) == getattr(orig, field), field
    for field in (
        "component_class",
        "weights",
        "weights_in_class",
        "class_prior",
        "ridges",
        "means",
    ):
        np.testing.assert_array_equal(getattr(m, field), getattr(orig, field), err_msg=field)
    np.testing.assert_array_equal(m.covariances(), orig.covariances())
    xs = np.linspace(-9, 9, 4)
    trajs = np.stack([np.stack([xs, np.full(4, y)], 1) for y in (-6.0, -1.0, 3.0)])
    np.testing.assert_array_equal(m.log_likelihood(trajs), orig.log_likelihood(trajs))
    for word in [(), *orig.classes, (1, -1), (2,)]:
        assert m.word_probability(word) == orig.word_probability(word), word
    a, b = _core.Belief(m), _core.Belief(orig)
    for t, z in [(0, (-9.0, -6.0)), (1, None), (2, (3.0, -5.9))]:
        assert a.update((0.0, 0.0), t, z) == b.update((0.0, 0.0), t, z)
    np.testing.assert_array_equal(a.weights, b.weights)
    np.testing.assert_array_equal(a.posterior_means(), b.posterior_means())
    assert (m.weights != 0).any() and m.covariances().any()


def test_model_file_truncated(model_bytes, tmp_path):
    for cut in (len(model_bytes) - 1, 40, 20):
        path = write(tmp_path, model_bytes[:cut])
        with pytest.raises(ModelFileError, match=r"is truncated: .* header says|is truncated"):
            _core.HomotopicModel.load(path)
    with pytest.raises(ModelFileError, match=r"is truncated: 0 payload bytes, header says 24"):
        _core.HomotopicModel.load(write(tmp_path, b""))


def test_model_file_corrupt_checksum(model_bytes, tmp_path):
    b = bytearray(model_bytes)
    b[40] ^= 0xFF
    with pytest.raises(ModelFileError, match="is corrupt: checksum mismatch"):
        _core.HomotopicModel.load(write(tmp_path, bytes(b)))


def test_model_file_corrupt_payload_with_a_valid_checksum(tmp_path):
    payload = b"\xff" * 64
    head = model_header(payload)
    with pytest.raises(ModelFileError, match="is corrupt: cannot decode the payload"):
        _core.HomotopicModel.load(write(tmp_path, head + payload))


def test_model_file_trailing_bytes(model_bytes, tmp_path):
    with pytest.raises(ModelFileError, match="is corrupt: 3 bytes after the payload"):
        _core.HomotopicModel.load(write(tmp_path, model_bytes + b"abc"))


def test_model_file_wrong_version(model_bytes, tmp_path):
    b = model_bytes[:8] + struct.pack("<I", 7) + model_bytes[12:]
    with pytest.raises(ModelFileError, match="has format version 7; this build reads version 4"):
        _core.HomotopicModel.load(write(tmp_path, b))


def test_not_a_model_file(tmp_path):
    with pytest.raises(ModelFileError, match=r"is not a hig-env model file \(bad magic header\)"):
        _core.HomotopicModel.load(write(tmp_path, b"PK\x03\x04 a zip file"))


def test_model_file_missing_or_a_folder(tmp_path):
    with pytest.raises(DataNotFoundError, match="No such file"):
        _core.HomotopicModel.load(str(tmp_path / "absent.model"))
    with pytest.raises(FileAccessError, match=r"model file .* is a folder, not a regular file"):
        _core.HomotopicModel.load(str(tmp_path))
    m = _load_one()
    # Saving into a folder that does not exist yet creates it (as the caches do) and the file
    # loads back; saving over a folder is refused.
    deep = tmp_path / "no" / "such" / "dir" / "m.model"
    m.save(str(deep))
    assert repr(_core.HomotopicModel.load(str(deep))) == repr(m)
    (tmp_path / "sub").mkdir()
    with pytest.raises(FileAccessError, match="model file .*sub"):
        m.save(str(tmp_path / "sub"))


def _load_one() -> _core.HomotopicModel:
    rng = np.random.default_rng(1)
    xs = np.linspace(-9, 9, 3)
    trajs = np.array([np.stack([xs, -6 + 0.1 * rng.standard_normal(3)], 1) for _ in range(3)])
    scene = _core.Scene.builtin("sim3")
    return _core.HomotopicModel.fit(trajs, [scene.signature(t) for t in trajs], "sim3")


# -- data files ------------------------------------------------------------------------------

ATC_RAW = "1351040400.991,9551000,-22174,2548,1650,781,1.971,1.9\n"
ATC_1HZ = "1351040400.0,9551000,-22.174,2.548,0.781,1.971\n"
THOR = "0.0,30001,1.5,-2.0,1.1,0.5\n"


def load_atc(d: Path, scene: str = "atc") -> None:
    hig_env.datasets.load(scene, data_dir=d, t_len=10, cache=False)


@pytest.mark.parametrize(
    ("scene", "text", "line", "pattern"),
    [
        (
            "atc",
            ATC_RAW + "1351040401.0,9551000,-22100,2548,1650,781,1.9\n",
            2,
            r"line 2: 7 columns, expected 8 \(an ATC raw day CSV",
        ),
        (
            "atc",
            ATC_RAW + "1351040401.0,9551000,abc,2548,1650,781,1.9,1.9\n",
            2,
            r'line 2: column 3 \(x\): "abc" is not a finite number',
        ),
        (
            "atc",
            ATC_RAW + "1351040401.0,9551000,nan,2548,1650,781,1.9,1.9\n",
            2,
            r'line 2: column 3 \(x\): "nan" is not a finite number',
        ),
        (
            "atc",
            ATC_RAW + "1351040401.0,9551000,-22100,2548",
            2,
            r"line 2: truncated line \(4 of 8 fields\)",
        ),
        (
            "atc",
            ATC_1HZ + "1351040401.0,9551000,-22.1,inf,0.7,1.9\n",
            2,
            r'line 2: column 4 \(y\): "inf" is not a finite number',
        ),
        ("atc", ATC_1HZ + ATC_RAW, 2, r"line 2: 8 columns, expected 6 \(an ATC 1 Hz CSV"),
        ("thor", THOR + "0.4,30001,1.9,-1.8\n", 2, r"line 2: 4 columns, expected 6 \(a THÖR CSV"),
        (
            "thor",
            THOR + "0.4,30001,1.9,-1.8,1.1,x\n",
            2,
            r'line 2: column 6 \(motion angle\): "x" is not a finite number',
        ),
    ],
)
def test_malformed_data_files_name_the_file_and_line(tmp_path, scene, text, line, pattern):
    (tmp_path / "data.csv").write_text(text, encoding="utf-8")
    with pytest.raises(DataFormatError, match=pattern) as ei:
        load_atc(tmp_path, scene)
    assert ei.value.file == str(tmp_path / "data.csv")
    assert ei.value.line == line
    assert str(ei.value).startswith(f"{tmp_path / 'data.csv'}: line {line}:")


def test_binary_data_file_is_a_format_error(tmp_path):
    (tmp_path / "scenario.txt").write_bytes(b"-10 10\n\xff\xfe\x00\n")
    (tmp_path / "output.txt").write_text("1,2,3,4,\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"scenario.txt: line 2: .*binary data \(not UTF-8"):
        hig_env.datasets.load_implicit_crowds(tmp_path / "scenario.txt", tmp_path / "output.txt")
    # In a data folder, a binary file is an error naming the file and its line.
    (tmp_path / "data.csv").write_bytes(b"1351040400.0,9551000,\xff\xfe\x00,2.5,0.7,1.9\n")
    with pytest.raises(DataFormatError, match=r"data.csv: line 1: .*binary data"):
        load_atc(tmp_path)


def test_missing_data_folder_and_empty_folder(tmp_path):
    with pytest.raises(DataNotFoundError, match="no such file or folder"):
        load_atc(tmp_path / "absent")
    with pytest.raises(DataNotFoundError, match="no data for scene atc"):
        load_atc(tmp_path)


def test_data_that_leaves_no_class_is_a_clear_error(tmp_path):
    (tmp_path / "data.csv").write_text(ATC_RAW, encoding="utf-8")
    with pytest.raises(InvalidArgumentError, match="scene atc: no class has at least 8 training"):
        load_atc(tmp_path)


SCENARIO = "-10 10\n-10 10\n2\n0 -9 0 9 0 1.3 0.25\n1 9 1 -9 1 1.2 0.25\n1\n0 0 0 2 4\n"
OUTPUT = "-9.0,0.0,-8.7,0.1,-8.4,0.2,\n9.0,1.0,8.7,1.0,8.4,1.1,\n"


@pytest.mark.parametrize(
    ("scenario", "output", "cls", "pattern"),
    [
        (
            SCENARIO.replace("-10 10\n-10", "10 -10\n-10", 1),
            OUTPUT,
            DataFormatError,
            r"scenario.txt: line 1: xmax = .*the upper bound must exceed the lower bound 10",
        ),
        (
            SCENARIO.replace("\n1\n0 0 0 2 4", "\n3\n0 0 0 2 4"),
            OUTPUT,
            DataFormatError,
            r"scenario.txt: line 7: file ends early",
        ),
        (
            SCENARIO.replace("\n2\n", "\n-2\n"),
            OUTPUT,
            DataFormatError,
            r"scenario.txt: line 3: .*must be a non-negative whole number",
        ),
        (
            SCENARIO,
            "-9.0,0.0,-8.7,\n",
            DataFormatError,
            r"output.txt: line 1: coordinates = \"3 values\"",
        ),
        (SCENARIO, "-9.0,0.0,-8.7,0.1", DataFormatError, r"output.txt: line 1: truncated line"),
        (
            SCENARIO,
            OUTPUT + "1,2,3,4,\n",
            DataFormatError,
            r"output.txt: line 3: line count = \"3\": not a whole number of runs of the 2 agents",
        ),
        (SCENARIO, "", DataFormatError, r"output.txt: line 1: the file is empty"),
    ],
)
def test_malformed_implicit_crowds_files(tmp_path, scenario, output, cls, pattern):
    (tmp_path / "scenario.txt").write_text(scenario, encoding="utf-8")
    (tmp_path / "output.txt").write_text(output, encoding="utf-8")
    with pytest.raises(cls, match=pattern):
        hig_env.datasets.load_implicit_crowds(
            tmp_path / "scenario.txt", tmp_path / "output.txt", t_len=5
        )


def test_missing_implicit_crowds_files(tmp_path):
    (tmp_path / "scenario.txt").write_text(SCENARIO, encoding="utf-8")
    with pytest.raises(DataNotFoundError, match=r"output.txt: no such file or folder"):
        hig_env.datasets.load_implicit_crowds(tmp_path / "scenario.txt", tmp_path / "output.txt")
    with pytest.raises(DataNotFoundError, match=r"nope.txt: no such file or folder"):
        hig_env.datasets.load_implicit_crowds(tmp_path / "nope.txt", tmp_path / "output.txt")
    with pytest.raises(FileAccessError, match=r"cannot read: .* is a folder, not a regular file"):
        hig_env.datasets.load_implicit_crowds(tmp_path, tmp_path / "output.txt")
