"""The stub file ``_core.pyi`` lists exactly what the compiled module exports."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import hig_env._core as core

STUB = Path(__file__).resolve().parents[2] / "python" / "hig_env" / "_core.pyi"


def stub_names() -> dict[str, set[str] | None]:
    tree = ast.parse(STUB.read_text())
    out: dict[str, set[str] | None] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            out[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)} | {
                n.target.id
                for n in node.body
                if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
            }
        elif isinstance(node, ast.FunctionDef):
            out[node.name] = None
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = None
    return out


def test_stub_matches_module():
    # Underscored stub classes are typing helpers (TypedDicts), not module attributes.
    stubs = {k: v for k, v in stub_names().items() if not k.startswith("_") or k == "__version__"}
    public = {n for n in dir(core) if not n.startswith("_")} | {"__version__"}
    assert set(stubs) == public, (
        f"stub-only {set(stubs) - public}, module-only {public - set(stubs)}"
    )
    for name, members in stubs.items():
        if members is None:
            continue
        cls = getattr(core, name)
        real = {n for n in dir(cls) if not n.startswith("_")}
        assert {m for m in members if not m.startswith("_")} == real, name
    assert inspect.isclass(core.Scene)
