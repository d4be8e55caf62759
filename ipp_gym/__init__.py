"""ipp-gym: a benchmark for UAV target search by informative path planning.

The core (world, sensors, maps, metrics, scenarios, trajectories, objectives) is plain
numpy/scipy; only ``ipp_gym.envs`` knows Gymnasium. Importing the package registers the
environments (the one registration point):

=================================  ================================================  =========
id                                 scenario                                          waypoints
=================================  ================================================  =========
``ipp_gym/Search-v0``              ``people_one_side`` (GP map, UCB acquisition)     2
``ipp_gym/SearchOG-v0``            ``people_one_side_og`` (occupancy grid, entropy)  2
``ipp_gym/SearchWaypoint-v0``      ``people_one_side``, one waypoint per action      1
``ipp_gym/SearchRandom-v0``        ``random_small_15`` (a new world every seed)      2
``ipp_gym/SearchSafe-v0``          ``people_one_side``, learnable (below)            1
``ipp_gym/SearchSafeOG-v0``        ``people_one_side_og``, learnable                 1
``ipp_gym/SearchSafeRandomPeople-v0`` ``people_random_side`` (people redrawn per seed) 1
``ipp_gym/SearchSafe-v1``          SearchSafe-v0 with a float32 GP covariance        1
``ipp_gym/SearchSafeRandomPeople-v1`` SearchSafeRandomPeople-v0, float32 covariance  1
``ipp_gym/Search-v1``              Search-v0 with the object-level detector          2
``ipp_gym/SearchOG-v1``            SearchOG-v0 with the object-level detector        2
``ipp_gym/SearchWaypoint-v1``      SearchWaypoint-v0 with the object-level detector  1
``ipp_gym/SearchRandom-v1``        SearchRandom-v0 with the object-level detector    2
``ipp_gym/SearchSafe-v2``          ``people_one_side``, the search reward (below)    1
``ipp_gym/SearchSafeOG-v1``        ``people_one_side_og``, the search reward         1
``ipp_gym/SearchSafeRandomPeople-v2`` ``people_random_side_v2``, the search reward  1
``ipp_gym/SearchSafeProcedural-v0`` ``procedural_search``: buildings and people      1
                                   drawn per seed, the search reward
``ipp_gym/SearchSafeProcedural-v1`` the same worlds; a contact ends the episode, x and   1
                                   y are a move from the UAV
``ipp_gym/SearchSafeProcedural-v2`` v1 on the learning map (:data:`LEARNING_MAP`:   1
                                   a GP on small local windows); learn on this
``ipp_gym/SearchMoving-v0``        ``people_scattered_moving``: the seven people     2
                                   walk (0.5 m/s), the GP map forgets (τ 2.4 s)
``ipp_gym/SearchSafeMoving-v0``    the same, learnable (SearchSafeProcedural-v1's    1
                                   options, float32 GP)
``ipp_gym/SearchUnknown-v0``       ``random_tall_15_unknown``: the obstacles found  2
                                   in flight (a range sensor, a voxel map)
``ipp_gym/SearchSafeUnknown-v0``   ``procedural_search_unknown``, learnable         1
                                   (SearchSafeProcedural-v1's options, float32 GP)
=================================  ================================================  =========

Every id registered before the object-level detector (``sensor.type: objects``, the
scenarios' default since issue 25) pins the per-cell detector and the released code's height
weighting N(h; 18 m, 7 m) over its scenario (the env option ``scenario_pin``), so it stays
what it was, bit for bit. The thesis's ``-v1`` ids fly the scenarios as they are now: the
object-level detector, eq. 5.8's weighting N(h; 10 m, 7 m). The learnable ids with the new
detector come with the search reward (issue 26): ``reward="search"`` pays people found
(1 each), costs false alarms (0.5 each) and contacts (0.5 each) and pays exploration (the
share of the prior's uncertainty removed, at most 0.5 an episode); a spent budget is
``terminated``; a leg is at least 1 m long (``min_leg_m``). docs/rewards.md has the terms,
their weights and why, the seed split (:data:`TRAIN_SEED_START`, :data:`TEST_SEEDS`) and the
version history; :mod:`ipp_gym.experiments.yardstick` measures simple policies on them.

The ``Search``, ``SearchOG``, ``SearchWaypoint`` and ``SearchRandom`` ids are the thesis's
env: a contact ends the episode, the reward is 5.1. The ``Safe`` ids are for learning: a
contact cuts the leg, the UAV hovers a second and flies on (``contact="stop"``), one waypoint
per action, and they cap their process's BLAS at one thread (``blas_threads=1``: vector envs
and a learner share the cores); ``SearchSafeProcedural-v1``, the one to learn on, is the
exception: a contact ends its episode, as in the thesis (why: docs/rewards.md), and its
action's x and y are a displacement from the UAV (``action_frame="relative"``). The search
ids (``SearchSafeProcedural-v1`` and ``-v0``, ``SearchSafe-v2``, ``SearchSafeOG-v1``,
``SearchSafeRandomPeople-v2``) pay the search
reward above; the older ``Safe`` ids pay the fraction of the prior's uncertainty removed
minus 0.05 per contact (``reward="normalised"``), which a blind flight earns as well as a
searching one, and stay for the training records of ``models/README.md``. Every id has fixed-shape infos
(Gymnasium's ``make_vec``, sync and async), ``info["is_success"]`` and
``max_episode_steps`` (:data:`MAX_EPISODE_STEPS`).

The ``-v1`` GP ids are the ``-v0`` ones with the GP map's covariance stored and updated in
float32 (``gp_dtype="float32"``): the same env to about six significant digits, with about
twice the throughput (the covariance downdate is a GP step's cost); the search GP ids are
float32 too. The ``-v0`` ids stay, bit for bit, for the training records of ``models/README.md``.

Any of them takes ``scenario=``, ``n_waypoints=``, ``overrides=`` and the env options
(``contact``, ``reward``, ``observation``, ``trace_info``, ...) in ``gymnasium.make``.
"""

