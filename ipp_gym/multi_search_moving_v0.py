"""Multi-UAV search for people who walk (``multi_search_moving_v0``, issue 30).

:mod:`ipp_gym.multi_search_v0` on ``people_scattered_moving``: the seven people of
people_scattered walk at 0.5 m/s and the team's shared GP map forgets (τ 2.4 s; the scenario's
header and docs/architecture.md, "People who move"). The env's clock is the team's: every
UAV's shots are read against the truth at their time and fused in time order. It flies the
scenarios as they are now (the object-level detector): nothing is pinned. Keyword arguments
as :func:`ipp_gym.multi_search_v0.parallel_env`.
"""

from __future__ import annotations

from ipp_gym.envs.multi import MultiSearchEnv
from ipp_gym.multi_search_v0 import factories

__all__ = ["parallel_env", "env", "raw_env", "MultiSearchEnv", "DEFAULTS"]

#: the defaults this module's factories add (a keyword argument overrides them): multi_search_v0's
#: learnable ones on the moving scenario, without its pre-detector pin
DEFAULTS = {"scenario": "people_scattered_moving", "contact": "stop", "reward": "normalised", "blas_threads": 1}


parallel_env, raw_env, env = factories(DEFAULTS)
