"""The registered ids' entry point: the tracking env inside :class:`EpisodeEnd`."""

from __future__ import annotations

from copy import deepcopy
from typing import Any, SupportsFloat

import gymnasium as gym
from gymnasium.envs.registration import EnvSpec, WrapperSpec

__all__ = ["EpisodeEnd", "episode_end_spec", "make_tracking_env"]


class EpisodeEnd(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """The step limit of the registered ids, which follows ``t_len``.

    Truncates at ``max_episode_steps`` steps (None: the env's T, ``t_len``; an episode
    terminates after T - 1 steps, so this limit is a safety net, as ``TimeLimit``'s is), and
    reports it as ``env.spec.max_episode_steps`` unless an inner ``TimeLimit`` is tighter.

    The end-of-episode metrics (``ade``, ``weight_kld``, ``success``, ``n_measurements``,
    ``n_detections``) need no wrapper: the env puts those of the episode so far in every
    ``info``, so the last ``info`` holds them whichever limit ends the episode (this one,
    a ``TimeLimit`` of ``gymnasium.make(id, max_episode_steps=n)`` or one anywhere else).
    """

    def __init__(self, env: gym.Env[Any, Any], max_episode_steps: int | None = None) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, max_episode_steps=max_episode_steps)
        gym.Wrapper.__init__(self, env)
        base = env.unwrapped
        if not hasattr(base, "core") or not hasattr(base, "model"):
            raise TypeError("EpisodeEnd wraps hig_env tracking envs only")
        if max_episode_steps is None:
            limit = int(base.model.t_len)
        elif isinstance(max_episode_steps, int) and not isinstance(max_episode_steps, bool):
            limit = max_episode_steps
        else:
            raise TypeError(f"max_episode_steps must be an int or None, got {max_episode_steps!r}")
        if limit < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {limit}")
        self.max_episode_steps = limit
        self._elapsed = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        self._elapsed = 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._elapsed += 1
        if self._elapsed >= self.max_episode_steps:
            truncated = True
        return obs, reward, terminated, truncated, info

    @property
    def spec(self) -> EnvSpec | None:  # type: ignore[override]
        """The inner spec with this wrapper added and ``max_episode_steps`` the effective
        limit (the smaller of an inner ``TimeLimit``'s and this one's)."""
        if self._cached_spec is not None:
            return self._cached_spec
        inner = self.env.spec
        if inner is None:
            return None
        spec = deepcopy(inner)
        spec.additional_wrappers = (*spec.additional_wrappers, episode_end_spec(self._limit_arg))
        if spec.max_episode_steps is None or spec.max_episode_steps > self.max_episode_steps:
            spec.max_episode_steps = self.max_episode_steps
        self._cached_spec = spec
        return spec

    @property
    def _limit_arg(self) -> int | None:
        return self._saved_kwargs["max_episode_steps"]


def episode_end_spec(max_episode_steps: int | None = None) -> WrapperSpec:
    """The ``WrapperSpec`` of :class:`EpisodeEnd` (for ``gymnasium.register``)."""
    return WrapperSpec(
        name="EpisodeEnd",
        entry_point="hig_env.envs.wrappers:EpisodeEnd",
        kwargs={"max_episode_steps": max_episode_steps},
    )


def make_tracking_env(**kwargs: Any) -> EpisodeEnd:
    """``EpisodeEnd(HomotopicTrackingEnv(**kwargs))``: the entry point of the registered ids."""
    from .tracking import HomotopicTrackingEnv

    return EpisodeEnd(HomotopicTrackingEnv(**kwargs))


# ``gymnasium.make`` reads the entry point's render modes from its ``metadata``.
make_tracking_env.metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 8}  # type: ignore[attr-defined]
