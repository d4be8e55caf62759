"""The open registries: a component added from outside the package, in one file, works
everywhere the built-ins do (issue 11, point 4)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from ipp_gym.registry import Registry, UnknownComponent


def test_registry_basics():
    reg: Registry[int] = Registry("widget")
    reg.register("a", 1)

    @reg.register("b")
    def b():
        return 2

    assert reg.names() == ("a", "b") and reg.get("b") is b and "a" in reg and len(reg) == 2
    with pytest.raises(ValueError, match="already registered"):
        reg.register("a", 3)
    reg.register("a", 3, replace=True)
    assert reg["a"] == 3
    with pytest.raises(UnknownComponent, match="unknown widget 'c'; registered: a, b") as info:
        reg.get("c")
    assert isinstance(info.value, KeyError) and isinstance(info.value, ValueError)


def _run_plugin(tmp_path, plugin: str, script: str) -> str:
    """Run ``script`` in a fresh process that imports the one-file ``plugin`` module first."""
    (tmp_path / "my_plugin.py").write_text(textwrap.dedent(plugin))
    code = "import my_plugin\n" + textwrap.dedent(script)
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def test_a_metric_from_outside_is_in_info_curves_and_experiments(tmp_path):
    plugin = """
        import numpy as np
        from ipp_gym.metrics import register_metric
        register_metric("max_mean", lambda v: float(np.max(v.mean)), "Largest cell belief", False)
    """
    script = """
        from ipp_gym.agents.registry import make_agent
        from ipp_gym.agents.rollout import run_episode
        from ipp_gym.envs import SearchEnv
        from ipp_gym.experiments.config import ExperimentConfig
        from ipp_gym.experiments.harness import columns
        env = SearchEnv("people_one_side", overrides={"flight": {"budget_s": 20}})
        obs, info = env.reset(seed=0)
        res = run_episode(env, make_agent("random"), seed=0)
        exp = ExperimentConfig.model_validate({"name": "x", "scenarios": ["people_one_side"], "agents": ["random"],
                                               "trials": 1, "metrics": ["rse", "max_mean"]})
        print(info["max_mean"], res["curve"][-1]["max_mean"], "max_mean" in columns(), exp.metrics)
    """
    out = _run_plugin(tmp_path, plugin, script).split()
    assert 0.0 < float(out[0]) < 1.0 and 0.0 < float(out[1]) <= 1.0
    assert out[2] == "True" and "max_mean" in out[-1]


def test_an_obstacle_primitive_from_outside_validates_and_blocks_flight(tmp_path):
    plugin = """
        from typing import Literal
        import numpy as np
        from ipp_gym.config import ObstacleConfig, register_obstacle
        from ipp_gym.geometry import Box

        @register_obstacle
        class Pillar(ObstacleConfig):
            '''A square pillar on the ground, given by its footprint side and height.'''
            type: Literal["pillar"]
            center_m: tuple[float, float]
            side_m: float
            height_m: float
            opaque: bool = True

            def to_geometry(self):
                return Box(center_m=np.array([*self.center_m, self.height_m / 2]),
                           size_m=np.array([self.side_m, self.side_m, self.height_m]), opaque=self.opaque)

            def xy_extent_m(self):
                (x, y), h = self.center_m, self.side_m / 2
                return (x - h, y - h), (x + h, y + h)

            def z_extent_m(self):
                return 0.0, self.height_m
    """
    script = """
        from ipp_gym.config import ConfigError, ScenarioConfig
        from ipp_gym.scenario import build
        cfg = ScenarioConfig.model_validate({"name": "p", "obstacles": [
            {"type": "pillar", "center_m": [0, 0], "side_m": 4, "height_m": 20}]})
        inst = build(cfg, 0)
        print(inst.world.signed_distance([[0.0, 0.0, 10.0], [5.0, 0.0, 10.0]]).round(3).tolist(),
              int(inst.obstacle_mask.sum()), cfg.model_dump()["obstacles"][0]["side_m"])
        from ipp_gym.config import with_overrides
        try:
            with_overrides(cfg, {"obstacles": [{"type": "pillar", "center_m": [0, 0], "side_m": 4, "height_m": 20,
                                                "colour": 1}]})
        except ConfigError as exc:
            print("ERR", exc.errors)
    """
    out = _run_plugin(tmp_path, plugin, script)
    first = out.splitlines()[0]
    assert first.startswith("[-2.0, 3.0]") and first.endswith(" 4.0"), out
    assert int(first.split("]")[1].split()[0]) > 0  # cells under the pillar are masked
    assert "obstacles.0.colour: unknown key" in out


def test_unknown_types_name_the_registered_ones():
    from ipp_gym.config import ConfigError, ScenarioConfig, with_overrides

    base = ScenarioConfig(name="x")
    for over, msg in ((({"map": {"type": "octree"}}), "map.type: unknown map type 'octree'; registered: gp, og"),
                      (({"sensor": {"type": "lidar"}}), "sensor.type: unknown sensor type 'lidar'; registered: objects, per_cell, simulated"),
                      (({"obstacles": [{"type": "cone"}]}), "obstacles.0: unknown obstacle type 'cone'; registered: box")):
        with pytest.raises(ConfigError) as info:
            with_overrides(base, over)
        assert any(e.startswith(msg) for e in info.value.errors), info.value.errors


def test_a_map_type_from_outside_runs_an_episode(tmp_path):
    plugin = """
        import numpy as np
        from ipp_gym.maps import MAP_TYPES, OccupancyGridMap

        class CountingMap(OccupancyGridMap):
            '''An occupancy grid that counts its updates (a stand-in for a new map type).'''
            updates = 0

            @classmethod
            def from_config(cls, cfg, grid, obstacle_mask):
                return cls(grid, prior_mean=cfg.prior_mean, obstacle_mask=obstacle_mask, obstacle_prior=cfg.obstacle_prior)

            def update(self, measurement):
                type(self).updates += 1
                super().update(measurement)

        MAP_TYPES.register("counting", CountingMap)
    """
    script = """
        import numpy as np
        import my_plugin
        from ipp_gym.envs import SearchEnv
        env = SearchEnv("people_one_side_og", overrides={"map": {"type": "counting"}})
        obs, info = env.reset(seed=0)
        a = env.planning_context().mapping.to_action(np.array([[-10.0, 5.0, 12.0], [-10.0, 10.0, 12.0]]))
        obs, r, term, trunc, info = env.step(a)
        print(my_plugin.CountingMap.updates > 0, type(env.planning_context().belief).__name__, info["trace"] > 0)
    """
    assert _run_plugin(tmp_path, plugin, script).split() == ["True", "CountingMap", "True"]


def test_belief_maps_satisfy_the_protocol():
    from ipp_gym.maps import MAP_TYPES, BeliefMap
    from ipp_gym.scenario import build

    for name in ("people_one_side", "people_one_side_og"):
        belief = build(name, 0).new_belief()
        assert isinstance(belief, BeliefMap) and type(belief) in {c for _, c in MAP_TYPES.items()}
        assert belief.mean_image().shape == belief.uncertainty_image().shape == belief.grid.shape
        assert np.isfinite(belief.trace()) and belief.uncertainty_scale > 0


def test_an_objective_from_outside_drives_the_env_and_the_planner(tmp_path):
    """The issue's check: a new objective added from outside the package in one file."""
    plugin = """
        import numpy as np
        from ipp_gym.objectives import register_objective

        def new_cells(objective, belief, shots):
            '''How many distinct cells the plan sees whose variance is still above the cutoff.'''
            cells = np.unique(np.concatenate([s.cells for s in shots]))
            return float(np.sum(belief.uncertainty[cells] > objective.sigma2_cutoff))

        register_objective("new_cells", new_cells)
    """
    script = """
        import numpy as np
        from ipp_gym.agents.registry import make_agent
        from ipp_gym.envs import SearchEnv
        env = SearchEnv("people_one_side", overrides={"objective": {"type": "new_cells"}, "flight": {"budget_s": 30}})
        obs, info = env.reset(seed=0)
        planner = make_agent("ipp", max_evals=4, popsize=4, n_rand=4)
        planner.reset(env.planning_context(), 0)
        obs, r, term, trunc, info = env.step(planner.act(obs, env.planning_context()))
        print(info["reward_terms"]["information"], r > 0, planner.last_plan_info.get("value", 0) > 0)
    """
    out = _run_plugin(tmp_path, plugin, script).split()
    assert float(out[0]) > 0 and float(out[0]) == int(float(out[0])) and out[1:] == ["True", "True"]
