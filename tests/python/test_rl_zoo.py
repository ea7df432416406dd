"""rl-zoo3 trains and replays the env as it documents for third-party envs:
``python -m rl_zoo3.train --algo ppo --env HomotopicTracking-Sim3-v0 --gym-packages hig_env
-conf baselines/configs/ppo.yml``, then ``python -m rl_zoo3.enjoy`` on the result."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rl_zoo3", reason="rl-zoo3 is not installed (pip install '.[test]')")

REPO = Path(__file__).resolve().parents[2]
ENV_ID = "HomotopicTracking-Sim3-v0"


def zoo(module: str, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    env.pop("HIG_ENV_DATA", None)  # Sim3 data is synthetic in any case
    out = subprocess.run(
        [sys.executable, "-m", module, "--algo", "ppo", "--env", ENV_ID]
        + ["--gym-packages", "hig_env", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    return out


def test_rl_zoo3_trains_with_the_ppo_config_and_enjoy_replays_it(tmp_path):
    config = str(REPO / "baselines" / "configs" / "ppo.yml")
    # The config's own hyperparameters, with a short run: one rollout of 2 x 32 steps.
    zoo(
        "rl_zoo3.train",
        "-conf",
        config,
        "-n",
        "64",
        "-f",
        str(tmp_path),
        "--seed",
        "0",
        "-params",
        "n_envs:2",
        "n_steps:32",
        "batch_size:32",
        cwd=tmp_path,
    )
    run = tmp_path / "ppo" / f"{ENV_ID}_1"
    assert (run / f"{ENV_ID}.zip").is_file()
    saved = (run / ENV_ID / "config.yml").read_text()
    # rl-zoo3 read the env's entry merged with the default one (policy, env_kwargs, ...).
    assert "MultiInputPolicy" in saved and "measurement_cost" in saved
    replay = zoo("rl_zoo3.enjoy", "-f", str(tmp_path), "-n", "120", "--no-render", cwd=tmp_path)
    assert "Mean episode length: 99.00" in replay.stdout, replay.stdout[-2000:]
