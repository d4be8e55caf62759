"""Multi-UAV search with the obstacles found in flight (``multi_search_unknown_v0``, issue 30).

:mod:`ipp_gym.multi_search_v0` on ``procedural_search_unknown``: the buildings and people of
the procedural task are drawn per seed, and at take-off the team knows only the field's
bounds. Every UAV's range sensor scans on its own schedule into one **shared** log-odds voxel
map (:class:`ipp_gym.perception.KnownMap`; ``env.known_map``), and every UAV plans on it
(``planning_context(agent).world`` is the team's :class:`~ipp_gym.perception.KnownWorld`,
unknown space counted as occupied); the env's physics keeps the true world. Each UAV's
observation shows the shared map at its own height (the image's third channel: 0 free,
128 unknown, 255 occupied). Nothing is pinned. Keyword arguments as
:func:`ipp_gym.multi_search_v0.parallel_env`.
"""

from __future__ import annotations

from ipp_gym.envs.multi import MultiSearchEnv
from ipp_gym.multi_search_v0 import factories

__all__ = ["parallel_env", "env", "raw_env", "MultiSearchEnv", "DEFAULTS"]

#: the defaults this module's factories add (a keyword argument overrides them):
#: multi_search_v0's learnable ones on the procedural task with the obstacles found in flight
DEFAULTS = {"scenario": "procedural_search_unknown", "contact": "stop", "reward": "normalised", "blas_threads": 1}

parallel_env, raw_env, env = factories(DEFAULTS)
