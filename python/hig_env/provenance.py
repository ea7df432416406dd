"""Where a result came from: the git commit of the working tree and the machine, as the
training and report scripts (``baselines/``) stamp their outputs."""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

__all__ = ["describe_commit", "git_commit", "machine"]


def _git(root: str | os.PathLike[str], *args: str) -> subprocess.CompletedProcess[str] | None:
    try:
        return subprocess.run(["git", "-C", os.fspath(root), *args], capture_output=True, text=True)
    except OSError:
        return None


def git_commit(root: str | os.PathLike[str], short: bool = False) -> str | None:
    """The commit of the checkout at ``root`` (``git rev-parse [--short] HEAD``) with
    ``-dirty`` when a tracked file differs from it; None outside a git checkout."""
    head = _git(root, "rev-parse", *(["--short"] if short else []), "HEAD")
    if head is None or head.returncode != 0:
        return None
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    return head.stdout.strip() + ("-dirty" if dirty is not None and dirty.stdout.strip() else "")


def describe_commit(root: str | os.PathLike[str]) -> str:
    """``git describe --always --dirty`` of the checkout at ``root``, ``"unknown"`` outside
    one."""
    out = _git(root, "describe", "--always", "--dirty")
    if out is None or out.returncode != 0:
        return "unknown"
    return out.stdout.strip()


def machine() -> str:
    """``"<cores> cores (<CPU model>), Python <version>"`` of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores ({cpu}), Python {platform.python_version()}"
