"""The core's layer rule (docs/DESIGN.md section 2.1), read from the sources.

* Every top-level module of `src/lib.rs` has a layer in the table of section 2.1 and the
  table names no other module.
* A module refers (`use crate::...` or an inline `crate::...` path, tests included) only to
  modules of lower layers; the crate root's re-exports (`crate::Point`, ...) count as the
  module they come from.
* Inside each folder, the files do not import each other in a circle (`super::x`,
  `crate::<folder>::x`, and names the folder's `mod.rs` re-exports from `x`), apart from the
  circles of `KNOWN_CIRCLES`.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
DESIGN = ROOT / "docs" / "DESIGN.md"
IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
# Import circles between the files of one folder that are known and not yet taken apart; the
# test fails on any other circle, and on one of these once it is gone (so the list stays exact).
KNOWN_CIRCLES: set[tuple[str, ...]] = set()


def _code(path: Path) -> str:
    """The file without comments (line comments and doc comments) and string literals."""
    text = path.read_text(encoding="utf-8")
    text = re.sub(r'"(?:\\.|[^"\\])*"', '""', text)
    return re.sub(r"//[^\n]*", "", text)


def _layers() -> dict[str, int]:
    text = DESIGN.read_text(encoding="utf-8")
    start = text.index("### 2.1 Layers and modules")
    section = text[start : text.index("\n### ", start + 1)]
    layers = {}
    for m in re.finditer(r"^\| (\d+) \| `(\w+)`", section, re.M):
        layers[m.group(2)] = int(m.group(1))
    assert layers, "no layer table in DESIGN.md section 2.1"
    return layers


def _lib_modules() -> list[str]:
    return re.findall(rf"^\s*(?:pub )?mod ({IDENT});", _code(SRC / "lib.rs"), re.M)


def _group_items(group: str) -> list[str]:
    """Top-level items of a `{a, b::{c, d}, e as f}` group."""
    items, depth, cur = [], 0, ""
    for ch in group:
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        if ch == "," and depth == 0:
            items.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if cur.strip():
        items.append(cur.strip())
    return items


def _group_at(text: str, open_brace: int) -> str:
    depth = 0
    for i in range(open_brace, len(text)):
        depth += {"{": 1, "}": -1}.get(text[i], 0)
        if depth == 0:
            return text[open_brace + 1 : i]
    raise AssertionError("unbalanced braces")


def _paths_after(text: str, prefix: str) -> Iterator[list[str]]:
    """Every path `prefix::a::b...` of `text`, groups expanded, as its segments after `prefix`."""
    for m in re.finditer(rf"(?<![\w:]){prefix}::", text):
        yield from _expand(text, m.end())


def _expand(text: str, pos: int) -> Iterator[list[str]]:
    if text[pos] == "{":
        for item in _group_items(_group_at(text, pos)):
            yield from _expand_item(item)
    else:
        m = re.match(rf"{IDENT}(?:::{IDENT})*", text[pos:])
        if m:
            head = m.group(0).split("::")
            end = pos + m.end()
            if text.startswith("::{", end):
                for tail in _expand(text, end + 2):
                    yield head + tail
            else:
                yield head


def _expand_item(item: str) -> Iterator[list[str]]:
    item = item.split(" as ")[0].strip()
    if "{" in item:
        head = item[: item.index("{")].rstrip(":").split("::")
        for sub in _group_items(_group_at(item, item.index("{"))):
            for tail in _expand_item(sub):
                yield [h for h in head if h] + tail
    elif item and item != "*":
        yield item.split("::")


def _root_reexports() -> dict[str, str]:
    """Names `pub use`d at the crate root -> the module they come from."""
    out = {}
    code = _code(SRC / "lib.rs")
    for m in re.finditer(rf"^pub use ({IDENT})::", code, re.M):
        for path in _expand(code, m.end()):
            out[path[-1]] = m.group(1)
    return out


def _module_files(module: str) -> list[Path]:
    folder = SRC / module
    return sorted(folder.rglob("*.rs")) if folder.is_dir() else [SRC / f"{module}.rs"]


def _upward_imports() -> list[str]:
    layers = _layers()
    reexports = _root_reexports()
    bad = []
    for module in _lib_modules():
        for path in _module_files(module):
            for segs in _paths_after(_code(path), "crate"):
                target = segs[0] if segs[0] in layers else reexports.get(segs[0])
                if target is None or target == module:
                    continue
                if layers[target] >= layers[module]:
                    name = "::".join(segs)
                    bad.append(
                        f"{path.relative_to(ROOT)}: crate::{name} ({module}, layer "
                        f"{layers[module]}) -> {target} (layer {layers[target]})"
                    )
    return bad


def _folder_graph(folder: Path) -> dict[str, set[str]]:
    """Files and sub-folders of `folder` -> the siblings each imports."""
    children = {p.stem for p in folder.glob("*.rs") if p.name != "mod.rs"}
    children |= {p.name for p in folder.iterdir() if p.is_dir() and (p / "mod.rs").exists()}
    mod_rs = _code(folder / "mod.rs")
    owner = {}
    for m in re.finditer(rf"pub(?:\(crate\))? use (?:self::)?({IDENT})::", mod_rs):
        if m.group(1) in children:
            for path in _expand(mod_rs, m.end()):
                owner[path[-1]] = m.group(1)
    crate_path = "crate::" + "::".join(folder.relative_to(SRC).parts)
    graph: dict[str, set[str]] = {c: set() for c in children}
    for child in children:
        files = [folder / f"{child}.rs"] if (folder / f"{child}.rs").exists() else []
        files += sorted((folder / child).rglob("*.rs")) if (folder / child).is_dir() else []
        for f in files:
            code = _code(f)
            # `super` of a file directly in `folder` is `folder`; of `folder/child/x.rs` too
            # only when it is `folder/child/mod.rs`, else `super::super`.
            direct = f.parent == folder or f.name == "mod.rs"
            refs = list(_paths_after(code, re.escape(crate_path)))
            if direct:
                refs += list(_paths_after(code, "super"))
            else:
                refs += list(_paths_after(code, "super::super"))
            for segs in refs:
                target = segs[0] if segs[0] in children else owner.get(segs[0])
                if target is not None and target != child:
                    graph[child].add(target)
    return graph


def _circles(graph: dict[str, set[str]]) -> list[tuple[str, ...]]:
    """The strongly connected groups of more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(tuple(sorted(group)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _all_circles() -> set[tuple[str, ...]]:
    found = set()
    for mod_rs in sorted(SRC.rglob("mod.rs")):
        folder = mod_rs.parent
        rel = "/".join(folder.relative_to(SRC).parts)
        for group in _circles(_folder_graph(folder)):
            found.add((rel, *group))
    return found


def test_every_module_has_a_layer() -> None:
    assert sorted(_lib_modules()) == sorted(_layers())


def test_no_module_imports_a_higher_or_equal_layer() -> None:
    assert _upward_imports() == []


def test_no_import_circle_inside_a_folder() -> None:
    assert _all_circles() == KNOWN_CIRCLES


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("use crate::{Point, Scene};", [["Point"], ["Scene"]]),
        (
            "use crate::belief::{gaussian::{a, b}, Belief};",
            [["belief", "gaussian", "a"], ["belief", "gaussian", "b"], ["belief", "Belief"]],
        ),
        ("let x = crate::eval::log_sum_exp(v);", [["eval", "log_sum_exp"]]),
        ("use crate::gain::MixtureView as V;", [["gain", "MixtureView"]]),
    ],
)
def test_paths_are_read(text: str, expected: list[list[str]]) -> None:
    assert list(_paths_after(text, "crate")) == expected


def test_a_circle_is_found() -> None:
    assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [("a", "b", "c")]
    assert _circles({"a": {"b"}, "b": set()}) == []
