"""The README's Python examples run as written (in order, in one namespace, as a reader would
paste them), and its two commands stay the ones the project documents."""

from __future__ import annotations

import re
import warnings

import pytest
from conftest import REPO

README = REPO / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_the_two_commands_are_there():
    text = README.read_text()
    assert '```\npip install ".[bench]" && python -m hig_env bench\n```' in text
    assert '```\npip install ".[test]" && cargo test && python -m pytest\n```' in text


def test_readme_python_examples_run(tmp_path, monkeypatch):
    blocks = python_blocks()
    assert len(blocks) >= 6
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("moviepy")
    pytest.importorskip("ray.rllib")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("HIG_ENV_DATA", raising=False)
    namespace: dict[str, object] = {"__name__": "readme"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k, code in enumerate(blocks):
            try:
                exec(compile(code, f"README.md block {k + 1}", "exec"), namespace)
            except Exception as e:  # noqa: BLE001 - name the failing block
                raise AssertionError(f"README python block {k + 1} fails: {e!r}\n{code}") from e
