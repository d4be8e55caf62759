"""ipp-gym: a benchmark for UAV target search by informative path planning.

The core (world, sensors, maps, metrics, scenarios, trajectories, objectives) is plain
numpy/scipy; only ``ipp_gym.envs`` knows Gymnasium. Importing the package registers the
environments (the one registration point):

==============================  ================================================  ===========
id                              scenario                                          waypoints
==============================  ================================================  ===========
``ipp_gym/Search-v0``           ``people_one_side`` (GP map, UCB acquisition)     2
``ipp_gym/SearchOG-v0``         ``people_one_side_og`` (occupancy grid, entropy)  2
``ipp_gym/SearchWaypoint-v0``   ``people_one_side``, one waypoint per action (RL) 1
``ipp_gym/SearchRandom-v0``     ``random_small_15`` (a new world every seed)      2
==============================  ================================================  ===========

Any of them takes ``scenario=``, ``n_waypoints=`` and ``overrides=`` in ``gymnasium.make``.
"""

__version__ = "0.1.0"

ENV_IDS = {
    "ipp_gym/Search-v0": {"scenario": "people_one_side", "n_waypoints": 2},
    "ipp_gym/SearchOG-v0": {"scenario": "people_one_side_og", "n_waypoints": 2},
    "ipp_gym/SearchWaypoint-v0": {"scenario": "people_one_side", "n_waypoints": 1},
    "ipp_gym/SearchRandom-v0": {"scenario": "random_small_15", "n_waypoints": 2},
}


def _register() -> None:
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # pragma: no cover - gymnasium is a core dependency
        return
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point="ipp_gym.envs.search:SearchEnv", kwargs=dict(kwargs))


_register()
