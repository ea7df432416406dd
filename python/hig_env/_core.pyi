"""Type stubs of the compiled core ``hig_env._core``."""

import os
from collections.abc import Callable, Sequence
from typing import Any, Literal, TypedDict

import numpy as np
import numpy.typing as npt

__version__: str
GAINS: list[str]
HYBRID_WEIGHT: float
TRAJECTORY_WEIGHT: float
TRAJECTORY_COST: float
#: Number of discrete actions (``Discrete(18)``).
N_ACTIONS: int
#: Number of moves: stay and 8 headings.
N_MOVES: int

def action_table() -> list[tuple[int, int, bool, float | None]]:
    """``(action, move, sense, heading in degrees or None)`` for every discrete action,
    ``action = move + 9 * sense``."""

def encode_action(move: int, sense: bool) -> int: ...
def nearest_heading(dx: float, dy: float, min_len: float = 0.0) -> int: ...
def check_action(action: Any, continuous: bool, agent: str | None = None) -> Any:
    """The action as the core steps with it: an int (discrete) or float32 of shape (3,)
    (continuous); ``InvalidActionError`` naming the value (and the agent) otherwise."""

def check_actions(actions: Any, n: int, continuous: bool) -> npt.NDArray[Any]:
    """A batch's actions as the batched core steps with them: int64 ``(n,)`` or float32
    ``(n, 3)``; ``InvalidActionError`` naming the first bad env otherwise."""

class Scene:
    @staticmethod
    def builtin(name: str) -> Scene: ...
    @staticmethod
    def names() -> list[str]: ...
    @property
    def name(self) -> str: ...
    @property
    def n_obstacles(self) -> int: ...
    @property
    def boundary(self) -> npt.NDArray[np.float64]: ...
    @property
    def obstacles(self) -> list[npt.NDArray[np.float64]]: ...
    @property
    def representative_points(self) -> npt.NDArray[np.float64]: ...
    @property
    def rays(self) -> npt.NDArray[np.float64]: ...
    @property
    def grid_x(self) -> npt.NDArray[np.float64]: ...
    @property
    def grid_y(self) -> npt.NDArray[np.float64]: ...
    @property
    def grid_mask(self) -> npt.NDArray[np.bool_]: ...
    @property
    def bounds(self) -> tuple[float, float, float, float]: ...
    @property
    def workspace(self) -> tuple[float, float, float, float]: ...
    def signature(self, path: npt.NDArray[np.float64], reduced: bool = True) -> list[int]: ...
    def is_free(self, x: float, y: float) -> bool: ...
    def obstacle_at(self, x: float, y: float) -> int | None: ...
    def distance_to_boundary(self, x: float, y: float) -> float: ...
    def distance_to_obstacles(self, x: float, y: float) -> float: ...

def format_word(letters: list[int]) -> str: ...
def parse_word(text: str) -> list[int]: ...
def load_dataset(
    scene: str | Scene,
    *,
    data_dir: str | None = None,
    test_data_dir: str | None = None,
    seed: int = 0,
    t_len: int | None = None,
    include_empty: bool = False,
    min_class_count: int | None = None,
    max_train_per_class: int | None = None,
    max_test_per_class: int | None = None,
    test_fraction: float | None = None,
    resampling: str | None = None,
    cache: bool | str | os.PathLike[str] | None = None,
) -> tuple[dict[str, object], dict[str, object]]: ...
def load_implicit_crowds(
    scenario: str,
    output: str,
    *,
    seed: int = 0,
    t_len: int | None = None,
    include_empty: bool = False,
    min_class_count: int | None = None,
    max_train_per_class: int | None = None,
    max_test_per_class: int | None = None,
    test_fraction: float | None = None,
    resampling: str | None = None,
) -> tuple[dict[str, object], dict[str, object]]: ...

class _Plan(TypedDict):
    first: tuple[float, float, int]
    path: list[tuple[float, float, int]]
    value: float
    first_cell: int
    path_cells: list[int]
    iterations: int

