"""PPO fine-tuning of an imitation policy (hig_env.finetune): the initial actor is the imitation
network, a tiny run writes a policy the NumPy player loads and plays, seeded runs reproduce."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import hig_env  # noqa: F401 - registers the env ids
from hig_env.errors import InvalidArgumentError, SyntheticDataWarning
from hig_env.mlp import MLPPolicy, MLPWeights, load_weights, packaged_policies, save_weights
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


def _rows(logs):
    return [{k: v for k, v in vars(x).items() if k != "seconds"} for x in logs]


def test_tiny_finetune_writes_a_playable_policy_and_reproduces(tmp_path):
    init = _imitation()
    kept, last, logs = finetune(init, _tiny(seed=5), log=lambda _: None)
    assert [x.update for x in logs] == [0, 1, 2]
    # The critic's warm-up plays at least one episode's length (100 steps) in every env.
    assert logs[-1].env_steps == 3 * 100 + 192 == kept.meta["env_steps"]
    assert kept.meta["env_id"] == init.meta["env_id"]
    assert kept.meta["env_kwargs"] == init.meta["env_kwargs"]
    assert kept.meta.get("observation") == init.meta.get("observation")
    assert kept.meta["finetune"]["seed"] == 5
    best = max(logs, key=lambda x: x.val_return)
    assert kept.meta["update"] == min(x.update for x in logs if x.val_return == best.val_return)
    path = save_weights(tmp_path / "policy.npz", kept)
    loaded = load_weights(path)
    assert loaded.meta["update"] == kept.meta["update"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = gym.make(loaded.meta["env_id"], split="test", **loaded.meta["env_kwargs"])
    total, info = run_episode(env.unwrapped, MLPPolicy(env.unwrapped, loaded), seed=1)
    assert np.isfinite(total) and "success" in info
    # The updates moved the network; the same seed gives the same one, another seed another.
    assert any(
        not np.array_equal(a, c) for (a, _), (c, _) in zip(last.layers, init.layers, strict=True)
    )
    _, last_again, logs_again = finetune(init, _tiny(seed=5), log=lambda _: None)
    assert _rows(logs_again) == _rows(logs)
    for (a, b), (c, d) in zip(last_again.layers, last.layers, strict=True):
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, d)
    _, other, _ = finetune(init, _tiny(seed=6, timesteps=96), log=lambda _: None)
    assert any(
        not np.array_equal(a, c) for (a, _), (c, _) in zip(other.layers, last.layers, strict=True)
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
