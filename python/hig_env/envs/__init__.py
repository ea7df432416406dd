"""Gymnasium environments of hig_env: the single env and its batched vector form."""

from __future__ import annotations

from .tracking import HomotopicTrackingEnv
from .vector import HomotopicTrackingVectorEnv
from .wrappers import EpisodeEnd

__all__ = ["EpisodeEnd", "HomotopicTrackingEnv", "HomotopicTrackingVectorEnv"]
