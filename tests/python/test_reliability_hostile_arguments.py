"""Hostile arguments: ints of any size, strings and bytes for numbers, NaN, None and wrong
containers get the project's :class:`InvalidArgumentError` naming the argument, never a
``TypeError`` from NumPy nor a silent coercion; a property test throws generated hostile values
at every parameter of the checked public callables."""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hig_env import datasets, synthetic
from hig_env.errors import HigEnvError, InvalidArgumentError, SyntheticDataWarning
from hig_env.experiment import run_experiment
from hig_env.policies import GreedyPolicy, MCTSPolicy, RandomPolicy

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

ENV = "HomotopicTracking-Sim3-v0"


@pytest.fixture(scope="module")
def env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(ENV, t_len=12)


def refused(name: str, fn, *args, **kwargs) -> None:
    with pytest.raises(InvalidArgumentError, match=name):
        fn(*args, **kwargs)


# -- each listed case its own test ------------------------------------------------------


@pytest.mark.parametrize("cost", [10**12, 2**70, 10**400, -(2**70)])
def test_measurement_cost_of_any_int_size(cost):
    if cost == 10**12:  # the largest cost is a cost
        env = gym.make(ENV, t_len=12, measurement_cost=cost)
        assert env.unwrapped.settings.measurement_cost == float(10**12)
    else:  # above it, the returns would overflow
        refused("measurement_cost", gym.make, ENV, t_len=12, measurement_cost=cost)


def test_reg_covar_of_any_int_size():
    refused("reg_covar", gym.make, ENV, t_len=12, reg_covar=10**400)
    refused("reg_covar", gym.make, ENV, t_len=12, reg_covar="1e-6")


def test_data_dir_of_the_wrong_type():
    for v in (5, b"/tmp", ["/tmp"]):
        refused("data_dir", gym.make, ENV, data_dir=v)
        refused("data_dir", datasets.load, "sim3", data_dir=v)


@pytest.mark.parametrize("value", [float("nan"), "10", b"10", 2.5, None, True, 0, 2**70])
def test_mcts_iterations(env, value):
    refused("iterations", MCTSPolicy, env, iterations=value)


@pytest.mark.parametrize("value", ["x", "0.5", b"0.5", float("nan"), 1.5, None])
def test_threshold_of_run_experiment_and_policies(env, value):
    refused("threshold", run_experiment, "sim3", threshold=value)
    refused("threshold", MCTSPolicy, env, threshold=value)
    refused("sense_threshold", GreedyPolicy, env, sense_threshold=value)


@pytest.mark.parametrize("value", ["0", b"0", 0.0, -1, 2**64, True])
def test_seed_strings_and_sizes(env, value):
    refused("seed", MCTSPolicy, env, seed=value)
    refused("seed", run_experiment, "sim3", seed=value)
    refused("seed", datasets.load, "sim3", seed=value)
    refused("seed", synthetic.generate, "sim3", seed=value)


def test_greedy_policy_of_a_string():
    refused("env must be a hig_env tracking env", GreedyPolicy, "x")
    refused("env must be a hig_env tracking env", RandomPolicy, None)


@pytest.mark.parametrize("value", ["0.2", b"0.2", float("nan"), [0.2], True])
def test_test_fraction_is_not_coerced(value):
    refused("test_fraction", datasets.load, "sim3", test_fraction=value)


def test_synthetic_generate_names_seed_not_scene():
    with pytest.raises(InvalidArgumentError) as e:
        synthetic.generate("sim3", seed="0")
    assert "seed" in str(e.value) and "scene" not in str(e.value)


# -- the property test --------------------------------------------------------------------

#: Values no integer parameter takes: non-ints of every kind and ints beyond 64 bits or < 0.
BAD_INT = st.one_of(
    st.text(max_size=8),
    st.binary(max_size=8),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.lists(st.integers(0, 3), max_size=2),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=1),
    st.integers(max_value=-1),
    st.integers(min_value=2**64),
)
#: Values no number parameter takes: non-numbers, NaN, infinities and ints beyond floats.
BAD_NUMBER = st.one_of(
    st.text(max_size=8),
    st.binary(max_size=8),
    st.just(float("nan")),
    st.just(float("inf")),
    st.just(float("-inf")),
    st.booleans(),
    st.none(),
    st.lists(st.floats(0, 1), max_size=2),
    st.integers(min_value=2**1024),
    st.integers(max_value=-(2**1024)),
)
#: Values no path parameter takes.
BAD_PATH = st.one_of(
    st.integers(), st.floats(), st.binary(max_size=8), st.lists(st.text(max_size=3), max_size=2)
)


def _targets(env):
    """``(name of the argument, strategy, call)``: every checked parameter of the public
    callables, each called with one hostile value and the rest valid."""
    return [
        ("iterations", BAD_INT, lambda v: MCTSPolicy(env, iterations=v)),
        ("seed", BAD_INT, lambda v: MCTSPolicy(env, seed=v)),
        ("threshold", BAD_NUMBER, lambda v: MCTSPolicy(env, threshold=v)),
        ("sense_threshold", BAD_NUMBER, lambda v: GreedyPolicy(env, sense_threshold=v)),
        ("min_gain", BAD_NUMBER, lambda v: GreedyPolicy(env, min_gain=v)),
        ("seed", BAD_INT, lambda v: RandomPolicy(env, seed=v)),
        ("seed", BAD_INT, lambda v: datasets.load("sim3", seed=v)),
        ("t_len", BAD_INT, lambda v: datasets.load("sim3", t_len=v)),
        ("min_class_count", BAD_INT, lambda v: datasets.load("sim3", min_class_count=v)),
        (
            "test_fraction",
            BAD_NUMBER.filter(lambda v: v is not None),  # None: the default
            lambda v: datasets.load("sim3", test_fraction=v),
        ),
        ("data_dir", BAD_PATH, lambda v: datasets.load("sim3", data_dir=v)),
        ("iterations", BAD_INT, lambda v: run_experiment("sim3", iterations=v)),
        ("seed", BAD_INT, lambda v: run_experiment("sim3", seed=v)),
        ("threshold", BAD_NUMBER, lambda v: run_experiment("sim3", threshold=v)),
        ("seed", BAD_INT, lambda v: synthetic.generate("sim3", seed=v)),
        ("n_walkers", BAD_INT, lambda v: synthetic.generate("sim3", n_walkers=v)),
        ("measurement_cost", BAD_NUMBER, lambda v: gym.make(ENV, measurement_cost=v)),
        ("data_dir", BAD_PATH, lambda v: gym.make(ENV, data_dir=v)),
    ]


N_TARGETS = 18
EXAMPLES = 2200  # in all, every CI run


@pytest.mark.parametrize("k", range(N_TARGETS))
def test_hostile_values_get_the_project_error_naming_the_argument(env, k):
    name, strategy, call = _targets(env)[k]

    @settings(
        max_examples=EXAMPLES // N_TARGETS + 1,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )
    @given(strategy)
    def check(value):
        try:
            call(value)
        except HigEnvError as e:
            assert isinstance(e, InvalidArgumentError), repr(e)
            assert name in str(e), (name, value, str(e))
        else:
            pytest.fail(f"{name} = {value!r} was accepted")

    check()


def test_the_target_table_is_complete(env):
    assert len(_targets(env)) == N_TARGETS
