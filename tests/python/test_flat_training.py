"""``obs_mode="flat"`` through the learning pipeline: ``train.py`` trains on it (and on a
``t_len`` above the old fixed step limit), and the benchmark evaluates flat models, whether
trained on the flat mode or behind ``FlattenObservation``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

from hig_env import bench
from hig_env.errors import SyntheticDataWarning

pytest.importorskip("stable_baselines3")
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

REPO = Path(__file__).resolve().parents[2]
SIM3 = "HomotopicTracking-Sim3-v0"


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env.pop("HIG_ENV_DATA", None)
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


@pytest.mark.timeout(300)
@pytest.mark.parametrize("vec_env", ["native", "dummy"])
def test_train_flat_with_a_long_t_len_then_bench_the_model(tmp_path, vec_env):
    out = tmp_path / "ppo-flat"
    r = _run(
        [
            os.fspath(REPO / "baselines" / "train.py"),
            "--algo", "ppo",
            "--env", SIM3,
            "--timesteps", "600",
            "--n-envs", "2",
            "--vec-env", vec_env,
            "--hyperparams", "n_steps=300", "batch_size=100", "n_epochs=1",
            "--eval-freq", "100000",
            "--eval-episodes", "2",
            "--save-freq", "100000",
            "--env-kwargs", "obs_mode=flat", "t_len=150",
            "--out", os.fspath(out),
        ],
        tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    cfg = yaml.safe_load((out / "config.yml").read_text())
    assert cfg["hyperparams"]["policy"] == "MlpPolicy"
    assert cfg["env_kwargs"]["obs_mode"] == "flat" and cfg["env_kwargs"]["t_len"] == 150
    # Episodes of T = 150 end (149 steps) with the metrics in the monitor rows.
    monitor = (
        (out / "train.monitor.csv").read_text()
        if vec_env == "native"
        else "".join(p.read_text() for p in (out / "train").glob("*.csv"))
    )
    # Episode rows: neither the JSON comment line nor the header (returns may be negative).
    rows = [ln for ln in monitor.splitlines() if ln and ln[0] not in "#r"]
    assert rows and all(line.split(",")[1] == "149" for line in rows)
    assert "ade" in monitor.splitlines()[1]
    r = _run(
        [
            "-m", "hig_env", "bench",
            "--env", SIM3,
            "--model", os.fspath(out / "final_model.zip"),
            "--policies", "random",
            "--episodes", "2",
            "--no-plots", "--no-progress",
            "--out", os.fspath(tmp_path / "bench"),
        ],
        tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    # The model's row, named by its run folder; its long t_len is the bench's (from config.yml).
    summary = json.loads((tmp_path / "bench" / "summary.json").read_text())
    assert "ppo-flat/final_model-det" in [row["policy"] for row in summary["summary"]]
    assert summary["env_kwargs"]["t_len"] == 150


def test_a_model_trained_behind_flatten_observation_evaluates(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    def make_flat():
        return gym.wrappers.FlattenObservation(gym.make(SIM3, t_len=20))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        model = PPO("MlpPolicy", DummyVecEnv([make_flat]), n_steps=64, batch_size=64, seed=0)
    model.learn(total_timesteps=64)
    path = tmp_path / "flat.zip"
    model.save(path)
    result = bench.run_bench(
        SIM3,
        policies=["random"],
        episodes=2,
        model=path,
        env_kwargs={"t_len": 20},
        progress=False,
    )
    row = f"{tmp_path.name}/flat-det"
    assert list(result.records) == ["random", row]
    assert all(r.n_measurements >= 1 for r in result.records[row])
