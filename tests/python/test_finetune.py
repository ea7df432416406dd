"""PPO fine-tuning of an imitation policy (hig_env.finetune): the initial actor is the imitation
network, a tiny run writes a policy the NumPy player loads and plays, seeded runs reproduce."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hig_env  # noqa: F401 - registers the env ids
from hig_env.errors import InvalidArgumentError, SyntheticDataWarning
from hig_env.mlp import MLPPolicy, MLPWeights, load_weights, packaged_policies
from hig_env.policies import run_episode

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from hig_env.finetune import (  # noqa: E402 - needs torch
    FinetuneConfig,
    actor_from_weights,
    finetune,
    weights_from_actor,
)

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")
REPO = Path(__file__).resolve().parents[2]


def _imitation() -> MLPWeights:
    return load_weights(packaged_policies()["dagger-atc"])


def _tiny(seed: int = 0, **kw) -> FinetuneConfig:
    settings = {
        "timesteps": 192,
        "n_envs": 3,
        "n_steps": 32,
        "epochs": 2,
        "batch_size": 64,
        "value_warmup_steps": 96,
        "value_epochs": 2,
        "val_episodes": 1,
        "eval_every": 1,
        "workers": 1,
        "learning_rate": 1e-3,
        "seed": seed,
    }
    return FinetuneConfig(**{**settings, **kw})


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_initial_actor_gives_the_numpy_logits(activation):
    rng = np.random.default_rng(3)
    sizes = [(16, 11), (16, 16), (18, 16)]
    layers = [(rng.normal(size=s), rng.normal(size=s[0])) for s in sizes]
    w = MLPWeights(layers, {"activation": activation})
    actor = actor_from_weights(w)
    x = rng.normal(size=(40, 11))
    got = actor(torch.from_numpy(x)).detach().numpy()
    np.testing.assert_allclose(got, w.logits(x), rtol=0, atol=1e-12)
    back = weights_from_actor(actor, {})
    assert back.activation == activation
    for (a, b), (c, d) in zip(back.layers, w.layers, strict=True):
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, d)


def test_initial_actor_acts_as_the_imitation_policy_in_the_env():
    from hig_env.sb3 import HigVecEnv

    w = _imitation()
    kw = {k: v for k, v in w.meta["env_kwargs"].items() if k != "obs_mode"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        venv = HigVecEnv(4, env_id=w.meta["env_id"], split="train", obs_mode="flat", **kw)
    venv.seed(11)
    obs = venv.reset()
    actor = actor_from_weights(w)
    for _ in range(30):
        mask = np.asarray(venv.env_method("action_masks"), dtype=bool)
        z = actor(torch.from_numpy(np.asarray(obs, np.float64))).detach().numpy()
        np.testing.assert_allclose(z, w.logits(obs), rtol=0, atol=1e-10)
        greedy = [w.greedy(o, m) for o, m in zip(obs, mask, strict=True)]
        np.testing.assert_array_equal(np.where(mask, z, -np.inf).argmax(axis=1), greedy)
        obs, _, _, _ = venv.step(np.asarray(greedy))
    venv.close()


def test_tiny_finetune_writes_a_playable_policy_and_reproduces(tmp_path):
    init = _imitation()
    init_path = packaged_policies()["dagger-atc"]
    cfg = _tiny(seed=5)
    overrides = [
        f"{k}={v}" for k, v in vars(cfg).items() if k not in ("seed", "env_kwargs", "timesteps")
    ]
    out = tmp_path / "run"
    args = ["--algo", "dagger-ppo", "--seed", "5", "--init", str(init_path), "--out", str(out)]
    args += ["--hyperparams", f"timesteps={cfg.timesteps}", *overrides]
    res = subprocess.run(
        [sys.executable, str(REPO / "baselines" / "train.py"), *args],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert "kept update" in res.stdout
    summary = json.loads((out / "updates.json").read_text())
    # The critic's warm-up plays at least one episode's length (100 steps) in every env.
    assert summary["env_steps"] == 3 * 100 + 192
    assert [u["update"] for u in summary["updates"]] == [0, 1, 2]
    kept, last = load_weights(out / "policy.npz"), load_weights(out / "last.npz")
    assert kept.meta["env_id"] == init.meta["env_id"]
    assert kept.meta["env_kwargs"] == init.meta["env_kwargs"]
    assert kept.meta.get("observation") == init.meta.get("observation")
    assert kept.meta["finetune"]["seed"] == 5 and kept.meta["init_file"] == str(init_path)
    best = max(u["val_return"] for u in summary["updates"])
    first_best = min(u["update"] for u in summary["updates"] if u["val_return"] == best)
    assert kept.meta["update"] == summary["kept_update"] == first_best
    assert last.meta["update"] == 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = gym.make(kept.meta["env_id"], split="test", **kept.meta["env_kwargs"])
    total, info = run_episode(env.unwrapped, MLPPolicy(env.unwrapped, kept), seed=1)
    assert np.isfinite(total) and "success" in info
    # The updates moved the network; the same seed gives the same one, another seed another.
    assert any(
        not np.array_equal(a, c.astype(np.float32))
        for (a, _), (c, _) in zip(last.layers, init.layers, strict=True)
    )
    _, again, logs = finetune(init, cfg, log=lambda _: None)
    assert [x.val_return for x in logs] == [u["val_return"] for u in summary["updates"]]
    for (a, b), (c, d) in zip(last.layers, again.layers, strict=True):
        np.testing.assert_array_equal(a, c.astype(np.float32))
        np.testing.assert_array_equal(b, d.astype(np.float32))
    _, other, _ = finetune(init, _tiny(seed=6, timesteps=96), log=lambda _: None)
    assert any(
        not np.array_equal(a, c) for (a, _), (c, _) in zip(other.layers, again.layers, strict=True)
    )


def test_bad_settings_are_named():
    with pytest.raises(InvalidArgumentError, match="n_envs"):
        _tiny(n_envs=0).check()
    with pytest.raises(InvalidArgumentError, match="kl_anneal"):
        _tiny(kl_anneal=1.5).check()
    with pytest.raises(InvalidArgumentError, match="learning_rate"):
        _tiny(learning_rate="0.1").check()
    w = MLPWeights([(np.zeros((18, 4)), np.zeros(18))], {"activation": "tanh"})
    with pytest.raises(InvalidArgumentError, match="env_id"):
        finetune(w, _tiny(), log=lambda _: None)
