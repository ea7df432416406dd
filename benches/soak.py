"""Soak test: many env steps in one process, sampling the resident memory, to show that memory
does not grow with the number of steps (no leak in the core, the binding or the Python layer).

Not part of the test suite (it runs for minutes; ``tests/python/test_reliability_soak.py``
runs a short version). Examples (numbers in docs/BENCHMARKS.md and docs/RELIABILITY.md):

    python benches/soak.py --steps 1000000 --num-envs 16 --sample-every 50000
    python benches/soak.py --scene atc --num-envs 64 --steps 10000000 --sample-every 500000 \
        --max-growth 5

Random discrete actions, half of them sense, autoreset episodes of T = ``--t-len`` steps; the
vector env steps its sub-envs in Rust threads, ``--num-envs 1`` uses the single env instead.
Also checks every observation and reward for NaN. Prints one line per sample and a summary:
the resident memory (RSS) and its anonymous part (heap; what a leak grows) after warm-up and at
the end, and the least-squares slope of the anonymous RSS against steps over the samples after
warm-up (KiB per 100,000 steps), and the growth after warm-up in per cent (the floor of
the last quarter of the samples after warm-up against that of the first quarter; see
``growth_pct``), for the RSS and its anonymous part.
``--max-growth P`` makes the exit status 1 when the anonymous part grew by more than P %.
``--sb3`` steps the SB3 ``HigVecEnv`` instead of the Gymnasium vector env (it imports torch,
so the process is about 500 MB larger).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import hig_env  # noqa: F401  (registers the ids)
from hig_env.errors import SyntheticDataWarning


def rss_kib() -> tuple[int, int]:
    """``(resident set size, its anonymous part)`` in KiB from ``/proc/self/status``.

    The anonymous part (heap and stacks) is what a leak grows; the file-backed rest (the
    mapped libraries) can shrink when the system reclaims pages. Off Linux both are the peak
    RSS.
    """
    got: dict[str, int] = {}
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                key = line.split(":")[0]
                if key in ("VmRSS", "RssAnon"):
                    got[key] = int(line.split()[1])
    except OSError:
        pass
    if "VmRSS" not in got:
        peak = int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        return peak, peak
    return got["VmRSS"], got.get("RssAnon", got["VmRSS"])


def growth_pct(v: np.ndarray) -> float:
    """Growth of a memory series over a run, in per cent: the floor (minimum) of its last
    quarter against the floor of its first quarter (at least one sample each). Floors, not
    single samples: on top of what the process keeps, the memory in use goes up and down by a
    few MiB with the detections of the episodes running at the moment of a sample (up to
    7 MiB for one ATC env that detects at every step); a leak or fragmentation raises the
    floor, those transients do not."""
    q = max(1, len(v) // 4)
    return 100.0 * (float(np.min(v[-q:])) / float(np.min(v[:q])) - 1.0)


def core_obs_len(env: object, n: int) -> int:
    """Length of one flat observation of the env's model."""
    model = env.unwrapped.model if n == 1 else env.model  # type: ignore[attr-defined]
    return int(model.obs_len)


