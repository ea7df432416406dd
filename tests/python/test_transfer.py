"""The observation that transfers: the ranked class view (``class_view="ranked"``) against a
NumPy oracle on the index view of the same episode, its fixed layout on every dataset of a
scene, what a policy file records of its observation's meaning, the refusal of a policy whose
slots mean other things here, and the bench's ``--learned auto`` leaving such a policy out."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from hig_env.errors import InvalidArgumentError, SyntheticDataWarning
from hig_env.mlp import MLPPolicy, MLPWeights, load_weights, packaged_policies
from hig_env.observer import meaning_difference, observation_meaning
from hig_env.policies import RandomPolicy, run_episode

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

SIM3 = "HomotopicTracking-Sim3-v0"
ATC = "HomotopicTracking-ATC-v0"
R = 4


def make(env_id: str = SIM3, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(env_id, **kw)


def _ranked_oracle(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The ranked fields computed by NumPy from the index view's fields."""
    cb, hb, w = (
        np.asarray(obs[k], np.float64) for k in ("class_belief", "homotopic_belief", "weights")
    )
    order = np.lexsort((np.arange(cb.size), -cb))[:R]  # largest first, ties to the lower index
    worder = np.lexsort((np.arange(w.size), -w))[:R]
    out = {}
    for key, v, idx in (
        ("class_rank", cb, order),
        ("homotopic_rank", hb, order),
        ("weight_rank", w, worder),
    ):
        full = np.zeros(R)
        full[: idx.size] = v[idx]
        out[key] = full
    return out


@pytest.mark.parametrize("env_id", [SIM3, ATC])
def test_ranked_fields_are_the_index_views_sorted(env_id):
    """Step an index-view env and a ranked-view env with the same actions on the same episode:
    the ranked fields equal the NumPy ranking of the index fields, every other field is equal."""
    a = make(env_id, split="test", t_len=40)
    b = make(env_id, split="test", t_len=40, class_view="ranked")
    assert set(b.observation_space.spaces) == (
        set(a.observation_space.spaces) - {"class_belief", "homotopic_belief", "weights"}
    ) | {"class_rank", "homotopic_rank", "weight_rank"}
    oa, _ = a.reset(seed=3, options={"trajectory": 2})
    ob, _ = b.reset(seed=3, options={"trajectory": 2})
    rng = np.random.default_rng(0)
    for step in range(39):
        assert b.observation_space.contains(ob), step
        want = _ranked_oracle(oa)
        for k, v in want.items():
            np.testing.assert_allclose(ob[k], v, atol=1e-6, err_msg=f"{k} at step {step}")
        for k in ob:
            if k in oa:
                np.testing.assert_array_equal(ob[k], oa[k], err_msg=k)
        action = int(rng.integers(18))
        oa, ra, ta, _, ia = a.step(action)
        ob, rb, tb, _, ib = b.step(action)
        assert ra == rb and ta == tb and ia["ade"] == ib["ade"]
        if ta:
            break


def test_the_ranked_view_passes_the_checker_and_has_one_layout_per_scene():
    from gymnasium.utils.env_checker import check_env

    env = make(SIM3, class_view="ranked", t_len=20)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped, skip_render_check=True)
    # Another component count and class list of the same scene: the same layout.
    other = make(SIM3, class_view="ranked", t_len=20, n_components=2, include_empty=True)
    assert observation_meaning(env) == observation_meaning(other)
    assert "classes" not in observation_meaning(env)
    idx = make(SIM3, t_len=20)
    assert observation_meaning(idx)["classes"] == list(idx.unwrapped.model.class_names)
    with pytest.raises(InvalidArgumentError, match="class_view"):
        make(SIM3, class_view="sorted")


def _policy(env: gym.Env, env_id: str, env_kwargs: dict) -> MLPWeights:
    n = gym.spaces.flatdim(env.observation_space)
    rng = np.random.default_rng(1)
    layers = [(rng.normal(size=(18, n)) * 0.1, np.zeros(18))]
    meta = {
        "activation": "tanh",
        "env_id": env_id,
        "env_kwargs": {**env_kwargs, "obs_mode": "flat"},
        "observation": observation_meaning(env),
    }
    return MLPWeights(layers, meta)


def test_a_policy_whose_class_slots_mean_other_classes_is_refused_by_meaning():
    """Same scene, the same fields and lengths, the classes in another slot order: refused,
    naming the first slot that differs; a changed component layout too."""
    env = make(SIM3, split="test", t_len=30)
    w = _policy(env, SIM3, {"t_len": 30})
    assert meaning_difference(w.meta["observation"], env) is None
    classes = w.meta["observation"]["classes"]
    assert len(classes) >= 2
    w.meta["observation"] = {**w.meta["observation"], "classes": classes[::-1]}
    why = meaning_difference(w.meta["observation"], env)
    assert why is not None and "class slot 0" in why and classes[-1] in why, why
    with pytest.raises(InvalidArgumentError, match="means something else here: class slot 0"):
        MLPPolicy(env, w)
    comps = list(observation_meaning(env)["component_classes"])
    moved = {**observation_meaning(env), "component_classes": comps[1:] + comps[:1]}
    if moved["component_classes"] != comps:
        assert "component slot" in meaning_difference(moved, env)
    other_scene = {**observation_meaning(env), "scene": "sim4"}
    assert "scene 'sim4'" in meaning_difference(other_scene, env)