__version__ = "0.1.0"

_SAFE = {"contact": "stop", "reward": "normalised", "blas_threads": 1}
#: What the ids registered before the object-level detector (issue 25) pin over their
#: scenario (the env option ``scenario_pin``): the per-cell detector drawn from the
#: chapter-3 fit, and the released code's height weighting N(h; 18 m, 7 m)
#: (tmplanner_continuous grid_map.cpp ``predictMapUpdate``). Their episodes stay bit for bit
#: what they were (the training records of models/README.md).
#: The learnable ids since issue 26: the search reward (people found, false alarms, the RSE
#: drop, contacts: :mod:`ipp_gym.envs.rewards`), a spent budget terminates the episode, and a
#: leg is at least 1 m long. A 1 m leg from rest to rest takes 3.3 s at the scenarios' reference
#: speed and acceleration (a 0.01 m one 0.1 s), so a 150 s budget ends within about 50 steps
#: whatever the policy does, well inside the 200-step TimeLimit. A longer minimum pushes the
#: short connecting legs of planners into buildings: with 4 m (the shipped PPO's ``min_leg_m``,
#: configs/agents/ppo.yaml) the coverage baseline touched buildings 5 times in 4 procedural
#: flights, with 1 m never (measured, issue 26).
_SEARCH = {"contact": "stop", "reward": "search", "blas_threads": 1, "budget_end": "terminated", "min_leg_m": 1.0}
#: SearchSafeProcedural-v1's options: the search ids' with the thesis's contact rule (a
#: contact ends the episode, with the reward's contact cost) and the relative action frame
#: (x, y a move from the UAV; :data:`ipp_gym.envs.search.ACTION_FRAMES`). Why (issue 26,
#: point 5; docs/rewards.md): SB3's default PPO on v0 drove its x mean to 3.8 (std 0.5),
#: outside the action box, where every sample clips to the same waypoint, so the env gives
#: that axis no learning signal; with absolute waypoints that is one fixed point of the
#: field, and with ``contact="stop"`` a policy pinned against a building there takes −0.5
#: every ~1 s step for the rest of the budget (138 contacts an episode, return −68).
_SEARCH_V1 = {**_SEARCH, "contact": "terminate", "action_frame": "relative"}
#: The learning map (issue 29): the GP belief on local windows (``local_gp``,
#: :mod:`ipp_gym.maps_local`: the dense map's prior, noise and Kalman update, on 8 x 8-cell
#: tiles each with a window 2 cells wider on every side, updated in float32) instead of the
#: dense 1,600 x 1,600 covariance, so an update costs what the cells a look reaches cost, not
#: the field. Chosen on
#: development seeds 10-15 of Fig. 6.11's planners among tiles of 6-12 cells and halos of 2-6
#: (docs/architecture.md, "The learning map"): the fastest whose mean final RSE stayed within
#: 2 % of the dense map's. ``python -m experiments.speed --only learning`` measures it on seeds
#: 0-3 (``learning_map_vs_dense_final_rse_ratio``).
LEARNING_MAP = {"map": {"type": "local_gp", "local_gp": {"tile_cells": 8, "halo_cells": 2, "dtype": "float32",
                                                         "compute": "float32"}}}
