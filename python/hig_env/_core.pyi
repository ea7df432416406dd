"""Type stubs of the compiled core ``hig_env._core``."""

import os
from typing import Literal, TypedDict

import numpy as np
import numpy.typing as npt

__version__: str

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
    cache: str | None = None,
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

class HomotopicModel:
    @staticmethod
    def fit(
        trajectories: npt.NDArray[np.float64],
        labels: list[tuple[int, ...]],
        scene: str,
        n_components: int | None = None,
        reg_covar: float = 1e-6,
        seed: int = 0,
        reg_relative: bool = True,
        tol: float = 1e-3,
        max_iter: int = 100,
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
    def n_components(self) -> int: ...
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
    reg_covar: float = 1e-6,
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
    detection: str | None = None,
    sensor_range: float | None = None,
    max_replans: int | None = None,
    speed: float = 1.0,
) -> list[dict[str, object]]: ...
def episode_seed(seed: int, index: int) -> int: ...
