"""The one flight model (ipp_gym.flight): budget cut, contact stop, clearance, shots, and
the env flying exactly what the planning context predicts."""

import numpy as np
import pytest

from ipp_gym.envs import SearchEnv
from ipp_gym.envs.search import CONTACT_DT_S as ENV_CONTACT_DT_S
from ipp_gym.envs.search import MIN_CHARGED_TIME_S as ENV_MIN_CHARGED
from ipp_gym.flight import (
    CONTACT_BACKOFF_S,
    CONTACT_DT_S,
    MIN_CHARGED_TIME_S,
    Teammates,
    fly_team,
    sample_clearance,
)
from ipp_gym.grid import Grid
from ipp_gym.maps import GaussianProcessMap
from ipp_gym.objectives import Objective
from ipp_gym.sensors import GaussianNoise, Shot


def _env(scenario="people_one_side", **overrides):
    env = SearchEnv(scenario, n_waypoints=1, overrides=overrides or None)
    env.reset(seed=0)
    return env


def test_constants_stay_importable_from_the_env():
    assert ENV_CONTACT_DT_S == CONTACT_DT_S == 0.05 and ENV_MIN_CHARGED == MIN_CHARGED_TIME_S == 1.0


def test_flight_is_cut_at_the_budget():
    env = _env(flight={"budget_s": 3.0})
    ctx = env.planning_context()
    far = ctx.position + np.array([0.0, 20.0, 0.0])
    wps = np.clip(far, ctx.mapping.low, ctx.mapping.high)[None]
    flight = ctx.flight(wps)
    assert flight.plan.duration > ctx.remaining_s
    assert flight.t_flown == ctx.remaining_s == 3.0
    assert flight.truncated and not flight.terminated and flight.contact is None and flight.t_contact is None
    assert flight.flown.duration == pytest.approx(3.0, abs=1e-12)
    assert np.all(flight.shot_times <= 3.0)
    whole = ctx.flight(wps, remaining_s=float("inf"))  # no budget cut
    assert whole.t_flown == whole.plan.duration == flight.plan.duration and not whole.truncated
    _, reward, term, trunc, info = env.step(ctx.mapping.to_action(wps))
    assert trunc and not term and info["remaining_s"] == 0.0 and info["reward_terms"]["flight_time"] == 3.0


def test_flight_into_a_wall_stops_before_the_contact():
    env = SearchEnv("one_building", n_waypoints=1)
    env.reset(seed=0)
    ctx = env.planning_context()
    target = np.array([10.0, ctx.position[1], ctx.position[2]])  # through the building at x in [-5, 5]
    flight = ctx.flight(target[None])
    tc = flight.t_contact
    assert flight.terminated and not flight.truncated and flight.contact == "obstacle"
    assert tc is not None and 0.0 < tc < flight.plan.duration
    assert flight.t_flown == max(tc - CONTACT_BACKOFF_S, 0.0)
    assert flight.flown.duration == pytest.approx(flight.t_flown, abs=1e-12)
    r = ctx.world.uav_radius_m
    end = flight.end_state.position
    assert abs(ctx.world.signed_distance(end[None])[0] - r) <= 0.01 and end[0] < -5.0
    # the clearance samples run up to the contact's, no further
    k = max(2, int(np.ceil(tc / CONTACT_DT_S)) + 1)
    assert len(flight.clearance) == k
    _, samples = flight.plan.truncated(min(flight.plan.duration, ctx.remaining_s)).sample(CONTACT_DT_S)
    np.testing.assert_array_equal(flight.clearance, ctx.world.signed_distance(samples[:k]))
    assert len(samples) > k
    # the hard penalty is -1 however the samples fell
    _, reward, term, trunc, info = env.step(ctx.mapping.to_action(target[None]))
    assert term and not trunc and info["reward_terms"]["collision"] == -1.0 and reward < 0


def test_the_env_flies_what_the_context_predicts():
    env = SearchEnv("people_one_side", n_waypoints=2, trace_info=True)
    env.reset(seed=0)
    for wps in ([[-12, 8, 12], [-8, 12, 14]], [[-12, 12, 12], [-12, 6, 10]]):
        ctx = env.planning_context()
        action = ctx.mapping.to_action(np.array(wps, dtype=float))
        flight = ctx.flight(ctx.mapping.to_waypoints(action))
        before = ctx.belief.copy()
        _, reward, term, trunc, info = env.step(action)
        np.testing.assert_array_equal(info["shot_poses"], flight.shot_poses)
        np.testing.assert_array_equal(info["path"], flight.path())
        assert (term, trunc) == (flight.terminated, flight.truncated)
        assert info["elapsed_s"] == pytest.approx(ctx.elapsed_s + flight.t_flown, abs=1e-12)
        np.testing.assert_array_equal(env.planning_context().position, flight.end_state.position)
        assert env.planning_context().sensor_phase_s == flight.next_phase_s
        terms = ctx.objective.score(before, flight.shots, flight.clearance, ctx.world.uav_radius_m, flight.t_flown,
                                    contact=flight.contact)
        t = info["reward_terms"]
        assert t["collision"] == terms["collision"] and t["flight_time"] == terms["flight_time"]
        assert t["information"] == pytest.approx(terms["information"], rel=1e-9)  # realised = predicted
        assert reward == pytest.approx(terms["total"], rel=1e-9)


