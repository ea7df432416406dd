"""A learned policy's own observation: the episode of a tracking env replayed in a twin env built
with the observation settings the policy was trained with.

Some env arguments shape only what the agent observes (:data:`OBSERVATION_KWARGS`: the gain
map follows ``reward_mode``; ``gain_map``, ``node_map``, ``class_view`` and ``obs_mode`` add or
lay out fields),
others the episodes themselves (:data:`EPISODE_KWARGS`: the scene, the trajectories, the model,
the actions). A policy trained with other observation settings than the env it is evaluated in
plays through an :class:`Observer`: a twin env with the evaluated env's episode settings and the
policy's observation settings, started on the same episode (the core's episode seed and
trajectory, :meth:`hig_env.envs.HomotopicTrackingEnv.start_episode`) and stepped with the same
actions. Every draw of an episode is a function of its seed and time step, and the belief does not
depend on the observation settings, so the twin's episode is the evaluated one; the evaluated
env's reward, and so every policy's return, is unchanged. Episode settings that differ are
refused, naming each.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym

from .errors import InvalidArgumentError, SyntheticDataWarning

__all__ = [
    "EPISODE_KWARGS",
    "OBSERVATION_KWARGS",
    "Observer",
    "OwnObservation",
    "meaning_difference",
    "observation_meaning",
    "observation_overrides",
]

#: Env arguments that change only the observation.
OBSERVATION_KWARGS = ("reward_mode", "gain_map", "node_map", "class_view", "obs_mode")
#: Env arguments that change the episodes (a policy is evaluated only where they agree).
EPISODE_KWARGS = (
    "scene",
    "t_len",
    "include_empty",
    "action_mode",
    "n_components",
    "reg_covar",
    "seed_dataset",
)


def observation_meaning(env: gym.Env) -> dict[str, Any]:
    """What every slot of ``env``'s flat observation means, as a policy file records it: the
    scene, the fields (name and length, in flat order) and, for the class-indexed fields of
    ``class_view="index"``, the class of every slot (``classes``: the class words in slot order;
    ``component_classes``: the class index of every ``weights`` slot). The ranked view's fields
    mean the same on every dataset of the scene, so it records no class list."""
    model: Any = env.unwrapped.model  # type: ignore[attr-defined]
    fields = [[str(name), int(n)] for name, _, n, _, _ in model.obs_fields()]
    out: dict[str, Any] = {"scene": str(model.scene.name), "fields": fields}
    names = {name for name, _ in fields}
    if "class_belief" in names or "homotopic_belief" in names:
        out["classes"] = [str(c) for c in model.class_names]
    if "weights" in names:
        out["component_classes"] = [int(c) for c in model.component_classes]
    return out


def meaning_difference(trained: dict[str, Any], env: gym.Env) -> str | None:
    """How the observation a policy was trained on (``trained``, an
    :func:`observation_meaning`) differs from ``env``'s, in one sentence; None when every slot
    means the same."""
    own = observation_meaning(env)
    if trained.get("scene") != own["scene"]:
        return f"it was trained on scene {trained.get('scene')!r}, the env is {own['scene']!r}"
    t_fields = [tuple(f) for f in trained.get("fields", [])]
    o_fields = [tuple(f) for f in own["fields"]]
    if t_fields != o_fields:
        extra = [f"{n} ({k})" for n, k in t_fields if (n, k) not in o_fields]
        missing = [f"{n} ({k})" for n, k in o_fields if (n, k) not in t_fields]
        parts = []
        if extra:
            parts.append("the policy reads " + ", ".join(extra) + " that the env does not give")
        if missing:
            parts.append("the env gives " + ", ".join(missing) + " that the policy does not read")
        return "; ".join(parts) or "its fields are in another order"
    for key, what in (("classes", "class"), ("component_classes", "component")):
        t, o = trained.get(key), own.get(key)
        if t is None and o is None:
            continue
        if t is None or o is None or list(t) != list(o):
            t, o = list(t or []), list(o or [])
            pairs = enumerate(zip(t, o, strict=False))  # the shorter list's slots
            i = next((i for i, (a, b) in pairs if a != b), min(len(t), len(o)))
            a = t[i] if i < len(t) else "nothing"
            b = o[i] if i < len(o) else "nothing"
            if key == "component_classes":
                a = f"class {a}" if i < len(t) else a
                b = f"class {b}" if i < len(o) else b
            return (
                f"{what} slot {i} means {a} in the policy's training data and {b} in this env "
                f"({len(t)} against {len(o)} {what} slots; class_view='ranked' observations "
                "mean the same on every dataset of a scene)"
            )
    return None


def _settings(env: gym.Env) -> Any:
    base = env.unwrapped
    if not hasattr(base, "settings"):
        raise InvalidArgumentError("learned policies need a hig_env tracking env")
    return base.settings


def observation_overrides(env: gym.Env, trained: dict[str, Any], who: str) -> dict[str, Any]:
    """The observation settings of ``trained`` (a policy's training env arguments) that differ
    from ``env``'s. Raises :class:`InvalidArgumentError` naming every episode setting in which
    they differ (``who`` names the policy in the message)."""
    s = _settings(env)
    defaults = {k: getattr(s, k) for k in (*EPISODE_KWARGS, *OBSERVATION_KWARGS)}
    bad = [
        f"{k} = {trained[k]!r} (the env has {defaults[k]!r})"
        for k in EPISODE_KWARGS
        if k in trained and trained[k] != defaults[k]
    ]
    if bad:
        raise InvalidArgumentError(
            f"{who} was trained on other episodes than this env's: " + "; ".join(bad)
        )
    return {k: trained[k] for k in OBSERVATION_KWARGS if k in trained and trained[k] != defaults[k]}


class Observer:
    """The twin env of ``env`` with the observation settings ``overrides`` (see the module
    docs). Call :meth:`reset` after every reset of ``env`` and :meth:`step` with every action
    given to it."""

    def __init__(self, env: gym.Env, overrides: dict[str, Any]) -> None:
        from .envs.tracking import HomotopicTrackingEnv

        s = _settings(env)
        kwargs = {k: getattr(s, k) for k in (*EPISODE_KWARGS, *OBSERVATION_KWARGS)}
        kwargs.update(
            data_dir=s.data_dir,
            test_data_dir=s.test_data_dir,
            split=s.split,
            measurement_cost=s.measurement_cost,
        )
        kwargs.update(overrides)
        unwrapped: Any = env.unwrapped
        self.source = unwrapped.core
        with warnings.catch_warnings():
            # The source env has said where its data comes from; the twin's is the same.
            warnings.simplefilter("ignore", SyntheticDataWarning)
            self.twin = HomotopicTrackingEnv(**kwargs)
        self.obs: Any = None

    def reset(self) -> Any:
        """Reset the twin to the source env's episode; its first observation."""
        src = self.source
        self.obs, _ = self.twin.start_episode(int(src.episode_seed), int(src.trajectory_index))
        return self.obs

    def step(self, action: Any) -> Any:
        """Step the twin with the action the source env was stepped with; the observation."""
        self.obs, *_ = self.twin.step(action)
        if self.twin.core.t != self.source.t:
            raise InvalidArgumentError(
                f"the observer is at t = {self.twin.core.t}, its env at t = {self.source.t}: "
                "step it with every action of the env"
            )
        return self.obs


class OwnObservation:
    """What a learned policy reads in place of the env's observation: the env's own when the
    training observation settings ``trained`` agree with the env's, else the observation of an
    :class:`Observer` (stepped with the actions the policy returned, see :meth:`record`)."""

    def __init__(self, env: gym.Env, trained: dict[str, Any], who: str) -> None:
        overrides = observation_overrides(env, trained, who)
        overrides.pop("obs_mode", None)  # a policy lays out (flattens) observations itself
        self.observer = Observer(env, overrides) if overrides else None
        self._last: Any = None

    @property
    def reads_env_observation(self) -> bool:
        """Whether the env's own observation is read (no twin); a policy acting on its twin's
        lets the env skip writing its own (:attr:`hig_env.policies.Policy.reads_observation`)."""
        return self.observer is None

    def space(self, env: gym.Env) -> Any:
        """The observation space of what :meth:`__call__` returns in ``env``."""
        return (self.observer.twin if self.observer else env.unwrapped).observation_space

    def reset(self) -> None:
        """After every reset of the env."""
        self._last = None
        if self.observer is not None:
            self.observer.reset()

    def __call__(self, obs: Any) -> Any:
        """The observation to act on (``obs``: the env's)."""
        if self.observer is None:
            return obs
        return self.observer.obs if self._last is None else self.observer.step(self._last)

    def record(self, action: Any) -> Any:
        """Note the action given to the env; returns it."""
        self._last = action
        return action
