"""A short soak: the resident memory of a 64-env vector env stays flat after warm-up.

The test-sized version of ``benches/soak.py`` (docs/RELIABILITY.md, "Soak"), run in a child
process so the memory measured is the env's alone. Before the fix, the belief buffers kept the
room of the longest episode seen and glibc's malloc fragmented around them: the anonymous
memory of the same run grew by about 6 % here (and 57 -> 152 MB over 2 M steps of the real
ATC model).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SOAK = Path(__file__).resolve().parents[2] / "benches" / "soak.py"

MAX_GROWTH_PCT = 5.0


def test_vector_env_memory_is_flat_after_warm_up(tmp_path):
    out = tmp_path / "soak.json"
    cmd = [
        sys.executable,
        str(SOAK),
        "--scene",
        "sim3",
        "--num-envs",
        "64",
        "--steps",
        "400000",
        "--sample-every",
        "10000",
        "--warmup",
        "0.25",
        "--json",
        str(out),
    ]
    # mimalloc gives freed pages back at once instead of after a delay, so the RSS follows the
    # memory in use (with the delay, samples swing by 10-20 MiB with the episodes in flight).
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "MIMALLOC_PURGE_DELAY": "0"}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(out.read_text())["summary"]
    assert summary["steps"] >= 400_000 and summary["nan_steps"] == 0
    assert summary["samples_after_warmup"] >= 20
    growth = summary["anon_growth_after_warmup_pct"]
    assert growth <= MAX_GROWTH_PCT, summary
    assert summary["rss_growth_after_warmup_pct"] <= MAX_GROWTH_PCT, summary