PRE_DETECTOR_PIN = {"sensor": {"type": "per_cell"}, "objective": {"height_weight": {"center_m": 18.0, "width_m": 7.0}}}
_PRE = {"scenario_pin": PRE_DETECTOR_PIN}

ENV_IDS = {
    "ipp_gym/Search-v0": {"scenario": "people_one_side", "n_waypoints": 2, **_PRE},
    "ipp_gym/SearchOG-v0": {"scenario": "people_one_side_og", "n_waypoints": 2, **_PRE},
    "ipp_gym/SearchWaypoint-v0": {"scenario": "people_one_side", "n_waypoints": 1, **_PRE},
    "ipp_gym/SearchRandom-v0": {"scenario": "random_small_15", "n_waypoints": 2, **_PRE},
    "ipp_gym/SearchSafe-v0": {"scenario": "people_one_side", "n_waypoints": 1, **_SAFE, **_PRE},
    "ipp_gym/SearchSafeOG-v0": {"scenario": "people_one_side_og", "n_waypoints": 1, **_SAFE, **_PRE},
    "ipp_gym/SearchSafeRandomPeople-v0": {"scenario": "people_random_side", "n_waypoints": 1, **_SAFE, **_PRE},
    "ipp_gym/SearchSafe-v1": {"scenario": "people_one_side", "n_waypoints": 1, **_SAFE, "gp_dtype": "float32",
                              **_PRE},
    "ipp_gym/SearchSafeRandomPeople-v1": {"scenario": "people_random_side", "n_waypoints": 1, **_SAFE,
                                          "gp_dtype": "float32", **_PRE},
    # the thesis's env with the object-level detector and eq. 5.8's height weighting (issue 25)
    "ipp_gym/Search-v1": {"scenario": "people_one_side", "n_waypoints": 2},
    "ipp_gym/SearchOG-v1": {"scenario": "people_one_side_og", "n_waypoints": 2},
    "ipp_gym/SearchWaypoint-v1": {"scenario": "people_one_side", "n_waypoints": 1},
    "ipp_gym/SearchRandom-v1": {"scenario": "random_small_15", "n_waypoints": 2},
    # the learnable ids with the search reward (issue 26); SearchSafeProcedural-v0 is the one to learn on
    "ipp_gym/SearchSafe-v2": {"scenario": "people_one_side", "n_waypoints": 1, **_SEARCH, "gp_dtype": "float32"},
    "ipp_gym/SearchSafeOG-v1": {"scenario": "people_one_side_og", "n_waypoints": 1, **_SEARCH},
    "ipp_gym/SearchSafeRandomPeople-v2": {"scenario": "people_random_side_v2", "n_waypoints": 1, **_SEARCH,
                                          "gp_dtype": "float32"},
    "ipp_gym/SearchSafeProcedural-v0": {"scenario": "procedural_search", "n_waypoints": 1, **_SEARCH,
                                        "gp_dtype": "float32"},
    # v1 (issue 26, point 5): a contact ends the episode and x, y are a move from the UAV
    "ipp_gym/SearchSafeProcedural-v1": {"scenario": "procedural_search", "n_waypoints": 1, **_SEARCH_V1,
                                        "gp_dtype": "float32"},
    # v2 (issue 29): v1 on the learning map (LEARNING_MAP); learn on this
    "ipp_gym/SearchSafeProcedural-v2": {"scenario": "procedural_search", "n_waypoints": 1, **_SEARCH_V1,
                                        "scenario_pin": LEARNING_MAP},
    # issue 30: people who walk, a map that forgets (people_scattered_moving): the thesis's env and a learnable one
    "ipp_gym/SearchMoving-v0": {"scenario": "people_scattered_moving", "n_waypoints": 2},
    "ipp_gym/SearchSafeMoving-v0": {"scenario": "people_scattered_moving", "n_waypoints": 1, **_SEARCH_V1,
                                    "gp_dtype": "float32"},
    # issue 30, part 2: the obstacles found in flight (ipp_gym.perception): the thesis's env and a learnable one
    "ipp_gym/SearchUnknown-v0": {"scenario": "random_tall_15_unknown", "n_waypoints": 2},
    "ipp_gym/SearchSafeUnknown-v0": {"scenario": "procedural_search_unknown", "n_waypoints": 1, **_SEARCH_V1,
                                     "gp_dtype": "float32"},
}
#: the ids whose people walk (issue 30): not the thesis's static field, so not in THESIS_ENV_IDS
MOVING_ENV_IDS = ("ipp_gym/SearchMoving-v0", "ipp_gym/SearchSafeMoving-v0")
#: the ids whose obstacles are found in flight (issue 30): not the thesis's known world, so not in THESIS_ENV_IDS
UNKNOWN_ENV_IDS = ("ipp_gym/SearchUnknown-v0", "ipp_gym/SearchSafeUnknown-v0")

