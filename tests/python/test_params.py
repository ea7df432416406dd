"""The core's parameter table (``hig_env.params``) is the one home of every default: the envs,
``EnvSettings``, the command lines, the public functions and the stubs agree with it, and no
source file outside the table repeats a planner default."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hig_env
from hig_env import params
from hig_env.envs import HomotopicTrackingEnv, HomotopicTrackingVectorEnv
from hig_env.envs._build import EnvSettings
from hig_env.errors import InvalidArgumentError

ROOT = Path(__file__).resolve().parents[2]
TABLE = params.PARAMETERS
# Evaluation calls whose `split` is the table's `eval_split` (they evaluate on the test split).
EVAL_SPLIT = {("hig_env.bench.episodes", "make_env"), ("hig_env.bench.multi", "run_multi_bench")}
# Defaults of another quantity under a table name, each documented where it is defined:
# a result's unknown scene, the greedy policy's gain (None: the env's own reward mode), the
# random policy's seed (None: fresh OS entropy, as the table's row says) and Gymnasium's reset
# seed of an episode (None: no reseed).
OTHER_MEANING = {
    ("hig_env.bench.runner", "BenchResult", "scene"),
    ("hig_env.policies", "GreedyPolicy", "gain"),
    ("hig_env.policies", "RandomPolicy", "seed"),
    ("hig_env.policies", "run_episode", "seed"),
    ("hig_env.render", "save_frames", "seed"),
}
# The bench's reward and cost: the table's evaluation rows.
EVAL_REWARD = {"reward_mode": "eval_reward_mode", "measurement_cost": "eval_measurement_cost"}


def _defaults(fn: Any) -> dict[str, Any]:
    return {
        n: p.default
        for n, p in inspect.signature(fn).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def test_the_table_lists_every_env_argument_with_its_default():
    env = _defaults(HomotopicTrackingEnv.__init__)
    in_scope = {n for n, p in TABLE.items() if "env" in p.scopes} - {"cache"}
    assert set(env) == in_scope
    for name, value in env.items():
        assert value == TABLE[name].default, name
    # The vector env takes the single env's arguments as keywords, checked by EnvSettings.
    vec = inspect.signature(HomotopicTrackingVectorEnv.__init__).parameters
    assert set(vec) == {"self", "num_envs", "max_episode_steps", "env_kwargs"}
    fields = {f.name: f.default for f in dataclasses.fields(EnvSettings)}
    for name, value in fields.items():
        assert value == TABLE[name].default, name


def test_the_multi_env_takes_the_tables_defaults():
    multi = pytest.importorskip("hig_env.multi")
    got = _defaults(multi.MultiTrackingEnv.__init__)
    for name, value in got.items():
        assert value == TABLE[name].default, name
    assert (multi.DEFAULT_ROBOTS, multi.DEFAULT_TARGETS) == (
        params.default("n_robots"),
        params.default("n_targets"),
    )


def _public_callables() -> list[tuple[str, str, Any]]:
    out = []
    for info in pkgutil.walk_packages(hig_env.__path__, "hig_env."):
        try:
            mod = importlib.import_module(info.name)
        except ImportError:  # an optional extra that is not installed
            continue
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != info.name:
                continue
            if inspect.isclass(obj):
                out.append((info.name, name, obj.__init__))
            elif inspect.isfunction(obj):
                out.append((info.name, name, obj))
    return out


def test_every_public_function_takes_the_tables_defaults():
    """A parameter named as a row of the table defaults to the row's default everywhere."""
    wrong = []
    for module, name, fn in _public_callables():
        try:
            defaults = _defaults(fn)
        except (TypeError, ValueError):
            continue
        for arg, value in defaults.items():
            row = TABLE.get(arg)
            if row is None:
                continue
            if (module, name, arg) in OTHER_MEANING:
                continue
            if module == "hig_env._core" and (value is None or value is Ellipsis):
                continue  # None: the core's default; `...`: a constant (checked in the stubs)
            want = row.default
            if arg == "split" and (module, name) in EVAL_SPLIT:
                want = params.default("eval_split")
            if arg == "gain" and isinstance(value, (list, tuple)):
                continue
            if value != want:
                wrong.append(f"{module}.{name}({arg}={value!r}), the table: {want!r}")
    assert not wrong, wrong


def _cli_defaults(parser: Any) -> dict[str, Any]:
    out = {}
    for action in parser._actions:
        if action.dest in TABLE:
            out[action.dest] = action.default
    return out


def test_the_command_lines_take_the_tables_defaults():
    from hig_env.__main__ import build_parser

    top = build_parser()
    sub = next(a for a in top._actions if a.dest == "command")
    seen = set()
    for command, parser in sub.choices.items():
        for dest, value in _cli_defaults(parser).items():
            want = TABLE[dest].default
            if value is None:
                continue  # not given: the command decides (documented in its --help)
            if isinstance(value, list):  # `--gain a b`, `--planner a b`: one default each
                value = value[0]
            if command == "bench" and dest in ("reward_mode", "measurement_cost"):
                want = TABLE[f"eval_{dest}"].default  # the bench's reward, its own rows
            assert value == want, (command, dest, value, want)
            seen.add(dest)
        for action in parser._actions:
            if action.dest in TABLE and TABLE[action.dest].choices and action.choices:
                assert tuple(action.choices) == TABLE[action.dest].choices, action.dest
    assert {"iterations", "threshold", "scene", "gain", "planner", "variant"} <= seen