def test_a_ranked_policy_plays_every_class_list_of_its_scene():
    ra = make(SIM3, split="test", t_len=30, class_view="ranked")
    rb = make(SIM3, split="test", t_len=30, class_view="ranked", include_empty=True)
    assert len(ra.unwrapped.model.class_names) != len(rb.unwrapped.model.class_names)
    wr = _policy(ra, SIM3, {"t_len": 30, "class_view": "ranked"})
    assert meaning_difference(wr.meta["observation"], rb) is None
    for env in (ra, rb):
        _, info = run_episode(env, MLPPolicy(env, wr), seed=0, options={"trajectory": 0})
        assert info["n_measurements"] >= 1


def test_synthetic_and_real_atc_index_views_differ_the_ranked_views_agree(shared_data):
    """The real ATC data's class list is not the synthetic data's: a policy of the index view
    trained on synthetic ATC is refused on real ATC by meaning; the ranked view is the same."""
    real = str(shared_data / "atc")
    syn = make(ATC, split="test")
    rel = make(ATC, split="test", data_dir=real)
    assert rel.unwrapped.data_source == "real"
    w = _policy(syn, ATC, {})
    why = meaning_difference(w.meta["observation"], rel)
    assert why is not None and "slot" in why, why
    with pytest.raises(InvalidArgumentError, match="means something else"):
        MLPPolicy(rel, w)
    syn_r = make(ATC, split="test", class_view="ranked")
    rel_r = make(ATC, split="test", data_dir=real, class_view="ranked")
    assert observation_meaning(syn_r) == observation_meaning(rel_r)


def test_a_network_with_the_wrong_action_count_is_refused_before_playing():
    env = make(SIM3, split="test", t_len=20)
    n = gym.spaces.flatdim(env.observation_space)
    w = MLPWeights([(np.zeros((5, n)), np.zeros(5))], {"activation": "tanh", "env_id": SIM3})
    with pytest.raises(InvalidArgumentError, match="5 action logits"):
        MLPPolicy(env, w)


def test_auto_learned_policies_that_cannot_play_are_left_out_with_one_line():
    """The default ``learned=None`` never fails the run: the packaged ATC policy (trained
    without the empty class) on a bench with it is left out with one note naming it and why;
    the planner rows run."""
    from hig_env.bench import run_bench

    notes: list[str] = []
    res = run_bench(
        ATC,
        ["random"],
        1,
        env_kwargs={"include_empty": True, "t_len": 30},
        learned=None,
        workers=1,
        progress=False,
        note=notes.append,
    )
    assert list(res.records) == ["random"]
    assert len(notes) >= 1 and all("left out" in n for n in notes)
    assert any("'dagger-atc'" in n for n in notes), notes
    # Given by name, the same policy still fails the run.
    with pytest.raises(InvalidArgumentError):
        run_bench(
            ATC,
            ["random"],
            1,
            env_kwargs={"include_empty": True, "t_len": 30},
            learned=["dagger-atc"],
            progress=False,
        )


def test_random_policy_still_plays_a_ranked_env():
    env = make(SIM3, split="test", t_len=20, class_view="ranked")
    _, info = run_episode(env, RandomPolicy(env, seed=0), seed=1, options={"trajectory": 0})
    assert 1 <= info["n_measurements"] <= 20


def test_bench_on_real_atc_hours_runs_with_the_default_learned_rows(shared_data, tmp_path, capsys):
    """``bench --data-dir <real hours> --test-data-dir <other hours>`` with the default
    ``--learned auto`` exits 0: every packaged ATC policy either plays (its observation means
    the same on the real data) or is left out with one line naming it."""
    from hig_env.__main__ import main
    from hig_env.atc_hours import hour_files, link_folder

    day = shared_data / "atc" / "online-mod_1hz_20121024"
    train = link_folder(hour_files(day, [9, 10]), tmp_path / "train" / "atc")
    test = link_folder(hour_files(day, [13]), tmp_path / "test" / "atc")
    out = tmp_path / "run"
    argv = ["bench", "--data-dir", str(train.parent), "--test-data-dir", str(test.parent)]
    argv += ["--episodes", "2", "--policies", "random", "--workers", "1", "--out", str(out)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    table = (out / "table.txt").read_text()
    atc = [n for n, p in packaged_policies().items() if "atc" in n]
    for name in atc:
        assert f"{name}-det" in table or f"left out the packaged policy '{name}'" in err, name
    views = {n: load_weights(packaged_policies()[n]).meta["env_kwargs"] for n in atc}
    ranked = [n for n in atc if views[n].get("class_view") == "ranked"]
    for name in ranked:  # a ranked policy always plays real data of its scene
        assert f"{name}-det" in table, (name, err)
