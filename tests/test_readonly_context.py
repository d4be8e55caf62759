"""Issue 27, point 5: what a planner receives cannot change the env.

A planner that wrote ``context.obstacle_mask[:] = True`` blinded the sensor and ended at the
prior's RSE, recorded ``ok``; ``context.mapping.low/high`` moved the action box. Every array
reachable from a planning context is now read-only, except the belief, which is a copy.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import ipp_gym  # noqa: F401  (registers the ids)
from ipp_gym.envs.multi import MultiSearchEnv
from ipp_gym.maps import BeliefMap


def _arrays(obj, path="context", seen=None, out=None):
    """Every numpy array reachable from ``obj`` through ipp_gym objects' attributes,
    containers and dataclass fields, except inside belief maps: (path, array)."""
    seen = set() if seen is None else seen
    out = [] if out is None else out
    if id(obj) in seen or isinstance(obj, BeliefMap):
        return out
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        out.append((path, obj))
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _arrays(v, f"{path}[{k!r}]", seen, out)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _arrays(v, f"{path}[{i}]", seen, out)
    elif type(obj).__module__.startswith("ipp_gym"):
        fields = dict(getattr(obj, "__dict__", {}))
        for name in getattr(type(obj), "__slots__", ()):
            if hasattr(obj, name):
                fields[name] = getattr(obj, name)
        for k, v in fields.items():
            _arrays(v, f"{path}.{k}", seen, out)
    return out


@pytest.mark.parametrize("env_id", ["ipp_gym/Search-v1", "ipp_gym/SearchOG-v1", "ipp_gym/SearchSafeProcedural-v1",
                                    "ipp_gym/SearchRandom-v1"])
def test_every_array_a_planner_receives_is_read_only(env_id):
    env = gym.make(env_id)
    env.reset(seed=3)
    for _ in range(2):
        ctx = env.unwrapped.planning_context()
        found = _arrays(ctx)
        assert any(p.endswith("obstacle_mask") for p, _ in found) and any("mapping.low" in p for p, _ in found)
        writeable = [p for p, a in found if a.flags.writeable]
        assert not writeable, writeable
        with pytest.raises(ValueError, match="read-only"):
            ctx.obstacle_mask[:] = True
        with pytest.raises(ValueError, match="read-only"):
            ctx.mapping.low[:] = 0.0
        k = ctx.n_waypoints
        goal = ctx.position[None, :] + np.outer(np.arange(1, k + 1), [1.0, 0.0, 0.0])
        *_, term, trunc, _ = env.step(ctx.mapping.to_action(goal))
        if term or trunc:
            env.reset(seed=4)


def test_writing_the_context_belief_leaves_the_env_unchanged():
    env = gym.make("ipp_gym/Search-v1")
    env.reset(seed=0)
    ctx = env.unwrapped.planning_context()
    before = env.unwrapped.planning_context().belief.mean.copy()
    ctx.belief.mean[:] = 1.0
    np.testing.assert_array_equal(env.unwrapped.planning_context().belief.mean, before)


def test_a_team_context_is_read_only_too():
    env = MultiSearchEnv(n_uavs=2, n_waypoints=1)
    env.reset(seed=1)
    for agent in env.agents:
        writeable = [p for p, a in _arrays(env.planning_context(agent)) if a.flags.writeable]
        assert not writeable, writeable
