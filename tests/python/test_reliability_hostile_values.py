"""Hostile values and hostile files: a value of any construction shown in a bounded message, a
damaged model file or config one line of the project's errors, copies of data files read once,
names in messages that are the caller's, an overflowing cost refused, envs that pickle."""

from __future__ import annotations

import io
import json
import os
import pickle
import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hig_env
from hig_env import params, synthetic
from hig_env.bench.learned import learned_factory, model_config
from hig_env.envs.vector import HomotopicTrackingVectorEnv
from hig_env.errors import (
    FileAccessError,
    HigEnvError,
    InvalidArgumentError,
    ModelFileError,
    short_repr,
)
from hig_env.mlp import MLPWeights, load_weights, save_weights

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

SIM3 = "HomotopicTracking-Sim3-v0"
REPO = Path(__file__).resolve().parents[2]


def shared_list_bomb() -> list:
    """A few kilobytes of shared references whose repr is 9**9 * 5 characters (2 GB)."""
    a: list = ["x"] * 9
    for _ in range(8):
        a = [a] * 9
    return a


# -- bounded messages ----------------------------------------------------------------------


def test_short_repr_is_bounded_however_the_value_is_built():
    class Loud:
        def __repr__(self) -> str:
            return "y" * 10_000

    class Broken:
        def __repr__(self) -> str:
            raise RuntimeError("no repr")

    looped: list = []
    looped.append(looped)
    cases = [
        shared_list_bomb(),
        looped,
        {"k": shared_list_bomb(), "j": {1: {2: {3: {4: 5}}}}},
        "z" * 10**6,
        b"b" * 10**6,
        10**5000,  # beyond int's default str() limit
        Loud(),
        np.zeros((1000, 1000)),
        frozenset(range(100)),
        tuple(range(100)),
    ]
    for v in cases:
        t = time.perf_counter()
        text = short_repr(v)
        assert len(text) <= 80 and time.perf_counter() - t < 0.1, (type(v), text)
    assert short_repr(Broken()) == "<Broken>"
    assert short_repr([1, "a", None]) == "[1, 'a', None]"
    assert short_repr({"a": (1,)}) == "{'a': (1,)}"
    assert short_repr({1, 2}) == "{1, 2}"


def _reset_env() -> gym.Env:
    env = gym.make(SIM3, t_len=12)
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(
    "call",
    [
        lambda v: gym.make(SIM3, t_len=v),  # the parameter table's check
        lambda v: hig_env._core.Belief(v),  # a constructor's argument conversion
        lambda v: hig_env.format_word(v),  # a function's argument conversion
        lambda v: params.check("measurement_cost", v),
        lambda v: synthetic.generate("sim3", cache=v),
        lambda v: hig_env.run_experiment("sim3", episodes=1, compare=v),
        lambda v: hig_env.run_experiment("sim3", episodes=v),
        lambda v: _reset_env().step(v),  # an action (refused before NumPy builds it)
        lambda v: HomotopicTrackingVectorEnv(num_envs=v),
        lambda v: HomotopicTrackingVectorEnv(num_envs=1, max_episode_steps=v),
    ],
)
def test_a_value_of_shared_references_is_shown_in_a_bounded_message(call):
    bomb = shared_list_bomb()
    t = time.perf_counter()
    with pytest.raises(InvalidArgumentError) as e:
        call(bomb)
    assert len(str(e.value)) < 400, str(e.value)[:500]
    assert time.perf_counter() - t < 5


# -- model files ---------------------------------------------------------------------------


def _weights(n_in: int = 4, n_out: int = 18, **meta) -> MLPWeights:
    rng = np.random.default_rng(0)
    layers = [
        (rng.normal(size=(8, n_in)), rng.normal(size=8)),
        (rng.normal(size=(n_out, 8)), rng.normal(size=n_out)),
    ]
    return MLPWeights(layers, {"activation": "tanh", **meta})


