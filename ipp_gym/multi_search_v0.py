"""Multi-UAV search as a PettingZoo environment (``multi_search_v0``).

``parallel_env(**kwargs)`` gives the :class:`~ipp_gym.envs.multi.MultiSearchEnv`
(a ``ParallelEnv``); ``env(**kwargs)`` the same as an AEC env through PettingZoo's
``parallel_to_aec``. Keyword arguments: ``scenario``, ``n_uavs``, ``n_waypoints``,
``overrides``, ``start_spacing_m``, ``render_mode``.
"""

from __future__ import annotations

from ipp_gym.envs.multi import MultiSearchEnv

__all__ = ["parallel_env", "env", "raw_env", "MultiSearchEnv"]


def parallel_env(**kwargs) -> MultiSearchEnv:
    return MultiSearchEnv(**kwargs)


def raw_env(**kwargs):
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs):
    from pettingzoo.utils import wrappers

    e = raw_env(**kwargs)
    return wrappers.OrderEnforcingWrapper(e)
