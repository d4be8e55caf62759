"""The learning map (issue 29): ``ipp_gym/SearchSafeProcedural-v2`` is v1 on ``local_gp`` with
small windows (:data:`ipp_gym.LEARNING_MAP`), and that map stays close to the dense GP.

Tolerances, measured on the thesis's world (people_one_side, the per-cell detector's looks of
tests/test_maps_local.py), 5 seeds of 30 random looks: the largest errors were 0.022 in a
cell's mean, 0.054 in a cell's variance, 0.24 % in the trace. The bounds are about twice
those. (After only 5 looks they are 0.33, 0.71 and 4.5 %, most of it next to the building,
where a window's prior misses the pseudo-readings beyond its 2-cell halo: the learning map is
an approximation pointwise; what it must keep is the map's quality over a flight, below.)
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import ipp_gym
from ipp_gym.agents.registry import make_agent
from ipp_gym.agents.rollout import run_episode
from ipp_gym.config import load_scenario, with_overrides
from ipp_gym.envs import SearchEnv
from ipp_gym.maps_local import LocalGPMap

from test_maps_local import _looks, _pair


def _make(env_id, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # Gymnasium: "v1 is out of date" (on purpose)
        return gym.make(env_id, **kwargs)


def test_the_learning_id_is_v1_on_the_learning_map():
    v1, v2 = ipp_gym.ENV_IDS[ipp_gym.LEARNING_DENSE_ID], ipp_gym.ENV_IDS[ipp_gym.LEARNING_ENV_ID]
    assert {k: v for k, v in v1.items() if k != "gp_dtype"} == {k: v for k, v in v2.items() if k != "scenario_pin"}
    assert v2["scenario_pin"] == ipp_gym.LEARNING_MAP
    env = _make(ipp_gym.LEARNING_ENV_ID)
    env.reset(seed=3)
    belief = env.unwrapped._belief
    lg = ipp_gym.LEARNING_MAP["map"]["local_gp"]
    assert isinstance(belief, LocalGPMap)
    assert (belief.layout.tile, belief.layout.halo) == (lg["tile_cells"], lg["halo_cells"])
    # the same world and people as v1 on the same seed: only the map differs
    dense = _make(ipp_gym.LEARNING_DENSE_ID)
    dense.reset(seed=3)
    a, b = env.unwrapped.instance, dense.unwrapped.instance
    assert np.array_equal(a.truth, b.truth) and np.array_equal(a.obstacle_mask, b.obstacle_mask)


def test_the_pin_holds_over_a_users_map_override():
    env = _make(ipp_gym.LEARNING_ENV_ID, overrides={"map": {"type": "gp"}})
    env.reset(seed=0)
    assert isinstance(env.unwrapped._belief, LocalGPMap)


def test_the_learning_map_tracks_the_dense_map_after_30_looks():
    lg = ipp_gym.LEARNING_MAP["map"]["local_gp"]
    dense, local = _pair(lg["tile_cells"], lg["halo_cells"], lg["dtype"])
    for seed in range(3):
        rng = np.random.default_rng(seed)
        d, l = dense.new_belief(), local.new_belief()
        for _, meas in _looks(dense, rng, 30):
            d.update(meas)
            l.update(meas)
        assert np.abs(l.mean - d.mean).max() < 0.045
        assert np.abs(l.variance - d.variance).max() < 0.11
        assert abs(l.trace() - d.trace()) / d.trace() < 0.005


@pytest.mark.parametrize("agent", ["coverage", "random"])
def test_a_flights_final_rse_on_the_learning_map_is_within_2_percent_of_the_dense_maps(agent):
    """Issue 29, point 1, on one seed of Fig. 6.11's map-blind planners (their paths do not
    depend on the map, so the two maps fuse the same readings): the final RSE of the learning
    map within 2 % of the dense map's. (The speed script measures the three planners on 52
    seeds: ``learning_map_vs_dense_final_rse_ratio``.)"""
    base = load_scenario("people_one_side")
    finals = []
    for cfg in (base, with_overrides(base, ipp_gym.LEARNING_MAP)):
        ep = run_episode(SearchEnv(cfg), make_agent(agent), 0)
        finals.append(float(ep["curve"][-1]["rse"]))
    assert finals[1] == pytest.approx(finals[0], rel=0.02)
    assert finals[1] < float(run_episode(SearchEnv(base), make_agent(agent), 0)["curve"][0]["rse"])  # it learned
