"""hig_env.datasets against an independent NumPy re-implementation of the paper's ATC
cleaning and labelling, plus splits, errors and the cache."""

from __future__ import annotations

import glob
import math
import os
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from conftest import numpy_reduce, numpy_signature, skip_without_data

import hig_env
from hig_env import datasets
from hig_env.errors import DataFormatError, DataNotFoundError, InvalidArgumentError

# Synthetic fallbacks warn (SyntheticDataWarning); these tests load synthetic data on purpose.
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")


def _shared_data() -> Path | None:
    env = os.environ.get("HIG_ENV_SHARED_DATA")
    if env:
        return Path(env) if Path(env).is_dir() else None
    repo = Path(__file__).resolve().parents[2]
    for parent in repo.parents:
        cand = parent / "shared" / "data"
        if cand.is_dir():
            return cand
    return None


SHARED = _shared_data()


def _need(sub: str) -> Path:
    if SHARED is None or not (SHARED / sub).exists():
        skip_without_data(f"shared data {sub} not found (set HIG_ENV_SHARED_DATA)")
    return SHARED / sub


# ---------------------------------------------------------------------------------------------
# NumPy oracle: the ATC rules of the reference code (reclean_retrain.py), with this project's
# ray rule: ray k is vertical at x = rep_x from rep_y up; segment [a, b] crosses it when rep_x
# is in (min(a.x, b.x), max(a.x, b.x)] and the segment's height there is >= rep_y; rightward
# +k, leftward -k; free-group cancellation.


def np_signature(path: np.ndarray, reps: np.ndarray) -> tuple[int, ...]:
    rays = np.column_stack([reps, np.full(len(reps), np.inf)])
    return tuple(numpy_reduce(numpy_signature(path, rays)))


def np_boundary_distance(p: np.ndarray, poly: np.ndarray) -> float:
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    t = np.clip(((p - a) * d).sum(1) / (d * d).sum(1), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + t[:, None] * d - p, axis=1)))


def np_clean_atc(xy: np.ndarray, reps: np.ndarray, boundary: np.ndarray) -> np.ndarray | None:
    x, y = xy[:, 0], xy[:, 1]
    keep = ~np.any(np.abs(x[:, None] - reps[None, :, 0]) < 0.005, axis=1)  # rule 1
    x, y = x[keep], y[keep]
    big = np.flatnonzero(x > 13)  # rule 2
    if big.size:
        i0, i1 = big[0], big[-1]
        if i0 != 0 and x[i0 - 3] < x[i0]:
            x, y = x[:i0], y[:i0]
        else:
            x, y = x[i1:], y[i1:]
    m = (x > -38) & (y > -11) & (y < 15)  # rule 3
    x, y = x[m], y[m]
    if x.size < 10:  # rule 4
        return None
    s, t = np.linspace(0, 1, x.size), np.linspace(0, 1, 100)  # rule 5
    p = np.column_stack([np.interp(t, s, x), np.interp(t, s, y)])
    if not (
        np_boundary_distance(p[0], boundary) < 2.0 and np_boundary_distance(p[-1], boundary) < 2.0
    ):
        return None  # rule 6
    d = p[-1] - p[0]
    steps = np.diff(p, axis=0)
    if np.linalg.norm(d) <= 10 or np.linalg.norm(steps, axis=1).sum() <= 10:
        return None  # rules 7, 8
    if np.any(steps @ d <= 0):
        return None  # rule 9
    return p


def np_atc_counts(atc_dir: Path) -> Counter[tuple[int, ...]]:
    scene = hig_env.Scene.builtin("atc")
    reps = np.asarray(scene.representative_points)
    boundary = np.asarray(scene.boundary)
    counts: Counter[tuple[int, ...]] = Counter()
    files = sorted(glob.glob(str(atc_dir / "online-mod_1hz_20121024" / "*.csv")))
    assert len(files) == 8
    for f in files:
        a = np.loadtxt(f, delimiter=",")
        for pid in np.unique(a[:, 1]):
            rows = a[a[:, 1] == pid]
            rows = rows[np.argsort(rows[:, 0], kind="stable")]
            p = np_clean_atc(rows[:, 2:4], reps, boundary)
            if p is not None:
                counts[np_signature(p, reps)] += 1
    return counts