def test_planner_view_flies_through_the_contact():
    env = SearchEnv("one_building", n_waypoints=1)
    env.reset(seed=0)
    ctx = env.planning_context()
    target = np.array([10.0, ctx.position[1], ctx.position[2]])
    stop = ctx.flight(target[None])
    on = ctx.flight(target[None], stop_at_contact=False, band_clearance=True)
    assert on.terminated and on.contact is None and on.t_contact == stop.t_contact
    assert on.t_flown == on.plan.duration > stop.t_flown
    np.testing.assert_array_equal(on.clearance, ctx.clearance(on.flown))
    assert len(on.shot_times) > len(stop.shot_times)
    # the band term: the band distance plus the radius, below the radius outside the band
    w = ctx.world
    _, pts = on.flown.sample(CONTACT_DT_S)
    band = np.minimum(pts[:, 2] - w.min_height_m, w.max_height_m - pts[:, 2]) + w.uav_radius_m
    np.testing.assert_array_equal(sample_clearance(on.flown, w, band=True),
                                  np.minimum(sample_clearance(on.flown, w), band))


def test_teammates_stop_a_flight_through_the_same_model():
    pytest.importorskip("pettingzoo")
    from ipp_gym import multi_search_v0

    env = multi_search_v0.parallel_env(scenario="people_one_side", n_uavs=2)
    env.reset(seed=0)
    p0, p1 = env.position("uav_0"), env.position("uav_1")
    alone = env.planning_context("uav_0")
    ctx = env.planning_context("uav_0", teammate_positions=(p1,))
    assert alone.other_bodies is None or not alone.other_bodies
    assert isinstance(ctx.other_bodies, Teammates)
    target = p1 + np.array([0.0, 0.0, 0.0]) + 2.0 * (p1 - p0) / np.linalg.norm(p1 - p0)  # past the teammate
    wps = np.clip(target, ctx.mapping.low, ctx.mapping.high)[None]
    assert not alone.flight(wps).terminated
    flight = ctx.flight(wps)
    assert flight.terminated and flight.t_contact == ctx.first_contact(flight.plan)
    end = flight.end_state.position
    assert np.linalg.norm(end - p1) >= 2 * ctx.world.uav_radius_m - 0.1


def test_fly_team_stops_everyone_at_a_pair_contact():
    pytest.importorskip("pettingzoo")
    from ipp_gym import multi_search_v0

    env = multi_search_v0.parallel_env(scenario="people_one_side", n_uavs=2)
    env.reset(seed=0)
    inst = env.instance
    p0, p1 = env.position("uav_0"), env.position("uav_1")
    mid = (p0 + p1) / 2
    states = [env.planning_context(a).state for a in ("uav_0", "uav_1")]
    team = fly_team(states, [mid[None], mid[None]], remaining_s=inst.budget_s, world=inst.world, sensor=inst.sensor,
                    grid=inst.grid, obstacle_mask=inst.obstacle_mask, phases=[0.0, 0.0],
                    speed_mps=inst.config.flight.speed_mps, accel_mps2=inst.config.flight.accel_mps2)
    assert all(f.terminated and f.contact == "teammate" and f.t_flown == team.t_stop for f in team.flights)
    assert team.min_separation_m < 2 * inst.world.uav_radius_m + 0.05


def _obj_and_map(**kw):
    grid = Grid.from_extent((-6, 6), (-6, 6), 0.75)
    return Objective(type="variance", **kw), GaussianProcessMap(grid, GaussianNoise())


def test_score_charges_at_least_one_second():
    obj, m = _obj_and_map()
    shots = [Shot(np.arange(10, 30), 8.0)]
    terms = obj.score(m, shots, np.array([3.0]), 0.5, 0.2)
    assert terms["flight_time"] == 0.2
    assert terms["total"] == pytest.approx(terms["information"] / MIN_CHARGED_TIME_S)
    long = obj.score(m, shots, np.array([3.0]), 0.5, 4.0)
    assert long["total"] == pytest.approx(long["information"] / 4.0)
    charged = obj.score(m, shots, np.array([3.0]), 0.5, 0.2, charged_time_s=2.0, information=5.0)
    assert charged["information"] == 5.0 and charged["total"] == pytest.approx(2.5) and charged["flight_time"] == 0.2


def test_score_contact_overrides_the_penalty():
    obj, m = _obj_and_map(penalty="hard")
    safe = np.array([3.0, 2.0])
    assert obj.score(m, [], safe, 0.5, 4.0)["collision"] == 0.0
    hit = obj.score(m, [], safe, 0.5, 4.0, contact="obstacle")
    # the released code's aggregation (the default): one sample's worth, 25, per second of flight
    assert hit["collision"] == -1.0 and hit["total"] == pytest.approx(-25.0 / 4.0)
    worst, _ = _obj_and_map(penalty="hard", penalty_aggregate="worst")
    assert worst.score(m, [], safe, 0.5, 4.0, contact="obstacle")["total"] == pytest.approx(-1e4 / 4.0)
    logistic, _ = _obj_and_map(penalty="logistic")
    plain = logistic.score(m, [], safe, 0.5, 4.0)["collision"]
    assert logistic.score(m, [], safe, 0.5, 4.0, contact="obstacle")["collision"] == plain  # samples only
    mate = logistic.score(m, [], safe, 0.5, 4.0, contact="teammate")["collision"]
    assert mate == pytest.approx(logistic.collision(np.array([0.0]), 0.5)) and mate < plain
    with pytest.raises(ValueError, match="contact"):
        obj.score(m, [], safe, 0.5, 4.0, contact="wall")
