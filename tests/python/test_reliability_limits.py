"""Sizes checked against memory, vector envs that refuse ``step`` before ``reset``, action-mode
checks in the core, model saves that never collide or replace what they must not, and FIFOs
refused before they are opened."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import warnings

import numpy as np
import pytest

from hig_env import _core
from hig_env.envs.tracking import HomotopicTrackingEnv
from hig_env.envs.vector import HomotopicTrackingVectorEnv
from hig_env.errors import (
    DataFormatError,
    FileAccessError,
    InvalidActionError,
    InvalidArgumentError,
    ResetNeededError,
    SyntheticDataWarning,
)

# Synthetic fallbacks warn (SyntheticDataWarning); these tests load synthetic data on purpose.
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

KW = {"scene": "sim3", "t_len": 12}


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        yield


def _sb3():
    return pytest.importorskip("hig_env.sb3", reason="stable-baselines3 is not installed")


@pytest.mark.parametrize("n", [2**40, 10**7])
def test_huge_num_envs_is_a_clear_error_in_a_subprocess(n):
    # In a child process: before the check this aborted (exit 134) or ate all memory.
    code = (
        "import warnings; warnings.simplefilter('ignore')\n"
        "from hig_env.envs.vector import HomotopicTrackingVectorEnv\n"
        "from hig_env.errors import InvalidArgumentError\n"
        "try:\n"
        f"    HomotopicTrackingVectorEnv(num_envs={n}, scene='sim3', t_len=12)\n"
        "except InvalidArgumentError as e:\n"
        "    print('ERR', e)\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.startswith("ERR") and "num_envs" in r.stdout, r.stdout
    assert "per env" in r.stdout and "available" in r.stdout, r.stdout


def test_sb3_vec_env_huge_num_envs_is_invalid_argument():
    sb3 = _sb3()
    with pytest.raises(InvalidArgumentError, match="num_envs"):
        sb3.HigVecEnv(num_envs=2**40, **KW)


def test_vector_step_before_reset_is_refused():
    env = HomotopicTrackingVectorEnv(num_envs=3, **KW)
    with pytest.raises(ResetNeededError):
        env.step(np.array([9, 9, 9]))
    env.reset(seed=0)
    env.step(np.array([9, 9, 9]))
    core = _core.BatchCore(env.model, 2)
    obs = np.zeros((2, env.model.obs_len), np.float32)
    bufs = [np.zeros(2), np.zeros(2, bool), np.zeros(2, bool), np.zeros(2, bool)]
    with pytest.raises(ResetNeededError):
        core.step(np.array([9, 9]), np.zeros(2, np.uint64), obs, *bufs)


def test_sb3_step_before_reset_is_refused():
    sb3 = _sb3()
    env = sb3.HigVecEnv(num_envs=2, **KW)
    with pytest.raises(ResetNeededError):
        env.step(np.array([9, 9]))


def test_sb3_rewards_are_float64_and_keep_huge_costs_finite():
    sb3 = _sb3()
    env = sb3.HigVecEnv(num_envs=2, measurement_cost=1e12, **KW)  # the largest cost
    env.reset()
    _, rewards, _, _ = env.step(np.array([9, 9]))
    assert rewards.dtype == np.float64
    assert np.isfinite(rewards).all() and (rewards < -1e11).all(), rewards
    with pytest.raises(InvalidArgumentError, match="measurement_cost"):
        sb3.HigVecEnv(num_envs=2, measurement_cost=1e39, **KW)


def test_core_refuses_the_other_action_mode():
    env = HomotopicTrackingEnv(**KW)
    env.reset(seed=0)
    core = env.core
    out = np.zeros(env.model.obs_len, np.float32)
    for a in ([np.nan, 0, 0], [0.5, 0.0, 1.0]):
        with pytest.raises(InvalidActionError, match="action_mode"):
            core.step_continuous(np.array(a, np.float32), out)
    assert core.status()[0] == 0
    cont = HomotopicTrackingEnv(action_mode="continuous", **KW)
    cont.reset(seed=0)
    with pytest.raises(InvalidActionError, match="action_mode"):
        cont.core.step_discrete(9, out)
    with pytest.raises(InvalidActionError):
        cont.core.step_continuous(np.array([np.nan, 0, 0], np.float32), out)


@pytest.fixture(scope="module")
def model():
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(size=(30, 6, 2)), axis=1)
    return _core.HomotopicModel.fit(x, [(1,)] * 15 + [(-1,)] * 15, "sim3")


def test_threads_saving_one_path_never_collide(model, tmp_path):
    p = tmp_path / "m.model"
    errors: list[BaseException] = []

    def save() -> None:
        try:
            for _ in range(20):
                model.save(str(p))
        except BaseException as e:  # noqa: BLE001 - collected for the assert
            errors.append(e)

    threads = [threading.Thread(target=save) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert _core.HomotopicModel.load(str(p)).means.shape == model.means.shape
    assert sorted(os.listdir(tmp_path)) == ["m.model"], "temporary files left"


def test_failed_save_leaves_no_temporary_and_read_only_is_refused(model, tmp_path):
    p = tmp_path / "m.model"
    model.save(str(p))
    before = p.read_bytes()
    p.chmod(0o444)
    with pytest.raises(FileAccessError, match="read-only"):
        model.save(str(p))
    assert p.read_bytes() == before
    (tmp_path / "dir.model").mkdir()
    with pytest.raises(FileAccessError):
        model.save(str(tmp_path / "dir.model"))
    assert sorted(os.listdir(tmp_path)) == ["dir.model", "m.model"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_fifos_are_refused_before_opening(model, tmp_path):
    fifo = tmp_path / "m.model"
    os.mkfifo(fifo)
    with pytest.raises(FileAccessError, match="FIFO"):
        _core.HomotopicModel.load(str(fifo))
    with pytest.raises(FileAccessError, match="FIFO"):
        model.save(str(fifo))
    data = tmp_path / "data"
    data.mkdir()
    (data / "a.csv").write_text("0.0,1,0.0,0.0,0,0\n0.4,1,1.0,0.0,0,0\n")
    os.mkfifo(data / "b.csv")
    from hig_env import datasets

    with pytest.raises(FileAccessError, match="FIFO"):
        datasets.load("thor", data_dir=data, cache=False)


def test_header_line_and_empty_file_in_a_data_folder_name_the_file(tmp_path):
    from hig_env import datasets

    d = tmp_path / "atc"
    d.mkdir()
    row = "1351040400.991,9551000,-22.174,2.548,0.781,1.971\n"
    (d / "a.csv").write_text(row * 3)
    (d / "b.csv").write_text("time,id,x,y,v,angle\n" + row)
    with pytest.raises(DataFormatError, match="b.csv: line 1: a header line") as e:
        datasets.load("atc", data_dir=d, cache=False)
    assert e.value.file.endswith("b.csv") and e.value.line == 1
    (d / "b.csv").write_text("")
    with pytest.raises(DataFormatError, match="b.csv: line 1: the file is empty"):
        datasets.load("atc", data_dir=d, cache=False)