def parser() -> argparse.ArgumentParser:
    """The command's arguments."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000, help="total env steps")
    ap.add_argument("--num-envs", type=int, default=16, help="sub-envs (1: the single env)")
    ap.add_argument("--scene", default="sim3", help="env id suffix scene (default sim3)")
    ap.add_argument("--data-dir", default=None, help="real data folder (ATC/THOR)")
    ap.add_argument("--t-len", type=int, default=100)
    ap.add_argument("--sample-every", type=int, default=50_000, help="steps between samples")
    ap.add_argument("--warmup", type=float, default=0.1, help="share of steps before the baseline")
    ap.add_argument("--max-seconds", type=float, default=None, help="stop early after this long")
    ap.add_argument("--json", default=None, help="write the samples and summary here")
    ap.add_argument(
        "--core",
        action="store_true",
        help="step the compiled batch core directly (no Gymnasium wrapper, no info dicts), to "
        "tell memory of the core from memory of the Python layer",
    )
    ap.add_argument(
        "--sb3", action="store_true", help="step the SB3 HigVecEnv (needs stable-baselines3)"
    )
    ap.add_argument(
        "--max-growth",
        type=float,
        default=None,
        help="exit status 1 when the anonymous RSS after warm-up grew by more than this (%%)",
    )
    return ap


def build_env(a: argparse.Namespace) -> tuple[Any, str]:
    """The env the arguments ``a`` ask for (reset with seed 0) and its id."""
    names = {"atc": "ATC", "thor": "THOR"}
    env_id = f"HomotopicTracking-{names.get(a.scene, a.scene.capitalize())}-v0"
    kw = {"t_len": a.t_len}
    if a.data_dir:
        kw["data_dir"] = a.data_dir
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        if a.sb3:
            from hig_env.sb3 import HigVecEnv

            env: Any = HigVecEnv(a.num_envs, env_id=env_id, **kw)
        elif a.num_envs == 1:
            env = gym.make(env_id, max_episode_steps=a.t_len + 10, **kw)
        else:
            env = gym.make_vec(
                env_id, num_envs=a.num_envs, vectorization_mode="vector_entry_point", **kw
            )
    if a.sb3:
        env.seed(0)
        env.reset()
    else:
        env.reset(seed=0)
    return env, env_id


def stepper(a: argparse.Namespace, env: Any) -> Callable[[], tuple[bool, int]]:
    """One step of random discrete actions on every sub-env of ``env`` (or of the batch core
    with ``--core``) per call: whether an observation or reward was not finite, and the
    episodes that ended."""
    n = a.num_envs
    rng = np.random.default_rng(0)
    if a.core:
        from hig_env import _core

        core = _core.BatchCore(env.unwrapped.model if n == 1 else env.model, n)
        flat = np.zeros((n, core_obs_len(env, n)), np.float32)
        bufs = [np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)]
        core.reset(np.arange(n, dtype=np.uint64), flat)

        def step_core() -> tuple[bool, int]:
            acts = rng.integers(0, 18, size=n)
            seeds = rng.integers(0, 2**63, size=n).astype(np.uint64)
            core.step(acts, seeds, flat, *bufs)
            bad = not (np.isfinite(flat).all() and np.isfinite(bufs[0]).all())
            return bad, int(np.count_nonzero(bufs[1]))

        return step_core

    def step_env() -> tuple[bool, int]:
        if a.sb3:
            obs, r, dones, _ = env.step(rng.integers(0, 18, size=n))
            values = obs.values() if isinstance(obs, dict) else [obs]
            bad = not np.isfinite(r).all() or any(not np.isfinite(v).all() for v in values)
            return bad, int(np.count_nonzero(dones))
        if n == 1:
            obs, r, term, trunc, _ = env.step(int(rng.integers(18)))
            bad = not np.isfinite(r) or any(not np.isfinite(v).all() for v in obs.values())
            if term or trunc:
                env.reset()
                return bad, 1
            return bad, 0
        obs, r, term, trunc, _ = env.step(rng.integers(0, 18, size=n))
        bad = not np.isfinite(r).all() or any(not np.isfinite(v).all() for v in obs.values())
        return bad, int(np.count_nonzero(term | trunc))

    return step_env


def soak(
    a: argparse.Namespace, step: Callable[[], tuple[bool, int]]
) -> tuple[list[tuple[int, int, int, float]], int, int, int]:
    """Run ``step`` for ``--steps`` env steps (or ``--max-seconds``), sampling the memory and
    printing every sample: ``(samples, steps, steps with NaN, episodes)``; a sample is
    ``(steps, RSS KiB, anonymous RSS KiB, seconds)``."""
    samples: list[tuple[int, int, int, float]] = []
    t0 = time.perf_counter()
    steps = 0
    next_sample = 0
    nan_seen = 0
    episodes = 0
    while steps < a.steps:
        if steps >= next_sample:
            samples.append((steps, *rss_kib(), time.perf_counter() - t0))
            s, r, anon, el = samples[-1]
            print(
                f"steps {s:>10,}  rss {r / 1024:7.1f} MiB  "
                f"anon {anon / 1024:7.1f} MiB  {el:7.1f} s",
                flush=True,
            )
            next_sample += a.sample_every
            if a.max_seconds is not None and el > a.max_seconds:
                break
        bad, ended = step()
        episodes += ended
        nan_seen += int(bad)
        steps += a.num_envs
    samples.append((steps, *rss_kib(), time.perf_counter() - t0))
    return samples, steps, nan_seen, episodes


def summarize(
    a: argparse.Namespace,
    env_id: str,
    samples: list[tuple[int, int, int, float]],
    steps: int,
    nan_seen: int,
    episodes: int,
) -> dict[str, Any]:
    """The run's summary (the keys of the JSON the command prints)."""
    elapsed = samples[-1][3]
    after = [s for s in samples if s[0] >= a.warmup * steps] or samples[-1:]
    x = np.array([s[0] for s in after], float)
    y = np.array([s[2] for s in after], float)
    slope = float(np.polyfit(x, y, 1)[0]) * 1e5 if len(after) >= 2 else 0.0
    rss_after = np.array([s[1] for s in after], float)
    anon_growth = growth_pct(y)
    rss_growth = growth_pct(rss_after)
    return {
        "env_id": env_id,
        "num_envs": a.num_envs,
        "layer": "core" if a.core else "sb3" if a.sb3 else "gymnasium",
        "t_len": a.t_len,
        "steps": steps,
        "episodes": episodes,
        "seconds": round(elapsed, 1),
        "steps_per_s": round(steps / elapsed) if elapsed > 0 else None,
        "rss_start_mib": round(samples[0][1] / 1024, 1),
        "rss_end_mib": round(samples[-1][1] / 1024, 1),
        "anon_start_mib": round(samples[0][2] / 1024, 1),
        "anon_after_warmup_mib": round(after[0][2] / 1024, 1),
        "anon_end_mib": round(samples[-1][2] / 1024, 1),
        "anon_max_after_warmup_mib": round(max(y) / 1024, 1),
        "anon_slope_kib_per_100k_steps": round(slope, 2),
        "warmup_steps": int(after[0][0]),
        "rss_after_warmup_mib": round(rss_after[0] / 1024, 1),
        "rss_max_after_warmup_mib": round(rss_after.max() / 1024, 1),
        "samples_after_warmup": len(after),
        "rss_growth_after_warmup_pct": round(rss_growth, 2),
        "anon_growth_after_warmup_pct": round(anon_growth, 2),
        "nan_steps": nan_seen,
        "python": sys.version.split()[0],
        "cpus": os.cpu_count(),
    }


def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    env, env_id = build_env(a)
    samples, steps, nan_seen, episodes = soak(a, stepper(a, env))
    env.close()
    summary = summarize(a, env_id, samples, steps, nan_seen, episodes)
    print(json.dumps(summary, indent=2))
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump({"summary": summary, "samples": samples}, f, indent=1)
    anon_growth = summary["anon_growth_after_warmup_pct"]
    too_much = a.max_growth is not None and anon_growth > a.max_growth
    if too_much:
        print(
            f"anonymous RSS grew {anon_growth:.2f} % after warm-up, more than {a.max_growth} %",
            file=sys.stderr,
        )
    return 1 if nan_seen or too_much else 0


if __name__ == "__main__":
    raise SystemExit(main())