def test_the_stubs_agree_with_the_table():
    tree = ast.parse((ROOT / "python" / "hig_env" / "_core.pyi").read_text())
    wrong, checked = [], 0
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef):
            continue
        a = fn.args
        positional = a.posonlyargs + a.args
        pairs = list(
            zip(positional[len(positional) - len(a.defaults) :], a.defaults, strict=True)
        ) + [(p, d) for p, d in zip(a.kwonlyargs, a.kw_defaults, strict=True) if d is not None]
        for p, d in pairs:
            if p.arg not in TABLE or not isinstance(d, ast.Constant) or d.value in (None, ...):
                continue  # None: the core's default
            checked += 1
            if d.value != TABLE[p.arg].default:
                wrong.append(f"{fn.name}({p.arg}={d.value!r})")
    assert checked >= 10 and not wrong, wrong


def test_no_source_repeats_the_planner_defaults():
    """`iterations = 5000` and `threshold = 0.8` are written once, in the core."""
    pattern = re.compile(r"\b(iterations|threshold)\b\s*(:\s*[\w|\s]+)?=\s*(5000|0\.8)\b")
    hits = []
    for path in [*ROOT.glob("python/hig_env/**/*.py"), *ROOT.glob("src/python/*.rs")]:
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line) or re.search(r"default=(5000|0\.8)\b", line):
                hits.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, hits


def test_the_env_docstring_table_is_the_tables():
    doc = HomotopicTrackingEnv.__doc__ or ""
    for name, p in TABLE.items():
        if "env" in p.scopes:
            assert f"| ``{name}`` | {p.type} | ``{p.default!r}`` |" in doc, name
    assert "{env_arguments}" not in doc


# -- the checks ------------------------------------------------------------------------------


def test_checks_normalise_and_name_the_argument():
    assert params.check("scene", "SIM3") == "sim3"
    assert params.check("t_len", np.int32(7)) == 7
    assert params.check("reg_covar", 0) == 0.0 and isinstance(params.check("reg_covar", 0), float)
    assert params.check("data_dir", Path("/x")) == "/x"
    assert params.check("render_mode", None) is None
    with pytest.raises(
        InvalidArgumentError, match=r"^iterations must be an integer in \[1, 4294967295\], got 0$"
    ):
        params.check("iterations", 0)
    with pytest.raises(InvalidArgumentError, match=r"^threshold .* got nan$"):
        params.check("threshold", float("nan"))
    with pytest.raises(InvalidArgumentError, match=r"^gain_map must be a bool, got 1$"):
        params.check("gain_map", 1)
    with pytest.raises(KeyError):
        params.check("no_such_parameter", 1)
    assert params.check("seed", 2**64 - 1) == 2**64 - 1
    assert params.check("seed", np.uint64(2**64 - 1)) == 2**64 - 1
    with pytest.raises(InvalidArgumentError, match=r"^scenario must be a path, got 5"):
        params.check("data_dir", 5, argument="scenario")


def test_the_dataset_calls_take_the_tables_rows():
    """`"scene"` is the scene's own cap (the default), None no cap; the checks are the core's."""
    load = hig_env.datasets.load
    default = load("sim3", "test", warn=False)
    same = load("sim3", "test", warn=False, max_test_per_class="scene", min_class_count="scene")
    assert np.array_equal(default.trajectories, same.trajectories)
    uncapped = load("sim3", "test", warn=False, max_test_per_class=None)
    assert len(uncapped) > len(default)
    assert max(np.bincount(default.class_index)) <= 12 < max(np.bincount(uncapped.class_index))
    for name in ("seed", "min_class_count", "max_train_per_class", "test_fraction", "resampling"):
        assert "dataset" in TABLE[name].scopes, name
    assert not (ROOT / "python" / "hig_env" / "checks.py").exists()


_HOSTILE = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**80), max_value=2**80),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.binary(max_size=4),
    st.lists(st.integers(), max_size=2),
    st.sampled_from(["auto", "paper", "atc", "ATC", "train", "homotopic", "hybrid:0.5"]),
)


@settings(max_examples=400, deadline=None)
@given(name=st.sampled_from(sorted(TABLE)), value=_HOSTILE)
def test_a_check_accepts_what_its_row_says_or_names_the_argument(name, value):
    """Oracle: the row's type and bounds read from the table's own text."""
    row = TABLE[name]
    try:
        got = params.check(name, value)
    except InvalidArgumentError as e:
        assert str(e).startswith(f"{name} must "), str(e)
        return
    kinds = {
        "bool": lambda v: isinstance(v, bool),
        "int": lambda v: type(v) is int,
        "float": lambda v: isinstance(v, float) and np.isfinite(v),
        "str": lambda v: isinstance(v, str),
    }
    allowed = [t.strip() for t in row.type.split("|")]
    assert any(kinds.get(t, lambda v: v is None or isinstance(v, str))(got) for t in allowed), (
        name,
        value,
        got,
    )
    if row.choices is not None and got is not None:
        assert got in row.choices
    m = re.search(r">= (-?[\d.]+)", row.check)
    if m and isinstance(got, (int, float)) and not isinstance(got, bool):
        assert got >= float(m.group(1))
    m = re.search(r"in \[([\d.]+), ([\d.]+)\]", row.check)
    if m and isinstance(got, float):
        assert float(m.group(1)) <= got <= float(m.group(2))
