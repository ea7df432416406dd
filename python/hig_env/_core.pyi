"""Type stubs of the compiled core ``hig_env._core``."""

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
