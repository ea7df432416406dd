"""The stub file ``_core.pyi`` lists exactly what the compiled module exports."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path
from typing import Any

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


# -- signatures -------------------------------------------------------------------------------

_KINDS = {
    "posonly": inspect.Parameter.POSITIONAL_ONLY,
    "args": inspect.Parameter.POSITIONAL_OR_KEYWORD,
    "vararg": inspect.Parameter.VAR_POSITIONAL,
    "kwonly": inspect.Parameter.KEYWORD_ONLY,
    "kwarg": inspect.Parameter.VAR_KEYWORD,
}
_NO_DEFAULT = object()


def _stub_params(fn: ast.FunctionDef, method: bool) -> list[tuple[str, Any, Any]]:
    """``(name, kind, default)`` of a stub function (``self``/``cls`` left out)."""
    a = fn.args
    out: list[tuple[str, Any, Any]] = []
    positional = [(p, "posonly") for p in a.posonlyargs] + [(p, "args") for p in a.args]
    defaults = [_NO_DEFAULT] * (len(positional) - len(a.defaults)) + list(a.defaults)
    for (p, kind), d in zip(positional, defaults, strict=True):
        out.append((p.arg, _KINDS[kind], d))
    if a.vararg:
        out.append((a.vararg.arg, _KINDS["vararg"], _NO_DEFAULT))
    for p, d in zip(a.kwonlyargs, a.kw_defaults, strict=True):
        out.append((p.arg, _KINDS["kwonly"], _NO_DEFAULT if d is None else d))
    if a.kwarg:
        out.append((a.kwarg.arg, _KINDS["kwarg"], _NO_DEFAULT))
    decorators = {ast.unparse(d) for d in fn.decorator_list}
    if method and "staticmethod" not in decorators:
        out = out[1:]
    return [(n, k, d if d is _NO_DEFAULT else ast.literal_eval(d)) for n, k, d in out]


def _compiled_params(obj: Any, method: bool) -> list[tuple[str, Any, Any]]:
    sig = inspect.signature(obj)
    params = list(sig.parameters.values())
    if method and params and params[0].name in ("self", "$self", "cls", "$cls"):
        params = params[1:]
    return [
        (p.name, p.kind, _NO_DEFAULT if p.default is inspect.Parameter.empty else p.default)
        for p in params
    ]


def stub_functions() -> dict[str, tuple[ast.FunctionDef, bool]]:
    """Every stub function and method (properties left out), keyed ``name`` or
    ``Class.name``; the flag says whether it is a method."""
    tree = ast.parse(STUB.read_text())
    out: dict[str, tuple[ast.FunctionDef, bool]] = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            out[node.name] = (node, False)
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for n in node.body:
                if not isinstance(n, ast.FunctionDef):
                    continue
                decorators = {ast.unparse(d) for d in n.decorator_list}
                if (
                    "property" in decorators
                    or n.name.startswith("__")
                    and n.name
                    not in (
                        "__init__",
                        "__new__",
                    )
                ):
                    continue
                out[f"{node.name}.{n.name}"] = (n, True)
    return out


def test_stub_signatures_match_the_compiled_module():
    """Names, kinds and defaults of every parameter, as ``inspect.signature`` reads the
    compiled module's ``__text_signature__`` (a default PyO3 cannot render, shown as ``...``,
    only has to be present in the stub)."""
    problems = []
    for key, (fn, method) in stub_functions().items():
        cls_name, _, name = key.rpartition(".")
        if cls_name:
            cls = getattr(core, cls_name)
            obj = cls if name in ("__init__", "__new__") else inspect.getattr_static(cls, name)
            if isinstance(obj, staticmethod):
                obj = obj.__func__
            if name in ("__init__", "__new__"):
                method = False
        else:
            obj = getattr(core, name)
        try:
            real = _compiled_params(obj, method)
        except (ValueError, TypeError) as e:
            problems.append(f"{key}: no signature in the compiled module ({e})")
            continue
        stub = _stub_params(fn, method and name not in ("__init__", "__new__"))
        if name in ("__init__", "__new__"):
            stub = stub[1:] if stub and stub[0][0] in ("self", "cls") else stub
        if [(n, k) for n, k, _ in stub] != [(n, k) for n, k, _ in real]:
            problems.append(f"{key}: stub {_show(stub)} vs compiled {_show(real)}")
            continue
        for (n, _, sd), (_, _, rd) in zip(stub, real, strict=True):
            if rd is Ellipsis:
                ok = sd is not _NO_DEFAULT
            else:
                ok = (sd is _NO_DEFAULT) == (rd is _NO_DEFAULT) and (sd is _NO_DEFAULT or sd == rd)
            if not ok:
                problems.append(f"{key}: default of {n!r}: stub {sd!r} vs compiled {rd!r}")
    assert not problems, "\n".join(problems)


def _show(params: list[tuple[str, Any, Any]]) -> str:
    def one(n: str, k: Any, d: Any) -> str:
        mark = {"KEYWORD_ONLY": "*", "POSITIONAL_ONLY": "/", "VAR_POSITIONAL": "**"}.get(k.name, "")
        return f"{mark}{n}" + ("" if d is _NO_DEFAULT else f"={d!r}")

    return "(" + ", ".join(one(*p) for p in params) + ")"


def test_the_signature_check_catches_a_wrong_default():
    src = "def plan(self, gain: str = 'metric') -> None: ..."
    fn = ast.parse(src).body[0]
    assert isinstance(fn, ast.FunctionDef)
    stub = _stub_params(fn, True)
    real = _compiled_params(core.TrackingCore.plan, True)
    assert stub != real[: len(stub)]
