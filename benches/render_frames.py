"""Time ``env.render()`` in ``rgb_array`` mode at the default frame size.

    python benches/render_frames.py [--env HomotopicTracking-ATC-v0] [--frames 200]

Steps the env with stay-and-sense and a few moves (so the paths, the measurements and the gain
map change every frame) and prints the frame size and the milliseconds per frame (median,
mean, 90th percentile; the first frame, which draws the static scene, separately).
"""

from __future__ import annotations

import argparse
import time
import warnings

import gymnasium as gym
import numpy as np

import hig_env  # noqa: F401 - registers the ids
from hig_env.errors import SyntheticDataWarning


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="HomotopicTracking-ATC-v0", help="env id")
    p.add_argument("--frames", type=int, default=200, help="frames to time")
    p.add_argument("--data-dir", default=None, help="real data folder")
    a = p.parse_args()
    kw = {"data_dir": a.data_dir} if a.data_dir else {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = gym.make(a.env, render_mode="rgb_array", **kw)
    env.reset(seed=0)
    t0 = time.perf_counter()
    frame = env.render()
    first = time.perf_counter() - t0
    times = []
    k = 0
    while len(times) < a.frames:
        _, _, term, trunc, _ = env.step(9 if k % 4 == 0 else 1 + (k // 7) % 8)
        k += 1
        if term or trunc:
            env.reset(seed=k)
        t0 = time.perf_counter()
        frame = env.render()
        times.append(time.perf_counter() - t0)
    ms = 1000 * np.array(times)
    print(f"{a.env}: frame {frame.shape[1]}x{frame.shape[0]} px, {a.frames} frames")
    print(f"first frame {1000 * first:.1f} ms")
    print(
        f"per frame: median {np.median(ms):.1f} ms, mean {ms.mean():.1f} ms, "
        f"p90 {np.percentile(ms, 90):.1f} ms"
    )
    env.close()


if __name__ == "__main__":
    main()