def _npz(arrays: dict) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _one_line_model_error(path, cls=ModelFileError) -> str:
    with pytest.raises(cls) as e:
        load_weights(path)
    msg = str(e.value)
    assert "\n" not in msg and len(msg) < 400 and os.fspath(path) in msg, msg
    return msg


def test_damaged_weights_files_are_one_line_model_file_errors(tmp_path):
    good = save_weights(tmp_path / "good.npz", _weights()).read_bytes()
    meta = json.dumps({"activation": "tanh", "format": 1})
    w = _weights().layers
    cases = {
        "empty": (b"", "empty"),
        "truncated": (good[: len(good) // 2], "not an MLP weights file"),
        "text": (b"hello", "not a .npz"),
        "meta-list": (
            _npz({"meta": np.array("[1, 2]"), "w0": w[0][0], "b0": w[0][1]}),
            "JSON object",
        ),
        "meta-deep": (_npz({"meta": np.array("[" * 200_000 + "]" * 200_000)}), "nested too deeply"),
        "meta-not-json": (_npz({"meta": np.array("{nope")}), "not an MLP weights file"),
        "meta-array": (_npz({"meta": np.arange(3)}), "'meta' must be one string"),
        "no-meta": (_npz({"w0": w[0][0]}), "no 'meta'"),
        "strings": (
            _npz({"meta": np.array(meta), "w0": np.array(["a"]), "b0": np.array(["b"])}),
            "not numbers",
        ),
        "no-bias": (_npz({"meta": np.array(meta), "w0": w[0][0]}), "lacks"),
        "shapes": (_npz({"meta": np.array(meta), "w0": w[0][0], "b0": np.zeros(3)}), "do not fit"),
        "format": (_npz({"meta": np.array('{"format": 7}')}), "has format 7"),
    }
    for name, (data, needle) in cases.items():
        p = tmp_path / f"{name}.npz"
        p.write_bytes(data)
        assert needle in _one_line_model_error(p), name
    # Every single flipped bit of a real file: loaded (the bit was in padding or a weight) or
    # a ModelFileError, never another exception.
    flipped = tmp_path / "flipped.npz"
    for i in range(0, len(good), 97):
        b = bytearray(good)
        b[i] ^= 0x10
        flipped.write_bytes(bytes(b))
        try:
            load_weights(flipped)
        except ModelFileError:
            pass


def test_a_folder_or_fifo_as_model_is_named_as_such(tmp_path):
    folder = tmp_path / "m.npz"
    folder.mkdir()
    fifo = tmp_path / "f.npz"
    os.mkfifo(fifo)
    for p, kind in ((folder, "a folder"), (fifo, "a FIFO")):
        for load in (load_weights, learned_factory):
            with pytest.raises(FileAccessError, match=kind):
                load(p)
    with pytest.raises(InvalidArgumentError, match="does not exist"):
        load_weights(tmp_path / "missing.npz")


def test_save_weights_never_replaces_and_leaves_no_partial_file(tmp_path):
    p = save_weights(tmp_path / "w.npz", _weights())
    with pytest.raises(InvalidArgumentError, match="exists"):
        save_weights(p, _weights())
    with pytest.raises(InvalidArgumentError, match="not plain JSON"):
        save_weights(tmp_path / "v.npz", _weights(seed=object()))
    assert sorted(x.name for x in tmp_path.iterdir()) == ["w.npz"]


CONFIGS = {
    "alias-bomb": (
        "a: &a [x, x, x, x, x, x, x, x, x]\n"
        + "".join(
            f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n"
            for p, c in zip("abcdefgh", "bcdefghi", strict=True)
        )
        + "env_kwargs: {t_len: *i}\n",
        "more than",
    ),
    "deep": ("env_kwargs: " + "[" * 100_000 + "]" * 100_000 + "\n", "nested"),
    "yaml": ("env_kwargs: {t_len: [1, 2\n", "not valid YAML at line"),
    "binary": (b"\xff\xfe\x00env_id: x\n", "not UTF-8"),
    "list": ("- 1\n- 2\n", "expected a mapping"),
    "kwargs-list": ("env_kwargs: [1, 2]\n", "env_kwargs must be a mapping"),
    "self-alias": ("env_kwargs: &a {t_len: *a}\n", "nested deeper"),
}


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_a_bad_model_config_is_one_line_model_file_error(tmp_path, name):
    text, needle = CONFIGS[name]
    model = save_weights(tmp_path / "policy.npz", _weights())
    cfg = tmp_path / "config.yml"
    cfg.write_bytes(text if isinstance(text, bytes) else text.encode())
    t = time.perf_counter()
    with pytest.raises(ModelFileError) as e:
        model_config(model)
    msg = str(e.value)
    assert needle in msg and "config.yml" in msg and "\n" not in msg and len(msg) < 400, msg
    assert time.perf_counter() - t < 5


def test_a_config_that_is_a_folder_is_named(tmp_path):
    model = save_weights(tmp_path / "policy.npz", _weights())
    (tmp_path / "config.yml").mkdir()
    with pytest.raises(FileAccessError, match="is a folder"):
        model_config(model)


@pytest.mark.parametrize(
    ("case", "needle"),
    [
        ("damaged", "not an MLP weights file"),
        ("fifo", "is a FIFO (named pipe), not a regular file"),
        ("folder", "is a folder, not a regular file"),
    ],
)
def test_bench_with_a_bad_model_says_one_line(tmp_path, case, needle):
    model = tmp_path / "policy.npz"
    if case == "damaged":
        model.write_bytes(save_weights(tmp_path / "g.npz", _weights()).read_bytes()[:100])
    elif case == "fifo":
        os.mkfifo(model)
    else:
        model.mkdir()
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "hig_env",
            "bench",
            "--model",
            str(model),
            "--episodes",
            "1",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 2 and len(lines) == 1 and needle in lines[0], r.stderr
    assert not (tmp_path / "out").exists()


# -- names in messages, overflowing values -------------------------------------------------


def test_messages_name_the_callers_argument():
    with pytest.raises(InvalidArgumentError, match="^cache must be True or False, got 'no'"):
        synthetic.generate("sim3", cache="no")
    with pytest.raises(InvalidArgumentError, match="compare must be a list .* got 'exact'"):
        hig_env.run_experiment("sim3", episodes=1, compare="exact")
    with pytest.raises(InvalidArgumentError, match="measurement_cost .*got 1e\\+308"):
        params.check("measurement_cost", 1e308)
    with pytest.raises(InvalidArgumentError, match="measurement_cost"):
        gym.make(SIM3, measurement_cost=1e308)
    assert params.check("measurement_cost", 1e12) == 1e12
    with pytest.raises(InvalidArgumentError, match="eval_measurement_cost"):
        params.check("eval_measurement_cost", 1e13)


def test_an_overflowing_seed_plan_is_refused_before_any_episode():
    from hig_env.bench.episodes import episode_plan

    top = 2**64 - 1
    assert episode_plan(1, 4, seed=top)[-1][1] == top
    with pytest.raises(
        InvalidArgumentError, match="last episode's seed would be 2\\*\\*64|18446744073709551616"
    ):
        episode_plan(2, 4, seed=top)
    assert episode_plan(10, 4, seed=top - 9)[-1][1] == top


# -- envs that pickle ----------------------------------------------------------------------


def _vector_actions(env, rng):
    return np.array([rng.integers(18) for _ in range(env.num_envs)], dtype=np.int64)


def test_the_vector_env_pickles_after_a_reset_and_refuses_mid_run():
    """Before its first step after a full reset the vector env pickles and the copy steps on
    exactly as the original; after a step it refuses with the project's error (replaying
    every step would grow without bound over a training run)."""
    env = HomotopicTrackingVectorEnv(num_envs=3, max_episode_steps=6, scene="sim3", t_len=12)
    fresh = pickle.loads(pickle.dumps(env))
    assert fresh.num_envs == 3
    env.reset(seed=5)
    copy = pickle.loads(pickle.dumps(env))
    rng = np.random.default_rng(1)
    for _ in range(8):  # past the first autoreset
        a = _vector_actions(env, rng)
        o1, r1, te1, tr1, _ = env.step(a)
        o2, r2, te2, tr2, _ = copy.step(a)
        for k in o1:
            np.testing.assert_array_equal(o1[k], o2[k])
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(te1 | tr1, te2 | tr2)
    with pytest.raises(InvalidArgumentError, match="pickles only before its first step"):
        pickle.dumps(env)
    env.reset(seed=6)
    assert pickle.loads(pickle.dumps(env)).num_envs == 3


def test_the_multi_env_pickles_mid_episode_and_steps_on_identically():
    from hig_env import multi

    env = multi.parallel_env("sim3", n_robots=2, n_targets=2, t_len=10)
    pickle.loads(pickle.dumps(env))  # before a reset
    env.reset(seed=3)
    rng = np.random.default_rng(2)
    for _ in range(3):
        env.step({a: int(rng.integers(18)) for a in env.agents})
    copy = pickle.loads(pickle.dumps(env))
    assert copy.agents == env.agents
    while env.agents:
        acts = {a: int(rng.integers(18)) for a in env.agents}
        o1, r1, *_ = env.step(acts)
        o2, r2, *_ = copy.step(acts)
        assert r1 == r2
        for a in o1:
            for k in o1[a]:
                np.testing.assert_array_equal(o1[a][k], o2[a][k])
    assert copy.agents == []


# -- the allocator's reserve ---------------------------------------------------------------


@pytest.mark.parametrize("limit_kb", [1_000_000, 1_150_000])
def test_the_package_loads_and_plays_under_a_1_gb_address_limit(limit_kb):
    # With mimalloc's default 1 GiB arena a limit of 1.1-1.2 GB failed: the arena fitted, then
    # nothing else did (a lower limit worked, the arena being refused outright).
    code = (
        "import gymnasium as gym, hig_env, warnings\n"
        "warnings.simplefilter('ignore')\n"
        f"env = gym.make({SIM3!r}, t_len=12)\n"
        "env.reset(seed=0)\n"
        "for _ in range(11):\n"
        "    env.step(env.action_space.sample())\n"
        "print('ok')\n"
    )
    r = subprocess.run(
        ["bash", "-c", f'ulimit -v {limit_kb}; exec "{sys.executable}" -c "$0"', code],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]


def test_the_error_classes_are_the_projects():
    for cls in (ModelFileError, FileAccessError, InvalidArgumentError):
        assert issubclass(cls, HigEnvError)


# -- the learned policy's twin env ---------------------------------------------------------


@pytest.mark.parametrize("obs_mode", ["dict", "flat"])
def test_a_policy_playing_through_its_twin_env_raises_no_checker_warning(obs_mode):
    """The evaluated env is Gymnasium's (with its passive checker) and the policy reads its
    twin's observation, the env's own being left unwritten: every warning an error."""
    from hig_env.mlp import MLPPolicy, packaged_policies
    from hig_env.policies import run_episode

    weights = load_weights(packaged_policies()["dagger-sim3"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", hig_env.errors.SyntheticDataWarning)
        env = gym.make(SIM3, split="test", reward_mode="homotopic", obs_mode=obs_mode)
        policy = MLPPolicy(env, weights)
        assert policy.own.observer is not None and not policy.reads_observation
        for ep in range(2):
            run_episode(env, policy, seed=ep, options={"trajectory": ep})


# -- one CacheWarning per cause per run ----------------------------------------------------


def test_a_cache_cause_is_warned_about_once_per_run_workers_included(tmp_path, monkeypatch):
    """A file as the cache folder: the synthetic tracks, both datasets and the model each
    meet it, in this process and in a worker process it starts; one warning in all."""
    from hig_env.errors import CacheWarning

    f = tmp_path / "not-a-folder"
    f.write_text("mine")
    monkeypatch.setenv("HIG_ENV_CACHE_DIR", str(f))
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        gym.make(SIM3, t_len=12, seed_dataset=11)
        gym.make(SIM3, t_len=12, seed_dataset=11, split="test")
    msgs = [str(w.message) for w in rec if issubclass(w.category, CacheWarning)]
    assert len(msgs) == 1 and str(f) in msgs[0] and "is not a folder" in msgs[0], msgs
    code = (
        "import warnings, gymnasium as gym, hig_env\n"
        "warnings.simplefilter('always')\n"
        f"gym.make({SIM3!r}, t_len=12, seed_dataset=12)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "CacheWarning" not in r.stderr, r.stderr
    assert f.read_text() == "mine"


# -- data files: copies, tabs, byte-order marks --------------------------------------------

HOUR = "atc/online-mod_1hz_20121024/atc-1024-11_test.csv"


def _load_atc(folder, **kw):
    from hig_env import datasets

    return datasets.load("atc", data_dir=folder, cache=False, min_class_count=2, **kw)


def test_an_exact_copy_of_an_hour_file_is_read_once_with_a_warning(shared_data, tmp_path):
    from hig_env.errors import DataFileWarning

    src = shared_data / HOUR
    one, two = tmp_path / "one" / "atc", tmp_path / "two" / "atc"
    one.mkdir(parents=True)
    two.mkdir(parents=True)
    shutil.copyfile(src, one / src.name)
    shutil.copyfile(src, two / src.name)
    shutil.copyfile(src, two / f"zz-copy-of-{src.name}")
    alone = _load_atc(one)
    with pytest.warns(DataFileWarning, match="the same content as .*read once") as rec:
        copied = _load_atc(two)
    assert len([w for w in rec if issubclass(w.category, DataFileWarning)]) == 1
    np.testing.assert_array_equal(alone.trajectories, copied.trajectories)
    # A test folder holding a copy of the training file beside a test file: the copy is not
    # a test file (its tracks would be training tracks among the test ones).
    other = shared_data / HOUR.replace("-11_", "-12_")
    three, four = tmp_path / "three", tmp_path / "four"
    three.mkdir()
    four.mkdir()
    shutil.copyfile(other, three / other.name)
    shutil.copyfile(other, four / other.name)
    shutil.copyfile(src, four / src.name)
    want = _load_atc(one / src.name, split="test", test_data_dir=three)
    with pytest.warns(DataFileWarning, match="the same content as .*one/atc"):
        test = _load_atc(one / src.name, split="test", test_data_dir=four)
    np.testing.assert_array_equal(test.trajectories, want.trajectories)


def test_tab_separated_and_bom_prefixed_hour_files_read_as_the_original(shared_data, tmp_path):
    src = (shared_data / HOUR).read_text()
    want = None
    for name, text in (
        ("commas", src),
        ("tabs", src.replace(",", "\t")),
        ("bom", "\ufeff" + src),
        ("bom-tabs", "\ufeff" + src.replace(",", "\t")),
    ):
        d = tmp_path / name / "atc"
        d.mkdir(parents=True)
        (d / "hour.csv").write_text(text, encoding="utf-8")
        got = _load_atc(d).trajectories
        if want is None:
            want = got
        np.testing.assert_array_equal(got, want, err_msg=name)


def test_an_overflowing_reg_covar_is_named_as_given():
    from hig_env import datasets
    from hig_env.experiment import fit_model

    train = datasets.load("sim3", warn=False)
    with pytest.raises(InvalidArgumentError, match=r"reg_covar = 1e308: too large") as e:
        fit_model(train, reg_covar=1e308, cache=False)
    assert "inf" not in str(e.value)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--seed", str(2**64 - 1), "--episodes", "3"], "the last episode's seed would be"),
        (["--measurement-cost", "1e308"], "measurement_cost must be a finite number in [0, "),
    ],
)
def test_bench_refuses_an_overflowing_seed_or_cost_before_any_work(tmp_path, args, needle):
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "hig_env", "bench", *args, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 2 and len(lines) == 1 and needle in lines[0], r.stderr
    assert not out.exists()
