"""plan_heatcube / heatcube_nodes against NumPy oracles written here."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import hig_env
from hig_env.errors import InvalidArgumentError


def oracle_nodes(values, cells, t_first, threshold):
    """(cell, x, y, t, value) rows kept at `threshold` of the maximum, by time then cell."""
    m = values.max() if values.size else 0.0
    if m <= 0:
        return []
    out = []
    for j, n in zip(*np.nonzero((values > 0) & (values >= threshold * m)), strict=True):
        out.append((int(n), cells[n, 0], cells[n, 1], t_first + int(j), values[j, n] / m))
    return sorted(out, key=lambda r: (r[3], r[0]))


def reachable(a, ta, b, tb, speed=1.0):
    return tb > ta and np.hypot(b[0] - a[0], b[1] - a[1]) <= speed * (tb - ta) + 1e-9


def oracle_best(nodes, robot, t_now, speed=1.0):
    """Brute force over all time-ordered subsets (small node sets only)."""
    best = 0.0
    for k in range(1, len(nodes) + 1):
        for combo in itertools.combinations(nodes, k):
            at, t, total, ok = robot, t_now, 0.0, True
            for _, x, y, tn, v in combo:
                if not reachable(at, t, (x, y), tn, speed):
                    ok = False
                    break
                at, t, total = (x, y), tn, total + v
            if ok:
                best = max(best, total)
    return best


def random_cube(rng, n_times, n_cells, side):
    cells = rng.uniform(0.0, side, size=(n_cells, 2))
    values = rng.uniform(0.0, 1.0, size=(n_times, n_cells)) ** 3
    return values, cells


def feasible(path, robot, t_now, speed=1.0):
    at, t = robot, t_now
    for x, y, tn in path:
        if not reachable(at, t, (x, y), tn, speed):
            return False
        at, t = (x, y), tn
    return True


def test_nodes_match_numpy_thresholding():
    rng = np.random.default_rng(0)
    for threshold in (0.0, 0.5, 0.8, 1.0):
        values, cells = random_cube(rng, 7, 9, 10.0)
        values[2, 3] = 0.0
        got = hig_env.heatcube_nodes(values, cells, 4, threshold=threshold)
        want = oracle_nodes(values, cells, 4, threshold)
        assert len(got["t"]) == len(want)
        assert got["cell"].tolist() == [r[0] for r in want]
        assert got["t"].tolist() == [r[3] for r in want]
        np.testing.assert_allclose(got["x"], [r[1] for r in want])
        np.testing.assert_allclose(got["y"], [r[2] for r in want])
        np.testing.assert_allclose(got["value"], [r[4] for r in want], rtol=1e-15)


@pytest.mark.parametrize("planner", ["exact", "mcts"])
def test_plans_reach_the_brute_force_optimum_on_small_cubes(planner):
    rng = np.random.default_rng(1)
    for _ in range(25):
        values, cells = random_cube(rng, 5, 4, 6.0)
        robot = tuple(rng.uniform(0.0, 6.0, size=2))
        nodes = oracle_nodes(values, cells, 1, 0.5)
        assert len(nodes) <= 14
        best = oracle_best(nodes, robot, 0)
        plan = hig_env.plan_heatcube(values, cells, 1, robot, 0, planner=planner, threshold=0.5)
        if plan is None:
            assert best == 0.0
            continue
        assert plan["first"] == plan["path"][0]
        assert feasible(plan["path"], robot, 0)
        kept = {(r[1], r[2], r[3]): r[4] for r in nodes}
        assert plan["value"] == pytest.approx(sum(kept[p] for p in plan["path"]), abs=1e-12)
        assert plan["value"] == pytest.approx(best, abs=1e-9)
        assert plan["iterations"] == (5000 if planner == "mcts" else 0)


def test_atc_grid_mcts_close_to_exact_and_seeded():
    scene = hig_env.Scene.builtin("atc")
    gx, gy = np.meshgrid(scene.grid_x, scene.grid_y)
    mask = scene.grid_mask
    cells = np.column_stack([gx[mask], gy[mask]])
    assert cells.shape == (96, 2)
    rng = np.random.default_rng(3)
    ratios = []
    for _ in range(10):
        t = np.arange(1, 99)[:, None]
        c = cells[rng.integers(len(cells))]
        tc, w = rng.uniform(10, 90), rng.uniform(5, 20)
        d2 = ((cells - c) ** 2).sum(axis=1)[None, :]
        values = np.exp(-d2 / 50.0) * np.exp(-((t - tc) ** 2) / (2 * w * w))
        robot = tuple(cells[rng.integers(len(cells))])
        ex = hig_env.plan_heatcube(values, cells, 1, robot, 0, planner="exact")
        mc = hig_env.plan_heatcube(values, cells, 1, robot, 0, seed=5)
        paper = hig_env.plan_heatcube(values, cells, 1, robot, 0, variant="paper", seed=5)
        if ex is None:
            assert mc is None and paper is None
            continue
        assert mc["value"] <= ex["value"] + 1e-9
        assert paper["value"] <= ex["value"] + 1e-9
        assert feasible(mc["path"], robot, 0) and feasible(paper["path"], robot, 0)
        again = hig_env.plan_heatcube(values, cells, 1, robot, 0, variant="paper", seed=5)
        assert again == paper
        ratios.append(mc["value"] / ex["value"])
    assert ratios and np.mean(ratios) >= 0.95


def test_nothing_reachable_and_past_nodes():
    values = np.array([[0.0, 1.0]])
    cells = np.array([[0.0, 0.0], [50.0, 0.0]])
    assert hig_env.plan_heatcube(values, cells, 1, (0.0, 0.0), 0) is None
    # nodes at the robot's time or earlier are never visited
    assert hig_env.plan_heatcube(values, cells, 1, (50.0, 0.0), 1, planner="exact") is None
    plan = hig_env.plan_heatcube(values, cells, 1, (50.0, 0.0), 0, planner="exact")
    assert plan["first"] == (50.0, 0.0, 1) and plan["first_cell"] == 1


def test_speed_changes_reachability():
    values = np.array([[0.0, 0.0], [0.0, 1.0]])
    cells = np.array([[0.0, 0.0], [3.0, 0.0]])
    assert hig_env.plan_heatcube(values, cells, 1, (0.0, 0.0), 0, planner="exact") is None
    plan = hig_env.plan_heatcube(values, cells, 1, (0.0, 0.0), 0, planner="exact", speed=1.5)
    assert plan["first"] == (3.0, 0.0, 2)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"values": np.ones((3, 2))},
        {"values": np.array([[np.nan, 1.0, 1.0]])},
        {"values": -np.ones((2, 3))},
        {"planner": "greedy"},
        {"variant": "fancy"},
        {"iterations": 0},
        {"threshold": 1.5},
        {"speed": 0.0},
        {"kappa": -1.0},
        {"rollout_epsilon": 2.0},
        {"cells": np.zeros((3, 3))},
        {"robot": (np.inf, 0.0)},
    ],
)
def test_bad_arguments_raise_invalid_argument(kwargs):
    args = {
        "values": np.ones((2, 3)),
        "cells": np.zeros((3, 2)),
        "t_first": 1,
        "robot": (0.0, 0.0),
        "t_now": 0,
    }
    args.update(kwargs)
    with pytest.raises(InvalidArgumentError):
        hig_env.plan_heatcube(**args)