def plan_heatcube(
    values: npt.NDArray[np.float64],
    cells: npt.NDArray[np.float64],
    t_first: int,
    robot: tuple[float, float],
    t_now: int,
    planner: Literal["mcts", "exact"] = "mcts",
    iterations: int = 5000,
    threshold: float = 0.8,
    kappa: float = 1.0,
    speed: float = 1.0,
    seed: int = 0,
    variant: Literal["tuned", "paper"] = "tuned",
    rollout_epsilon: float | None = None,
) -> _Plan | None: ...
def heatcube_nodes(
    values: npt.NDArray[np.float64],
    cells: npt.NDArray[np.float64],
    t_first: int,
    threshold: float = 0.8,
) -> dict[str, npt.NDArray[np.float64] | npt.NDArray[np.int64]]: ...

class _SelectionCandidate(TypedDict):
    n_components: int
    ridge: float
    cv_loglik: float
    cv_coverage: float

# One class's model selection ("class" is a keyword, hence the functional form).
_ClassSelection = TypedDict(
    "_ClassSelection",
    {
        "class": tuple[int, ...],
        "n_tracks": int,
        "method": str,
        "n_components": int,
        "ridge": float,
        "ridge_abs": float,
        "folds": int,
        "candidates": list[_SelectionCandidate],
    },
)

class _ShrinkageCandidate(TypedDict):
    alpha: float
    ridge: float
    tail_weight: float
    tail_scale: float
    cv_loglik: float

class _Shrinkage(TypedDict):
    selected: bool
    alpha: float
    ridge: float
    tail_weight: float
    tail_scale: float
    folds: int
    candidates: list[_ShrinkageCandidate]