@pytest.fixture(scope="module")
def atc_oracle() -> Counter[tuple[int, ...]]:
    return np_atc_counts(_need("atc"))


def test_atc_counts_match_numpy(atc_oracle: Counter[tuple[int, ...]]) -> None:
    shared = _need("atc").parent
    # Every cleaned track, no selection: one class per label, same counts.
    ds = datasets.load(
        "atc",
        data_dir=shared,
        include_empty=True,
        min_class_count=1,
        max_train_per_class=None,
        max_test_per_class=None,
        test_fraction=0.0,
        cache=False,
    )
    assert ds.source == "real"
    assert ds.class_counts() == dict(sorted(atc_oracle.items()))
    assert sum(atc_oracle.values()) == len(ds) == 618
    # The label of each returned trajectory is its NumPy signature.
    reps = np.asarray(ds.scene.representative_points)
    for tr, lab in zip(ds.trajectories[::7], ds.labels[::7], strict=True):
        assert np_signature(tr, reps) == lab


def test_atc_default_selection(atc_oracle: Counter[tuple[int, ...]]) -> None:
    shared = _need("atc").parent
    train = datasets.load("atc", data_dir=shared, cache=False)
    test = datasets.load("atc", split="test", data_dir=shared, cache=False)
    n_tr = {c: math.floor(0.8 * n + 1e-9) for c, n in atc_oracle.items()}
    kept = sorted(c for c in atc_oracle if c != () and n_tr[c] >= 8)
    assert train.classes == kept == test.classes
    assert len(kept) >= 10
    assert all(atc_oracle[c] >= 10 for c in kept)
    assert train.class_counts() == {c: min(n_tr[c], 100) for c in kept}
    assert test.class_counts() == {c: min(atc_oracle[c] - n_tr[c], 20) for c in kept}
    assert train.trajectories.shape == (len(train), 100, 2)
    assert train.trajectories.dtype == np.float64
    assert train.class_index.shape == (len(train),)
    assert [train.classes[i] for i in train.class_index] == train.labels
    # Train and test are disjoint trajectories.
    tr_set = {t.tobytes() for t in train.trajectories}
    assert not any(t.tobytes() in tr_set for t in test.trajectories)


def test_seeds_reproduce_and_differ() -> None:
    shared = _need("atc").parent
    a = datasets.load("atc", data_dir=shared, seed=3, cache=False)
    b = datasets.load("atc", data_dir=shared, seed=3, cache=False)
    c = datasets.load("atc", data_dir=shared, seed=4, cache=False)
    np.testing.assert_array_equal(a.trajectories, b.trajectories)
    assert a.labels == b.labels
    assert a.class_counts() == c.class_counts()
    assert not np.array_equal(a.trajectories, c.trajectories)
    ta = datasets.load("atc", split="test", data_dir=shared, seed=3, cache=False)
    tc = datasets.load("atc", split="test", data_dir=shared, seed=4, cache=False)
    assert not np.array_equal(ta.trajectories, tc.trajectories)


def test_split_by_files() -> None:
    hours = _need("atc/online-mod_1hz_20121024")
    kw = dict(min_class_count=5, cache=False)
    train = datasets.load(
        "atc",
        data_dir=hours / "atc-1024-10_train.csv",
        test_data_dir=hours / "atc-1024-12_test.csv",
        **kw,
    )
    test = datasets.load(
        "atc",
        split="test",
        data_dir=hours / "atc-1024-10_train.csv",
        test_data_dir=hours / "atc-1024-12_test.csv",
        **kw,
    )
    assert train.classes == test.classes and len(train.classes) >= 3
    assert all(n >= 5 for n in train.class_counts().values())
    assert len(test) > 0


