"""``ipp-gym train``: one entry point for both kinds of learned policy.

A single-UAV config (``type: ppo|sac|a2c|td3``) goes to
:func:`ipp_gym.agents.rl_train.train_single`, a team config (``type: ppo_team``) to
:func:`ipp_gym.agents.rl_team.train_team`. The dispatch lives here, above both, so that the
team trainer can build on the single-UAV machinery without the two importing each other.
"""

from __future__ import annotations

import os
from typing import Any, Callable

from ipp_gym.agents.rl import TeamTrainSettings
from ipp_gym.agents.rl_team import train_team
from ipp_gym.agents.rl_train import load_train_settings, train_single

__all__ = ["train"]


def train(config: str | os.PathLike[str] | Any, output_dir: str | os.PathLike[str] | None = None,
          total_timesteps: int | None = None, progress_bar: bool | None = None,
          log: Callable[[str], None] | None = None) -> dict:
    """Train the policy of agent config ``config`` (name, path or AgentConfig); the
    arguments are :func:`~ipp_gym.agents.rl_train.train_single`'s. Returns the summary
    written to ``<out>/train.json``."""
    cfg, _, ts = load_train_settings(config)
    trainer = train_team if isinstance(ts, TeamTrainSettings) else train_single
    return trainer(cfg, output_dir, total_timesteps, progress_bar, log)