class HomotopicModel:
    @staticmethod
    def fit(
        trajectories: npt.NDArray[np.float64],
        labels: list[tuple[int, ...]],
        scene: str,
        n_components: int | str | None = None,
        reg_covar: float | str | None = None,
        seed: int = 0,
        reg_relative: bool = True,
        tol: float = 1e-3,
        max_iter: int = 100,
        cache: bool | str | os.PathLike[str] | None = None,
        shrinkage: float | str | None = None,
    ) -> HomotopicModel: ...
    def save(self, path: str | os.PathLike[str]) -> None: ...
    @staticmethod
    def load(path: str | os.PathLike[str]) -> HomotopicModel: ...
    @property
    def scene(self) -> str: ...
    @property
    def t_len(self) -> int: ...
    @property
    def classes(self) -> list[tuple[int, ...]]: ...
    @property
    def total_components(self) -> int: ...
    @property
    def selection(self) -> list[_ClassSelection]: ...
    @property
    def shrinkage(self) -> _Shrinkage: ...
    def log_likelihood(self, trajectories: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    @property
    def component_class(self) -> npt.NDArray[np.int64]: ...
    @property
    def weights(self) -> npt.NDArray[np.float64]: ...
    @property
    def weights_in_class(self) -> npt.NDArray[np.float64]: ...
    @property
    def class_prior(self) -> npt.NDArray[np.float64]: ...
    @property
    def ridges(self) -> npt.NDArray[np.float64]: ...
    @property
    def means(self) -> npt.NDArray[np.float64]: ...
    def covariances(self) -> npt.NDArray[np.float64]: ...
    def word_probability(self, letters: list[int] | tuple[int, ...]) -> float: ...
    @property
    def sensor(self) -> dict[str, float | str]: ...

class Belief:
    def __init__(self, model: HomotopicModel) -> None: ...
    def update(
        self,
        x: tuple[float, float] | npt.ArrayLike,
        t: int,
        z: tuple[float, float] | npt.ArrayLike | None = None,
    ) -> dict[str, object]: ...
    def reset(self) -> None: ...
    def copy(self) -> Belief: ...
    def __copy__(self) -> Belief: ...
    @property
    def weights(self) -> npt.NDArray[np.float64]: ...
    @property
    def log_weights(self) -> npt.NDArray[np.float64]: ...
    @property
    def weight_terms(self) -> dict[str, npt.NDArray[np.float64]]: ...
    @property
    def homotopic_belief(self) -> npt.NDArray[np.float64]: ...
    @property
    def class_belief(self) -> npt.NDArray[np.float64]: ...
    @property
    def rho(self) -> tuple[int, ...]: ...
    @property
    def ood(self) -> bool: ...
    @property
    def n_measurements(self) -> int: ...
    @property
    def n_detections(self) -> int: ...
    @property
    def detections(self) -> list[tuple[int, tuple[float, float]]]: ...
    def gammas(self, k: int) -> npt.NDArray[np.float64]: ...
    def marginal(self, t: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def joint(self, t: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def heatcube(
        self, kind: str = "homotopic", t_now: int | None = None
    ) -> tuple[npt.NDArray[np.float64], int]: ...
    def posterior_means(self) -> npt.NDArray[np.float64]: ...
    def posterior_covariances(self) -> npt.NDArray[np.float64]: ...

def fit_gaussian_mixture(
    x: npt.NDArray[np.float64],
    n_components: int,
    ridge: float = 1e-6,
    seed: int = 0,
    tol: float = 1e-3,
    max_iter: int = 100,
) -> dict[str, object]: ...
def crossing_probabilities(
    mean: npt.NDArray[np.float64],
    cov: npt.NDArray[np.float64],
    x: float,
    y0: float,
    top: float = ...,
) -> tuple[float, float]: ...
def cache_dir() -> str | None: ...

class EnvModel:
    @staticmethod
    def build(
        scene: Scene,
        classes: list[list[int]],
        train_trajectories: npt.NDArray[np.float64],
        train_class_index: npt.NDArray[np.int64],
        split_trajectories: npt.NDArray[np.float64],
        split_class_index: npt.NDArray[np.int64],
        source: str | None,
        *,
        cache: bool | str | os.PathLike[str] | None = None,
        reward_mode: str = "homotopic",
        measurement_cost: float = 0.0,
        action_mode: str = "discrete",
        gain_map: bool = True,
        n_components: int | str | None = None,
        reg_covar: float | str | None = None,
        model_seed: int = 0,
        node_map: bool = False,
        class_view: str = "index",
    ) -> EnvModel: ...
    @property
    def homotopic_model(self) -> HomotopicModel: ...
    @property
    def cache_path(self) -> str | None: ...
    @property
    def model_cached(self) -> bool: ...
    def calibration(
        self,
        trajectory: int,
        measurements: list[tuple[int, tuple[float, float], tuple[float, float] | None]],
        seed: int = 0,
    ) -> dict[str, float]: ...
    @property
    def obs_len(self) -> int: ...
    def obs_fields(
        self,
    ) -> list[tuple[str, int, int, npt.NDArray[np.float32], npt.NDArray[np.float32]]]: ...
    @property
    def t_len(self) -> int: ...
    @property
    def n_trajectories(self) -> int: ...
    @property
    def total_components(self) -> int: ...
    @property
    def class_names(self) -> list[str]: ...
    @property
    def component_classes(self) -> list[int]: ...
    @property
    def scene(self) -> Scene: ...
    @property
    def action_mode(self) -> str: ...
    @property
    def reward_mode(self) -> str: ...
    @property
    def robot_speed(self) -> float: ...
    @property
    def workspace(self) -> tuple[float, float, float, float]: ...
    @property
    def sensor_range(self) -> float: ...
    def trajectories(self) -> npt.NDArray[np.float64]: ...
    def prepare_ground_truth(self) -> None: ...

class TrackingCore:
    def __init__(self, model: EnvModel) -> None: ...
    def reset(
        self, seed: int, trajectory: int | None, out: npt.NDArray[np.float32]
    ) -> tuple[int, bool, int, bool, int]: ...
    def step_discrete(
        self, a: int, out: npt.NDArray[np.float32]
    ) -> tuple[float, bool, int, bool, int, bool, int]: ...
    def step_continuous(
        self, a: npt.NDArray[np.float32], out: npt.NDArray[np.float32]
    ) -> tuple[float, bool, int, bool, int, bool, int]: ...
    def status(self) -> tuple[int, bool, int, bool, int]: ...
    @property
    def observe(self) -> bool: ...
    def set_observe(self, on: bool) -> None: ...
    @property
    def episode_seed(self) -> int: ...
    @property
    def trajectory_index(self) -> int: ...
    @property
    def true_signature(self) -> str: ...
    @property
    def t(self) -> int: ...
    @property
    def robot(self) -> tuple[float, float]: ...
    def trajectory(self) -> npt.NDArray[np.float64]: ...
    def measurements(
        self,
    ) -> list[tuple[int, tuple[float, float], tuple[float, float] | None]]: ...
    def metrics(self) -> dict[str, float | bool | int]: ...
    def displacement_errors(self) -> npt.NDArray[np.float64]: ...
    def action_mask(self) -> npt.NDArray[np.bool_]: ...
    def gain_map(self) -> npt.NDArray[np.float64]: ...
    def weights(self) -> npt.NDArray[np.float64]: ...
    def class_belief(self) -> npt.NDArray[np.float64]: ...
    def homotopic_belief(self) -> npt.NDArray[np.float64]: ...
    @property
    def rho(self) -> str: ...
    def component_means(self, c: int) -> npt.NDArray[np.float64]: ...
    def plan(
        self,
        gain: str = "homotopic",
        planner: str = "mcts",
        iterations: int = 5000,
        seed: int = 0,
        threshold: float = 0.8,
    ) -> tuple[float, float, int, float] | None: ...
    def plan_on_view(
        self,
        gain: str = "homotopic",
        planner: str = "mcts",
        iterations: int = 5000,
        seed: int = 0,
        threshold: float = 0.8,
    ) -> tuple[float, float, int, float] | None: ...

def reference_episode(
    model: EnvModel,
    seed: int,
    trajectory: int,
    gain: str = "homotopic",
    planner: str = "mcts",
    iterations: int = 5000,
    plan_seed: int = 0,
    threshold: float = 0.8,
) -> dict[str, Any]: ...

class MultiCore:
    def __init__(
        self, model: EnvModel, n_robots: int, n_targets: int, reward: str = "team"
    ) -> None: ...
    def reset(self, seed: int, targets: list[int] | None, out: npt.NDArray[np.float32]) -> None: ...
    def step_discrete(
        self,
        actions: npt.NDArray[np.int64],
        out: npt.NDArray[np.float32],
        rewards: npt.NDArray[np.float64],
    ) -> bool: ...
    def step_continuous(
        self,
        actions: npt.NDArray[np.float32],
        out: npt.NDArray[np.float32],
        rewards: npt.NDArray[np.float64],
    ) -> bool: ...
    @property
    def obs_len(self) -> int: ...
    def obs_fields(
        self,
    ) -> list[tuple[str, int, int, npt.NDArray[np.float32], npt.NDArray[np.float32]]]: ...
    @property
    def n_robots(self) -> int: ...
    @property
    def n_targets(self) -> int: ...
    @property
    def t(self) -> int: ...
    @property
    def episode_seed(self) -> int: ...
    @property
    def robots(self) -> list[tuple[float, float]]: ...
    @property
    def targets(self) -> list[int]: ...
    def own_rewards(self) -> npt.NDArray[np.float64]: ...
    def measurements(
        self, j: int
    ) -> list[tuple[int, tuple[float, float], tuple[float, float] | None]]: ...
    def metrics(self, j: int) -> dict[str, float | bool | int]: ...
    def class_belief(self, j: int) -> npt.NDArray[np.float64]: ...
    def gain_map(self) -> npt.NDArray[np.float64]: ...
    def plan(
        self,
        gain: str = "homotopic",
        planner: str = "mcts",
        iterations: int = 5000,
        seed: int = 0,
        threshold: float = 0.8,
        coordinated: bool = True,
        floor: float = 0.1,
    ) -> list[tuple[float, float, int, float] | None]: ...
    def plan_keep(
        self,
        gain: str = "homotopic",
        planner: str = "mcts",
        iterations: int = 5000,
        seed: int = 0,
        threshold: float = 0.8,
        keep_floor: float = 0.0,
        unseen: float = 4.0,
        coordinated: bool = True,
    ) -> list[tuple[float, float, int, float] | None]: ...

class MultiBatchCore:
    def __init__(
        self,
        model: EnvModel,
        n_robots: int,
        n_targets: int,
        num_envs: int,
        reward: str = "team",
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    def reset(self, seeds: npt.NDArray[np.uint64], out: npt.NDArray[np.float32]) -> None: ...
    def step_discrete(
        self,
        actions: npt.NDArray[np.int64],
        seeds: npt.NDArray[np.uint64],
        out: npt.NDArray[np.float32],
        rewards: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        final_obs: npt.NDArray[np.float32],
    ) -> None: ...
    def step_continuous(
        self,
        actions: npt.NDArray[np.float32],
        seeds: npt.NDArray[np.uint64],
        out: npt.NDArray[np.float32],
        rewards: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        final_obs: npt.NDArray[np.float32],
    ) -> None: ...
    def metrics(self, i: int, j: int) -> dict[str, float | bool | int]: ...
    def finished_metrics(self, i: int) -> list[dict[str, float | bool | int]]: ...

class BatchCore:
    def __init__(
        self,
        model: EnvModel,
        num_envs: int,
        autoreset: str = "next_step",
        max_episode_steps: int | None = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    def reset(
        self,
        seeds: npt.NDArray[np.uint64],
        obs: npt.NDArray[np.float32],
        trajectories: list[int | None] | None = None,
        mask: npt.NDArray[np.bool_] | None = None,
    ) -> None: ...
    def step(
        self,
        actions: npt.NDArray[np.int64] | npt.NDArray[np.float32],
        seeds: npt.NDArray[np.uint64],
        obs: npt.NDArray[np.float32],
        rewards: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        truncated: npt.NDArray[np.bool_],
        reset: npt.NDArray[np.bool_],
        final_obs: npt.NDArray[np.float32] | None = None,
    ) -> None: ...
    def status(
        self,
    ) -> tuple[
        npt.NDArray[np.int64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.int64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.int64],
    ]: ...
    def true_signature(self, i: int) -> str: ...
    def trajectory_index(self, i: int) -> int: ...
    def episode_seed(self, i: int) -> int: ...
    def metrics(self, i: int) -> dict[str, float | bool | int]: ...
    def action_masks(self) -> npt.NDArray[np.bool_]: ...
    @property
    def heap_bytes_per_env(self) -> int: ...
    def metrics_batch(
        self, mask: npt.NDArray[np.bool_]
    ) -> tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.int64],
    ]: ...

def generate_synthetic(
    scene_name: str,
    seed: int,
    n_walkers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cache: bool = True,
) -> list[tuple[str, npt.NDArray[np.float64], npt.NDArray[np.float64]]]: ...
def synthetic_cache_path(
    scene_name: str, seed: int, n_walkers: int | None = None
) -> str | None: ...
def synthetic_cache_status(scene_name: str, seed: int, n_walkers: int | None = None) -> str: ...
def synthetic_config(
    scene_name: str, n_walkers: int | None = None
) -> tuple[float, int, int, int, str]: ...
def run_episodes(
    model: HomotopicModel,
    trajectories: npt.NDArray[np.float64],
    indices: list[int] | None = None,
    *,
    gain: str = "homotopic",
    planner: str = "mcts",
    iterations: int = 5000,
    threshold: float = 0.8,
    seed: int = 0,
    compare: list[str] = ...,
    ground_truth: bool = True,
    calibration: bool = True,
    detection: str | None = None,
    sensor_range: float | None = None,
    max_replans: int | None = None,
    speed: float = 1.0,
) -> list[dict[str, object]]: ...
def in_predictive_region(
    weights: npt.NDArray[np.float64],
    means: npt.NDArray[np.float64],
    covariances: npt.NDArray[np.float64],
    points: npt.NDArray[np.float64],
    level: float = 0.95,
    samples: int = 1000,
    seed: int = 0,
) -> npt.NDArray[np.bool_]: ...
def episode_seed(seed: int, index: int) -> int: ...
def summarize(
    *,
    success: Sequence[bool],
    n_measurements: Sequence[int],
    n_detections: Sequence[int],
    ade: Sequence[float],
    wall_time: Sequence[float],
    class_correct: Sequence[bool],
    weight_kld: Sequence[float] | None = None,
    ret: Sequence[float] | None = None,
    coverage_pairs: Sequence[int] | None = None,
    coverage_map_inside: Sequence[int] | None = None,
    coverage_mix_inside: Sequence[int] | None = None,
    pred_loglik: Sequence[float] | None = None,
) -> dict[str, float]: ...
def summary_columns() -> list[dict[str, str | float | int]]: ...
def parameters_table() -> list[dict[str, Any]]: ...
def check_parameter(name: str, value: object, argument: str | None = None) -> Any: ...
def format_summary(
    rows: Sequence[tuple[str, dict[str, float | None]]],
    label: str = "method",
    markdown: bool = False,
) -> str: ...

# Self-test of the panic guard (for the test suite): always raises
# hig_env.errors.InternalError, never PanicException.
def _force_internal_error() -> None: ...