def test_thor_and_implicit_crowds_label() -> None:
    thor = _need("thor")
    ds = datasets.load(
        "thor", data_dir=thor, include_empty=True, min_class_count=1, test_fraction=0.0, cache=False
    )
    reps = np.asarray(ds.scene.representative_points)
    assert len(ds.classes) >= 5
    for tr, lab in zip(ds.trajectories, ds.labels, strict=True):
        assert np_signature(tr, reps) == lab
    # A Scene object works as well as its name; time-uniform resampling is another trajectory.
    by_time = datasets.load(
        hig_env.Scene.builtin("thor"),
        data_dir=thor,
        include_empty=True,
        min_class_count=1,
        test_fraction=0.0,
        resampling="time",
        cache=False,
    )
    assert len(by_time) == len(ds)
    np.testing.assert_allclose(by_time.trajectories[:, [0, -1]], ds.trajectories[:, [0, -1]])
    assert not np.allclose(by_time.trajectories, ds.trajectories)
    ic = _need("implicit-crowds/snapshot_650182e")
    two = datasets.load_implicit_crowds(ic / "twoObs.csv", ic / "twoObsOutput.csv")
    assert two.scene.n_obstacles == 2
    assert two.class_counts() == {(1, 2): 48}
    every = datasets.load_implicit_crowds(
        ic / "twoObs.csv",
        ic / "twoObsOutput.csv",
        include_empty=True,
        min_class_count=1,
        max_train_per_class=None,
        test_fraction=0.0,
    )
    assert len(every) == 1200
    reps = np.asarray(every.scene.representative_points)
    for tr, lab in zip(every.trajectories[::25], every.labels[::25], strict=True):
        assert np_signature(tr, reps) == lab


# ---------------------------------------------------------------------------------------------
# Errors


GOOD = "1351040400.991,9551000,-22.174,2.548,0.781,1.971\n"


@pytest.mark.parametrize(
    ("text", "line", "needle"),
    [
        (GOOD + "1351040401.9,9551000,-22.1", 2, "truncated"),
        (GOOD + "1351040401.9,9551000,abc,2.5,0.7,1.9\n", 2, 'column 3 (x): "abc"'),
        (GOOD + GOOD.replace(",1.971", "") + GOOD, 2, "5 columns, expected 6"),
        ("", 1, "empty"),
        ("0.02,32001,3.638,5.071,0.0,0.0\n", 1, "THÖR"),
    ],
)
def test_malformed_file_errors(tmp_path: Path, text: str, line: int, needle: str) -> None:
    f = tmp_path / "atc-bad.csv"
    f.write_text(text)
    with pytest.raises(DataFormatError) as ei:
        datasets.load("atc", data_dir=f, cache=False)
    msg = str(ei.value)
    assert str(f) in msg and f"line {line}" in msg and needle in msg, msg
    assert ei.value.file == str(f)
    assert ei.value.line == line


