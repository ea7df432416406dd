"""The Python examples of the README and of the tutorial (``docs/USAGE.md``) run as written
(each file's in order, in one namespace, as a reader would paste them), and the README's two
commands stay the ones the project documents."""

from __future__ import annotations

import re
import warnings

import pytest
from conftest import REPO

README = REPO / "README.md"
USAGE = REPO / "docs" / "USAGE.md"


def python_blocks(path=README) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


def test_the_two_commands_are_there():
    text = README.read_text()
    assert '```\npip install ".[bench]" && python -m hig_env bench\n```' in text
    assert '```\npip install ".[test]" && cargo test && python -m pytest\n```' in text


def test_the_readme_is_short():
    assert len(README.read_text().splitlines()) <= 160


@pytest.mark.parametrize("path", [README, USAGE], ids=["README", "USAGE"])
def test_python_examples_run(path, tmp_path, monkeypatch):
    blocks = python_blocks(path)
    assert len(blocks) >= (1 if path == README else 6)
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
                exec(compile(code, f"{path.name} block {k + 1}", "exec"), namespace)
            except Exception as e:  # noqa: BLE001 - name the failing block
                raise AssertionError(
                    f"{path.name} python block {k + 1} fails: {e!r}\n{code}"
                ) from e