#: the id to learn on (issue 29): SearchSafeProcedural-v1 on the learning map
LEARNING_ENV_ID = "ipp_gym/SearchSafeProcedural-v2"
#: the same env on the dense GP map, the learning map's yardstick
LEARNING_DENSE_ID = "ipp_gym/SearchSafeProcedural-v1"

#: The seed split of the learnable ids (issue 26): seeds from TRAIN_SEED_START on are for
#: training (the shipped policies' ``train_seed_start``, configs/agents/ppo.yaml, and their
#: model selection), TEST_SEEDS are held out for evaluation (the harness's trials and the
#: yardstick, :mod:`ipp_gym.experiments.yardstick`, use seeds from 0). On the procedural id a
#: seed draws the buildings and the people, so a held-out seed is a held-out task.
TRAIN_SEED_START = 100_000
TEST_SEEDS = range(0, 1000)

#: Gymnasium's ``reward_threshold`` of the search ids, by a stated rule: the mean return of the
#: lawnmower at its best height (the coverage baseline, the height chosen on training seeds)
#: over 10 held-out seeds, rounded down to 0.1, as the yardstick measured it
#: (``python -m ipp_gym.experiments.yardstick``, README): a policy above it searches better
#: than a lawnmower. The other ids have none: their rewards do not measure the search.
REWARD_THRESHOLDS = {"ipp_gym/SearchSafeProcedural-v2": 5.1, "ipp_gym/SearchSafeProcedural-v1": 5.1, "ipp_gym/SearchSafeProcedural-v0": 5.1, "ipp_gym/SearchSafe-v2": 6.2,
                     "ipp_gym/SearchSafeRandomPeople-v2": 5.5, "ipp_gym/SearchSafeOG-v1": 6.1,
                     "ipp_gym/SearchSafeMoving-v0": 5.0}

#: Gymnasium's step limit per id (a TimeLimit truncation): well above what the budget
#: allows a sensible flight, so the budget ends episodes; it bounds a degenerate one (a
#: learnable id's agent pressing into a wall still spends a second of budget per step).
MAX_EPISODE_STEPS = {env_id: (200 if "Safe" in env_id else 500) for env_id in ENV_IDS}

#: the thesis's ids (a contact ends the episode): what the digests and harness fly
THESIS_ENV_IDS = tuple(k for k in ENV_IDS if "Safe" not in k and k not in MOVING_ENV_IDS + UNKNOWN_ENV_IDS)


def _register() -> None:
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # pragma: no cover - gymnasium is a core dependency
        return
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point="ipp_gym.envs.search:SearchEnv", kwargs=dict(kwargs),
                     max_episode_steps=MAX_EPISODE_STEPS[env_id], reward_threshold=REWARD_THRESHOLDS.get(env_id))


_register()
