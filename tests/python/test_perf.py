"""The fast paths of the Python adapters give what the straightforward code gives: the SB3
info split, the batched metrics, and the Rust core's batched throughput bookkeeping."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hig_env  # noqa: F401  (registers the ids)
from hig_env.envs import _build
from hig_env.errors import SyntheticDataWarning
from hig_env.sb3 import HigVecEnv

T = 8  # episodes end often


def vec_env(n: int) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make_vec(
            "HomotopicTracking-Sim3-v0",
            num_envs=n,
            vectorization_mode="vector_entry_point",
            t_len=T,
        )


def info_at(infos: dict[str, Any], i: int) -> dict[str, Any]:
    """Oracle: the per-env dict, one key at a time."""
    out: dict[str, Any] = {}
    for k, v in infos.items():
        if k.startswith("_"):
            continue
        mask = infos.get(f"_{k}")
        if mask is not None and not mask[i]:
            continue
        x = v[i]
        out[k] = x.item() if isinstance(x, np.generic) else x
    return out


def test_sb3_info_split_matches_per_env_oracle():
    n = 5
    vec = vec_env(n)
    _, infos = vec.reset(seed=3)
    rng = np.random.default_rng(1)
    seen_metrics = 0
    for _ in range(3 * T):
        split = HigVecEnv._split_infos(infos, n)
        assert len(split) == n
        for i in range(n):
            want = info_at(infos, i)
            assert split[i].keys() == want.keys()
            for k, v in want.items():
                if isinstance(v, np.ndarray):  # the action mask row
                    assert np.array_equal(split[i][k], v), k
                else:
                    assert split[i][k] == v, k
            assert [type(v) for v in split[i].values()] == [type(want[k]) for k in split[i]]
        seen_metrics += sum("ade" in d for d in split)
        _, _, _, _, infos = vec.step(rng.integers(0, 18, size=n))
    assert seen_metrics > 0
    vec.close()


def test_batched_metrics_equal_per_env_metrics():
    n = 4
    vec = vec_env(n)
    vec.reset(seed=0)
    rng = np.random.default_rng(2)
    for _ in range(T - 1):
        vec.step(rng.integers(0, 18, size=n))
    mask = np.array([True, False, True, True])
    ade, kld, success, n_det = vec.core.metrics_batch(mask)
    for i in range(n):
        if mask[i]:
            m = vec.core.metrics(i)
            assert ade[i] == m["ade"] and kld[i] == m["weight_kld"]
            assert bool(success[i]) == m["success"] and int(n_det[i]) == m["n_detections"]
        else:
            assert ade[i] == 0.0 and kld[i] == 0.0 and not success[i] and n_det[i] == 0
    with pytest.raises(hig_env.errors.InvalidArgumentError):
        vec.core.metrics_batch(np.ones(n + 1, dtype=bool))
    vec.close()


def test_prepared_ground_truth_gives_the_same_metrics():
    def episode(prepare: bool) -> dict[str, Any]:
        _build._MEMO.clear()  # a fresh EnvModel (fresh ground-truth caches) each time
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntheticDataWarning)
            env = gym.make("HomotopicTracking-Sim3-v0", t_len=T)
        model = env.unwrapped.model
        if prepare:
            model.prepare_ground_truth()
        env.reset(seed=4)
        rng = np.random.default_rng(4)
        while True:
            *_, term, _, info = env.step(int(rng.integers(18)))
            if term:
                env.close()
                return info

    a, b = episode(True), episode(False)
    assert a["ade"] == b["ade"] and a["weight_kld"] == b["weight_kld"]
