"""Ship a trained policy with the package: copy a run's ``policy.npz`` into
``python/hig_env/weights/<name>.npz`` (where :func:`hig_env.mlp.packaged_policies` finds it).

    python baselines/package_policy.py runs/dagger-thor/policy.npz dagger-thor

The weights are copied unchanged. The metadata keeps the provenance (command, seed, commit,
data, recipe), with the paths in it made relative to the repository (outside it: to the run
folder's name under ``runs/``), and gains what a player checks if the file predates it: the
episode settings in full and what every input slot means (``observation``,
:func:`hig_env.observer.observation_meaning`), both read from the env the policy was trained
on (its env id and arguments, on the data it names: a synthetic policy's env is rebuilt
exactly from its seed). An existing file of that name is refused unless ``--replace``.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

import gymnasium as gym

from hig_env.errors import SyntheticDataWarning
from hig_env.mlp import MLPWeights, load_weights, save_weights
from hig_env.observer import EPISODE_KWARGS, observation_meaning

REPO = Path(__file__).resolve().parents[1]
WEIGHTS = REPO / "python" / "hig_env" / "weights"


def relative(text: str) -> str:
    """``text`` with every absolute path into the repository made relative to it, and every
    other absolute path of a run folder made ``runs/<folder>``."""
    out = []
    for word in text.split(" "):
        p = Path(word)
        if p.is_absolute():
            try:
                word = os.fspath(p.relative_to(REPO))
            except ValueError:
                word = os.fspath(Path("runs") / p.name)
        out.append(word)
    return " ".join(out)


def annotate(w: MLPWeights) -> MLPWeights:
    """The weights with repository-relative paths and the episode settings and observation
    meaning of their training env recorded (see the module docs)."""
    meta = dict(w.meta)
    for key in ("command", "config_file"):
        if isinstance(meta.get(key), str):
            meta[key] = relative(meta[key])
    trained = {k: v for k, v in (meta.get("env_kwargs") or {}).items() if k != "obs_mode"}
    if meta.get("data") != "synthetic" and "data_dir" not in trained:
        sys.exit("only a policy trained on synthetic data, or one naming its data_dir, is packaged")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = gym.make(meta["env_id"], split="train", **trained).unwrapped
    episode = {k: getattr(env.settings, k) for k in EPISODE_KWARGS if k != "scene"}
    meta["env_kwargs"] = {**episode, **meta["env_kwargs"]}
    meta.setdefault("observation", observation_meaning(env))
    if meta["observation"] != observation_meaning(env):
        sys.exit("the recorded observation is not the training env's")
    return MLPWeights(w.layers, meta)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("policy", type=Path, help="a run's policy.npz")
    p.add_argument("name", help="the packaged policy's name (the file's stem)")
    p.add_argument("--replace", action="store_true", help="replace a packaged file of that name")
    a = p.parse_args(argv)
    dest = WEIGHTS / f"{a.name}.npz"
    if dest.exists() and not a.replace:
        p.error(f"{dest.relative_to(REPO)} exists; --replace replaces it")
    w = annotate(load_weights(a.policy))
    tmp = dest.with_name(dest.name + ".new.npz")
    save_weights(tmp, w)
    os.replace(tmp, dest)
    print(f"packaged {a.policy} as {dest.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
