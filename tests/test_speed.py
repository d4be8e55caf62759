"""The speed script's own arithmetic (its wall times are never asserted: the machines are noisy)."""

import time

import numpy as np

from ipp_gym.experiments import speed
from ipp_gym.maps import GaussianProcessMap


def test_gp_update_bound_counts_the_envs_own_looks_and_leaves_the_map_class_alone():
    before = GaussianProcessMap.update
    out = speed._gp_update_bound(steps=6, seed=3)
    assert GaussianProcessMap.update is before  # the recording hook is removed
    assert 0 < out["env_gp_updates_per_step"] <= 6  # a step of a 0.15 Hz camera takes few looks
    assert 0 < out["env_gp_update_cells_mean"] <= 1600
    assert out["env_gp_update_ms"] > 0 and out["env_gp_update_syrk_ms"] > 0
    np.testing.assert_allclose(out["env_gp_update_bound_steps_per_s"],
                               1e3 / (out["env_gp_updates_per_step"] * out["env_gp_update_ms"]))


def test_a_failing_group_loses_no_other_groups_figures(monkeypatch, tmp_path, capsys):
    import json

    def good():
        return {"good_figure": 1.5}

    def bad():
        raise RuntimeError("a worker died")

    monkeypatch.setattr(speed, "BENCHMARKS", {"bad": bad, "good": good})
    out = tmp_path / "figures.json"
    rc = speed.main(["--only", "bad", "good", "--json", str(out)])
    assert rc == 1
    assert json.loads(out.read_text()) == {"good_figure": 1.5}
    err = capsys.readouterr().err
    assert "group 'bad' failed: RuntimeError: a worker died" in err


class _Episodes:
    """A toy env whose episodes last ``length`` steps; it counts the steps it really makes."""

    def __new__(cls, length: int, counter: list):
        import gymnasium as gym

        class Toy(gym.Env):
            observation_space = gym.spaces.Box(-1, 1, (1,), dtype=np.float32)
            action_space = gym.spaces.Box(-1, 1, (1,), dtype=np.float32)

            def reset(self, *, seed=None, options=None):
                super().reset(seed=seed)
                self.t = 0
                return np.zeros(1, np.float32), {}

            def step(self, action):
                self.t += 1
                counter.append(1)
                return np.zeros(1, np.float32), 0.0, self.t >= length, False, {}

        return Toy()


def test_vector_figure_counts_transitions_not_the_autoresets_reset_calls():
    """In NEXT_STEP autoreset a call after an episode's end only resets that env: with 1-step
    episodes half the calls are resets. The counter counts exactly the env's real steps."""
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    for length in (1, 3):
        for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            real: list = []
            venv = gym.vector.SyncVectorEnv([lambda: _Episodes(length, real)] * 2, autoreset_mode=mode)
            venv.reset(seed=0)
            step = speed._transition_counter(venv)
            counted = sum(step() for _ in range(40))
            assert counted == len(real)
            # NEXT_STEP: each env's calls cycle through `length` steps and one reset
            assert counted == (2 * (40 - 40 // (length + 1)) if mode == AutoresetMode.NEXT_STEP else 80)
            venv.close()


def test_lockstep_ceiling_closed_forms():
    """Equal call times: two lock-stepped workers lose nothing (2). Calls of 1 and 5 units in
    two halves: every vector step waits 5 for a mean of 3, so 2·3/5. Measured on an env, the
    figure lies between 1 and 2."""
    import gymnasium as gym

    assert speed._lockstep_ratio([2.0] * 10) == 2.0
    assert np.isclose(speed._lockstep_ratio([1.0] * 4 + [5.0] * 4), 2 * 3 / 5)

    real: list = []
    out = speed._lockstep_ceiling(lambda: gym.wrappers.TimeLimit(_Episodes(10**9, real), 10**9), seconds=0.3)
    assert 1.0 <= out["vec_lockstep_ceiling_2w"] <= 2.0
    assert out["vec_call_ms_mean"] > 0 and out["vec_call_cv"] >= 0


def test_seed_ratio_spread_is_the_standard_error_of_the_paired_ratios(monkeypatch):
    monkeypatch.setattr(speed, "SCALABLE_AGENTS", ("a", "b"))
    per_seed = {("gp", "a"): [1.0, 2.0, 4.0], ("learning", "a"): [1.0, 2.0, 4.0],
                ("gp", "b"): [1.0, 1.0, 1.0], ("learning", "b"): [0.9, 1.0, 1.1]}
    out = speed._seed_ratio_spread(per_seed, "learning", "k")
    assert out["k_a_seed_se"] == 0.0  # the same RSE on every seed: nothing to resolve
    assert np.isclose(out["k_b_seed_se"], np.std([0.9, 1.0, 1.1], ddof=1) / np.sqrt(3))


def test_ppo_figure_names_its_vector_env_or_refuses_it():
    import pytest

    rl_train = pytest.importorskip("ipp_gym.agents.rl_train")
    pytest.importorskip("stable_baselines3")
    with pytest.raises(ValueError, match="vec_env must be 'subproc' or 'dummy'"):
        rl_train.measure_ppo_defaults_steps_per_s(vec_env="threads")


def test_lockstep_cpu_inflation_times_the_step_calls_alone():
    """A toy whose step burns ~2 ms of CPU and whose reset burns 30 ms, episodes of one step:
    half of the async workers' calls are resets (NEXT_STEP autoreset), and only the steps are
    timed, so both means sit near the step's cost, far under the reset's."""
    import gymnasium as gym

    def burn(s):
        t = time.thread_time() + s
        while time.thread_time() < t:
            pass

    class Burner(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (1,), dtype=np.float32)
        action_space = gym.spaces.Box(-1, 1, (1,), dtype=np.float32)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            burn(0.03)
            return np.zeros(1, np.float32), {}

        def step(self, action):
            burn(0.002)
            return np.zeros(1, np.float32), 0.0, True, False, {}

    out = speed._lockstep_cpu_inflation(Burner, seconds=0.4, rounds=1)
    for key in ("vec_call_cpu_ms_alone", "vec_call_cpu_ms_lockstep_2w"):
        assert 1.9 <= out[key] <= 10.0, (key, out[key])
    assert np.isclose(out["vec_lockstep_cpu_inflation_2w"],
                      out["vec_call_cpu_ms_lockstep_2w"] / out["vec_call_cpu_ms_alone"])
