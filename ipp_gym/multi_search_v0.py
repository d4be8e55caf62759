"""Multi-UAV search as a PettingZoo environment (``multi_search_v0``).

``parallel_env(**kwargs)`` gives the :class:`~ipp_gym.envs.multi.MultiSearchEnv`
(a ``ParallelEnv``); ``env(**kwargs)`` the same as an AEC env through PettingZoo's
``parallel_to_aec``. Keyword arguments: ``scenario``, ``n_uavs``, ``n_waypoints``,
``overrides``, ``start_spacing_m``, ``max_cycles``, ``render_mode`` and the env options
(``contact``, ``contact_hover_s``, ``contact_penalty``, ``reward``, ``observation``,
``trace_info``, ``team_end``).

This is the entry point for MARL libraries, so its defaults are the learnable ones
(:data:`DEFAULTS`): ``contact="stop"`` (a contact cuts the leg and the team hovers; no UAV
ends before the others, as SuperSuit's vector envs need), ``reward="normalised"`` and
``blas_threads=1`` (the process's BLAS capped at one thread: MARL runs many envs and a
learner side by side). The
thesis's rule, a contact ends that UAV's episode, is ``contact="terminate"`` (the
:class:`MultiSearchEnv` class default, which the harness flies). For SuperSuit → SB3 pass
``observation="box"`` (one flat float32 vector per UAV)::

    import supersuit as ss
    from ipp_gym import multi_search_v0

    venv = ss.pettingzoo_env_to_vec_env_v1(multi_search_v0.parallel_env(observation="box"))
    venv = ss.concat_vec_envs_v1(venv, 1, num_cpus=0, base_class="stable_baselines3")
"""

from __future__ import annotations

from ipp_gym import PRE_DETECTOR_PIN
from ipp_gym.envs.multi import MultiSearchEnv

__all__ = ["parallel_env", "env", "raw_env", "MultiSearchEnv", "DEFAULTS", "factories"]

#: the defaults this module's factories add (a keyword argument overrides them)
#: (``scenario_pin``: this id predates the object-level detector and keeps the per-cell one
#: and the released code's height weighting, :data:`ipp_gym.PRE_DETECTOR_PIN`)
DEFAULTS = {"contact": "stop", "reward": "normalised", "blas_threads": 1, "scenario_pin": PRE_DETECTOR_PIN}


def factories(defaults: dict):
    """The three entry points of a PettingZoo module on :class:`MultiSearchEnv` with
    ``defaults`` (a keyword argument overrides them): ``(parallel_env, raw_env, env)``."""

    def parallel_env(**kwargs) -> MultiSearchEnv:
        return MultiSearchEnv(**{**defaults, **kwargs})

    def raw_env(**kwargs):
        return as_aec(parallel_env(**kwargs))

    def env(**kwargs):
        return order_enforced(raw_env(**kwargs))

    return parallel_env, raw_env, env


parallel_env, raw_env, env = factories(DEFAULTS)


def as_aec(parallel: MultiSearchEnv):
    """``parallel`` as an AEC env (PettingZoo's ``parallel_to_aec``)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel)


def order_enforced(aec):
    """``aec`` in PettingZoo's ``OrderEnforcingWrapper`` (what ``env()`` returns)."""
    from pettingzoo.utils import wrappers

    return wrappers.OrderEnforcingWrapper(aec)
