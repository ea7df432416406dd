"""Every public callable of ``hig_env._core`` answers a negative or huge int, an array of the
wrong dtype or an object of the wrong type with ``InvalidArgumentError`` (a ``ValueError``)
naming the argument, never with PyO3's ``OverflowError`` / ``TypeError``, an
``InternalError`` or a panic."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hig_env  # noqa: F401  (installs the argument mapping and registers the ids)
from hig_env import _core
from hig_env.errors import HigEnvError, InternalError, InvalidArgumentError

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

BAD: list[Any] = [-1, 2**64, np.array(["x", "y"]), np.zeros((2, 2), np.int8), object()]


@pytest.fixture(scope="module")
def instances() -> dict[str, Any]:
    env = gym.make("HomotopicTracking-Sim3-v0", t_len=20)
    model = env.unwrapped.model
    hm = model.homotopic_model
    return {
        "Scene": _core.Scene.builtin("sim3"),
        "EnvModel": model,
        "HomotopicModel": hm,
        "Belief": _core.Belief(hm),
        "TrackingCore": _core.TrackingCore(model),
        "BatchCore": _core.BatchCore(model, 2),
    }


def callables(instances: dict[str, Any]) -> list[tuple[str, Any]]:
    """(name, callable) of every public function, method, static method and constructor."""
    out: list[tuple[str, Any]] = []
    for name, obj in vars(_core).items():
        if name.startswith("_"):
            continue
        if isinstance(obj, type):
            out.append((name, obj))
            for attr, raw in vars(obj).items():
                if attr.startswith("_") or isinstance(raw, property):
                    continue
                if type(raw).__name__ == "getset_descriptor":
                    continue
                target = instances[name] if name in instances else obj
                out.append((f"{name}.{attr}", getattr(target, attr)))
        elif callable(obj):
            out.append((name, obj))
    return out


def test_every_callable_is_swept(instances):
    names = {n for n, _ in callables(instances)}
    # The sweep reaches functions, constructors, methods and static methods.
    for n in [
        "episode_seed",
        "BatchCore",
        "BatchCore.step",
        "TrackingCore.reset",
        "Belief.update",
        "EnvModel.build",
        "HomotopicModel.fit",
        "crossing_probabilities",
    ]:
        assert n in names, n
    assert len(names) > 40


def test_bad_ints_and_dtypes_are_invalid_argument_errors(instances):
    tried = 0
    for name, f in callables(instances):
        try:
            params = list(inspect.signature(f).parameters.values())
        except (TypeError, ValueError):
            pytest.fail(f"{name} has no signature")
        params = [
            p for p in params if p.kind is not p.VAR_POSITIONAL and p.kind is not p.VAR_KEYWORD
        ]
        for i, p in enumerate(params):
            for bad in BAD:
                args, kwargs = [], {}
                for j, q in enumerate(params):
                    v = bad if j == i else (q.default if q.default is not q.empty else bad)
                    if q.kind is q.KEYWORD_ONLY:
                        kwargs[q.name] = v
                    else:
                        args.append(v)
                tried += 1
                try:
                    f(*args, **kwargs)
                except InternalError as e:  # pragma: no cover - the failure message
                    pytest.fail(f"{name}({p.name}={bad!r}): internal error {e}")
                except HigEnvError:
                    pass
                except Exception as e:  # noqa: BLE001 - any other class is the failure
                    pytest.fail(f"{name}({p.name}={bad!r}): {type(e).__name__}: {e}")
    assert tried > 200


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda c: _core.episode_seed(-1, 0), r"episode_seed: argument 'seed' = -1: out of range"),
        (lambda c: _core.episode_seed(0, 2**64), r"argument 'index' = 18446744073709551616"),
        (lambda c: _core.BatchCore(c["EnvModel"], -2), r"argument 'num_envs' = -2"),
        (lambda c: c["TrackingCore"].reset(-5, None, np.zeros(3, np.float32)), r"'seed' = -5"),
        (lambda c: c["Belief"].marginal(-1), r"t = -1 is out of range"),
        (
            lambda c: _core.crossing_probabilities(np.zeros(4, np.int64), np.eye(4), 0.0, 0.0),
            r"argument 'mean' = an array of dtype int64 and shape \(4,\): type mismatch",
        ),
        (
            lambda c: c["TrackingCore"].reset(0, None, np.zeros(3)),
            r"argument 'out' = an array of dtype float64",
        ),
        (lambda c: _core.Scene.builtin(3), r"Scene.builtin: argument 'name' = 3"),
        (lambda c: _core.Belief("model"), r"argument 'model' = 'model'"),
    ],
)
def test_messages_name_the_argument_and_value(instances, call, message):
    with pytest.raises(InvalidArgumentError, match=message) as e:
        call(instances)
    assert isinstance(e.value, ValueError)
    assert isinstance(e.value.__cause__, (OverflowError, TypeError)) or e.value.__cause__ is None


def test_wrong_number_of_arguments_stays_a_type_error():
    with pytest.raises(TypeError, match="missing 1 required positional argument"):
        _core.episode_seed(1)


@pytest.mark.parametrize("x", [("a", "b"), b"ab", "ab", (True, 0.0), [0.0, None], 5])
def test_belief_update_refuses_what_is_not_a_pair_of_numbers(instances, x):
    with pytest.raises(InvalidArgumentError, match=r"^x must be a sequence of real numbers, got "):
        instances["Belief"].copy().update(x, 1)
    with pytest.raises(InvalidArgumentError, match=r"^z must be a sequence of real numbers, got "):
        instances["Belief"].copy().update((0.0, 0.0), 1, x)


def test_a_number_argument_given_a_string_is_named():
    trajectories = np.zeros((4, 20, 2))
    with pytest.raises(InvalidArgumentError, match=r"argument 'tol' = 'x': must be real number"):
        _core.HomotopicModel.fit(trajectories, [[1]] * 4, "sim3", tol="x")


def test_multi_core_reset_names_a_negative_target(instances):
    core = _core.MultiCore(instances["EnvModel"], 1, 2)
    out = np.zeros((1, core.obs_len), np.float32)
    with pytest.raises(InvalidArgumentError, match=r"argument 'targets' = \[-1, 0\]"):
        core.reset(0, [-1, 0], out)
    core.reset(0, [0, 1], out)  # still usable
    assert core.targets == [0, 1]