def test_not_found_and_bad_arguments(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(DataNotFoundError, match="no such file"):
        datasets.load("atc", data_dir=tmp_path / "missing", cache=False)
    with pytest.raises(DataNotFoundError, match="no data for scene atc"):
        datasets.load("atc", data_dir=tmp_path, cache=False)
    monkeypatch.delenv("HIG_ENV_DATA", raising=False)
    try:
        ds = datasets.load("sim3", cache=False)
    except DataNotFoundError as e:
        assert "HIG_ENV_DATA" in str(e)
    else:
        assert ds.source == "synthetic"
    for kw in [
        dict(split="val"),
        dict(seed=-1),
        dict(t_len=1),
        dict(resampling="x"),
        dict(min_class_count=0),
        dict(test_fraction=1.5),
        dict(seed="a"),
    ]:
        with pytest.raises(InvalidArgumentError):
            datasets.load("atc", data_dir=tmp_path, cache=False, **kw)
    with pytest.raises(hig_env.errors.UnknownSceneError):
        datasets.load("mars", cache=False)


def test_env_var_and_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    thor = _need("thor")
    monkeypatch.setenv("HIG_ENV_DATA", str(thor.parent))
    cache = tmp_path / "cache"
    a = datasets.load("thor", cache=cache)
    assert a.source == "real" and a.data_path == str(thor.parent)
    files = list((cache / "datasets").iterdir())
    assert len(files) == 1
    b = datasets.load("thor", cache=cache)
    np.testing.assert_array_equal(a.trajectories, b.trajectories)
    files[0].write_bytes(b"HIGENVDS\x01\x00\x00\x00 broken")
    # The file name carries the version: another version in its header is damage.
    with pytest.warns(hig_env.errors.CacheWarning, match="version field says 1"):
        c = datasets.load("thor", cache=cache)
    np.testing.assert_array_equal(a.trajectories, c.trajectories)
    assert a.labels == c.labels


def test_plot_dataset() -> None:
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ic = _need("implicit-crowds/snapshot_650182e")
    ds = datasets.load_implicit_crowds(
        ic / "twoObs.csv", ic / "twoObsOutput.csv", include_empty=True
    )
    fig, ax = plt.subplots()
    assert datasets.plot_dataset(ds, ax=ax) is ax
    colours = {tuple(line.get_color()) for line in ax.lines if line.get_alpha() == 0.5}
    assert len(colours) == len(ds.classes) == 2
    assert len(ax.get_legend().get_texts()) == 2
    plt.close(fig)


def test_synthetic_fallback_warns_like_the_env(monkeypatch: pytest.MonkeyPatch) -> None:
    import gymnasium as gym

    from hig_env.errors import SyntheticDataWarning

    monkeypatch.delenv("HIG_ENV_DATA", raising=False)
    with pytest.warns(SyntheticDataWarning) as got:
        ds = datasets.load("sim3", t_len=20)
    assert ds.source == "synthetic"
    assert len(got) == 1
    with pytest.warns(SyntheticDataWarning) as env_got:
        gym.make("HomotopicTracking-Sim3-v0", t_len=20).close()
    # One warning from the env (its own two loads stay quiet), with the same text.
    assert [str(w.message) for w in env_got] == [str(got[0].message)]
    assert got[0].filename == __file__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert datasets.load("sim3", t_len=20, warn=False).source == "synthetic"


def _implicit_output(rows: int) -> str:
    """Implicit-Crowds output: one line per agent, ``x0,y0,x1,y1,...``."""
    return "".join(
        "".join(f"{-10 + 20 * k / 29:.3f},{-8 + 0.5 * i:.3f}," for k in range(30)) + "\n"
        for i in range(rows)
    )


def test_a_folder_without_the_scenes_file_gets_one_message_naming_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import gymnasium as gym

    from hig_env.errors import SyntheticDataWarning

    # The output of another scenario: the right format, but not sim3's file.
    (tmp_path / "implicit-crowds").mkdir()
    (tmp_path / "implicit-crowds" / "twoObsOutput.csv").write_text(_implicit_output(4))
    reason = (
        "no threeObsExitsVarySizeOutput.csv (an Implicit-Crowds output file (x0,y0,x1,y1,...)) "
        f"under {tmp_path} (looked in {tmp_path}/implicit-crowds and in the folder itself); "
        f"not read: {tmp_path}/implicit-crowds/twoObsOutput.csv (another scenario's file "
        "(this scene reads threeObsExitsVarySizeOutput.csv))"
    )
    with pytest.raises(DataNotFoundError) as e:
        datasets.load("sim3", data_dir=tmp_path, cache=False)
    assert str(e.value) == f"no data for scene sim3: {reason}"
    monkeypatch.setenv("HIG_ENV_DATA", str(tmp_path))
    want = (
        f"hig_env: HIG_ENV_DATA = {tmp_path} holds no data for scene 'sim3': {reason}; "
        "using the built-in synthetic dataset"
    )
    with pytest.warns(SyntheticDataWarning) as got:
        assert datasets.load("sim3", t_len=20).source == "synthetic"
    assert [str(w.message) for w in got] == [want]
    with pytest.warns(SyntheticDataWarning) as got:
        gym.make("HomotopicTracking-Sim3-v0", t_len=20).close()
    assert [str(w.message) for w in got] == [want]
    monkeypatch.delenv("HIG_ENV_DATA")
    with pytest.warns(SyntheticDataWarning, match="no real data configured for scene 'sim3'"):
        datasets.load("sim3", t_len=20)


def test_no_scene_reads_eth_ucy_and_the_readme_does_not_say_so(tmp_path: Path) -> None:
    (tmp_path / "eth-ucy").mkdir()
    rows = "".join(
        f"{10 * f}\t{p}\t{0.3 * f:.2f}\t{p - 0.1 * f:.2f}\n" for f in range(20) for p in (1, 2)
    )
    (tmp_path / "eth-ucy" / "biwi_eth.txt").write_text(rows)
    for scene in ("atc", "thor", "sim3"):
        with pytest.raises(DataNotFoundError, match=f"no data for scene {scene}: no "):
            datasets.load(scene, data_dir=tmp_path, cache=False)
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert "ETH" not in readme and "UCY" not in readme
