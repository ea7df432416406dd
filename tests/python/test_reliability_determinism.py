"""Same seed, same bits: episodes of the single and the vector env, and the fitted model, are
bitwise identical across processes and across thread counts (RAYON_NUM_THREADS=1 vs 2)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

# Run in a child process: fit the model afresh (no disk cache) and digest every output of a
# few episodes of the single env and of the vector env, plus the model file's bytes.
CHILD = r"""
import hashlib, sys, tempfile, warnings
import numpy as np
import gymnasium as gym
warnings.simplefilter("ignore")
import hig_env

h = hashlib.sha256()
def add(x):
    if isinstance(x, dict):
        for k in sorted(x):
            h.update(k.encode()); add(x[k])
    elif isinstance(x, np.ndarray):
        h.update(str(x.dtype).encode() + x.tobytes())
    else:
        h.update(repr(x).encode())

kw = dict(t_len=12)
env = gym.make("HomotopicTracking-Sim3-v0", **kw).unwrapped
rng = np.random.default_rng(0)
for ep in range(2):
    obs, info = env.reset(seed=3) if ep == 0 else env.reset()
    add(obs); add({k: v for k, v in info.items() if k != "data_source"})
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(int(rng.integers(18)))
        add(obs); add(r); add(term)
        done = term
vec = gym.make_vec(
    "HomotopicTracking-Sim3-v0", num_envs=4, vectorization_mode="vector_entry_point", **kw
)
obs, _ = vec.reset(seed=5)
add(obs)
for _ in range(30):
    obs, r, term, trunc, _ = vec.step(rng.integers(0, 18, size=4))
    add(obs); add(r); add(term); add(trunc)
trajs = np.ascontiguousarray(env.model.trajectories()[:60])
labels = [env.model.scene.signature(t) for t in trajs]
with tempfile.TemporaryDirectory() as d:
    hig_env.HomotopicModel.fit(trajs, labels, "sim3", n_components=1).save(d + "/m.model")
    h.update(open(d + "/m.model", "rb").read())
print(h.hexdigest())
"""


def run_child(threads: int, cache_dir: Path) -> str:
    env = {
        **os.environ,
        "RAYON_NUM_THREADS": str(threads),
        "HIG_ENV_CACHE_DIR": str(cache_dir),
    }
    res = subprocess.run(
        [sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=600, env=env
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout.strip().splitlines()[-1]


@pytest.mark.timeout(900)
def test_same_bits_with_one_and_two_threads_and_across_processes(tmp_path):
    # A fresh model cache per child: each fits its own model, so fitting is covered too.
    one = run_child(1, tmp_path / "a")
    two = run_child(2, tmp_path / "b")
    again = run_child(2, tmp_path / "c")
    assert len(one) == 64
    assert one == two == again
