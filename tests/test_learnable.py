"""The registered envs as RL libraries use them (issue 13): the safe learnable ids, the
vector API on every id, the normalised reward's scale, pickling, rendering and video."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

import ipp_gym
from ipp_gym.envs import SearchEnv

SAFE_IDS = ["ipp_gym/SearchSafe-v0", "ipp_gym/SearchSafe-v1", "ipp_gym/SearchSafeOG-v0"]


def _random_episode(env, seed: int, max_steps: int = 1000):
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    rows = [info]
    rewards = []
    term = trunc = False
    while not (term or trunc) and len(rewards) < max_steps:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        rewards.append(r)
        rows.append(info)
        assert env.observation_space.contains(obs)
    return rows, rewards, term, trunc


@pytest.mark.parametrize("env_id", SAFE_IDS)
def test_random_policy_survives_to_the_budget(env_id):
    """The safety design's promise: random actions touch things (a third or more of the
    legs here) but never end the episode; every episode spends its whole budget."""
    env = gym.make(env_id)
    touched = 0
    for seed in (0, 1):
        rows, rewards, term, trunc = _random_episode(env, seed)
        last = rows[-1]
        assert not term and trunc
        assert last["remaining_s"] == pytest.approx(0.0, abs=1e-9)
        assert last["elapsed_s"] == pytest.approx(env.unwrapped.instance.budget_s)
        touched += sum(r["contact"] for r in rows[1:])
        assert last["collisions"] == sum(r["contact"] for r in rows[1:])
        # a cut leg stops on the safe side of the contact: the flown path never enters anything
        world = env.unwrapped.instance.world
        assert world.signed_distance(env.unwrapped.path).min() >= world.uav_radius_m - 1e-3
    assert touched > 5


@pytest.mark.parametrize("env_id", SAFE_IDS)
def test_normalised_reward_is_the_fraction_of_uncertainty_removed(env_id):
    env = gym.make(env_id)
    rows, rewards, _, _ = _random_episode(env, 3)
    base = env.unwrapped
    key = "trace" if base.instance.config.map.type == "gp" else "entropy"
    u0, u_end = rows[0][key], rows[-1][key]
    info_sum = sum(r["reward_terms"]["information"] for r in rows[1:])
    contact_sum = sum(r["reward_terms"]["contact"] for r in rows[1:])
    assert info_sum == pytest.approx((u0 - u_end) / u0, rel=1e-6)
    assert info_sum <= 1.0
    assert contact_sum == pytest.approx(-0.05 * rows[-1]["collisions"])
    assert sum(rewards) == pytest.approx(info_sum + contact_sum)
    for r in rows:  # the same term names every step, reset included
        assert set(r["reward_terms"]) == {"information", "contact"}


def test_contact_stop_hovers_and_charges_the_budget():
    env = SearchEnv("one_building", n_waypoints=1, contact="stop", reward="normalised", trace_info=True)
    env.reset(seed=0)
    ctx = env.planning_context()
    start = ctx.position.copy()
    flight = ctx.flight(np.array([[10.0, start[1], start[2]]]))  # into the building
    assert flight.terminated
    obs, r, term, trunc, info = env.step(ctx.mapping.to_action(np.array([[10.0, start[1], start[2]]])))
    assert not term and not trunc and info["contact"]
    assert info["elapsed_s"] == pytest.approx(flight.t_flown + env.options.contact_hover_s)
    assert np.allclose(info["position"], flight.end_state.position)
    assert info["reward_terms"]["contact"] == -0.05
    # the next plan starts from the stop, at rest, and can fly away
    obs, r, term, trunc, info = env.step(ctx.mapping.to_action(np.array([[-12.0, 10.0, start[2]]])))
    assert not info["contact"] and info["collisions"] == 1


def test_the_thesis_ids_keep_the_hard_contact():
    env = gym.make("ipp_gym/Search-v0")
    env.reset(seed=0)
    ctx = env.unwrapped.planning_context()
    _, r, term, _, info = env.step(ctx.mapping.to_action(np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 10.0]])))
    assert term and info["contact"] and info["reward_terms"]["collision"] == -1.0


def test_is_success_means_every_target_found():
    env = gym.make("ipp_gym/SearchSafeOG-v0")
    rows, _, _, _ = _random_episode(env, 0)
    for r in rows:
        assert r["is_success"] == (r["targets_found"] == r["targets_total"])


@pytest.mark.parametrize("env_id", sorted(ipp_gym.ENV_IDS))
def test_registered_ids_have_a_step_limit(env_id):
    assert gym.spec(env_id).max_episode_steps == ipp_gym.MAX_EPISODE_STEPS[env_id]


@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.parametrize("env_id", sorted(ipp_gym.ENV_IDS))
def test_make_vec_runs_every_id(env_id, mode):
    """Gymnasium's vector API with its defaults: infos of fixed shape stack, autoreset
    happens (the thesis ids end within a few random steps)."""
    n = 2
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode)
    try:
        venv.action_space.seed(0)
        obs, info = venv.reset(seed=[0, 1])
        assert venv.observation_space.contains(obs)
        for _ in range(6):
            obs, r, term, trunc, info = venv.step(venv.action_space.sample())
            assert r.shape == (n,) and np.all(np.isfinite(r))
            assert info["rse"].shape == (n,) and info["position"].shape == (n, 3)
            assert info["waypoints"].shape == (n, ipp_gym.ENV_IDS[env_id]["n_waypoints"], 3)
            assert info["reward_terms"]["information"].shape == (n,)
    finally:
        venv.close()


def test_sb3_vec_envs_run_a_learnable_id():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # a fresh worker process has not imported ipp_gym: the "module:id" form imports it first
    # (Gymnasium 1.x loads no plugins by itself)
    for cls in (None, SubprocVecEnv):
        venv = make_vec_env("ipp_gym:ipp_gym/SearchSafeOG-v0", n_envs=2, seed=0, vec_env_cls=cls)
        try:
            venv.reset()
            for _ in range(5):
                obs, r, done, infos = venv.step(np.stack([venv.action_space.sample() for _ in range(2)]))
                assert r.shape == (2,) and len(infos) == 2 and "is_success" in infos[0]
        finally:
            venv.close()


def test_box_observation_flattens_the_dict():
    d = SearchEnv("people_one_side_og")
    b = SearchEnv("people_one_side_og", observation="box")
    od, _ = d.reset(seed=2)
    ob, _ = b.reset(seed=2)
    assert b.observation_space.contains(ob) and ob.dtype == np.float32
    np.testing.assert_allclose(ob[:-4], od["belief"].reshape(-1) / 255.0, atol=1e-7)
    np.testing.assert_allclose(ob[-4:], np.concatenate([od["pose"], od["budget"]]))


def test_a_pickled_env_goes_on_exactly_where_it_was():
    env = SearchEnv("people_one_side", contact="stop", reward="normalised")
    env.reset(seed=4)
    env.action_space.seed(4)
    acts = [env.action_space.sample() for _ in range(6)]
    for a in acts[:3]:
        env.step(a)
    blob = pickle.dumps(env)
    twin = pickle.loads(blob)
    for a in acts[3:]:
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = twin.step(a)
        assert r1 == r2 and np.array_equal(o1["belief"], o2["belief"])
    # the belief's covariance travels as its upper triangle; the instance's prior template not at all
    n = env.instance.grid.n
    assert len(blob) < 8 * n * (n + 1) / 2 * 1.15


def test_env_options_are_checked_and_named():
    for kw, name in (({"contact": "bounce"}, "contact"), ({"reward": "x"}, "reward"),
                     ({"contact_hover_s": 0}, "contact_hover_s"), ({"contact_penalty": -1}, "contact_penalty"),
                     ({"observation": "image"}, "observation"), ({"blas_threads": 0}, "blas_threads"),
                     ({"trace_info": "yes"}, "trace_info"), ({"gp_dtype": "float16"}, "gp_dtype")):
        with pytest.raises(ValueError, match=name):
            SearchEnv("people_one_side_og", **kw)


def test_human_render_mode_draws_without_a_screen():
    import matplotlib

    matplotlib.use("Agg")
    env = gym.make("ipp_gym/SearchSafeOG-v0", render_mode="human")
    env.reset(seed=0)
    viewer = env.unwrapped._viewer
    assert viewer is not None and viewer._im is not None
    before = viewer._im.get_array().copy()
    env.step(env.action_space.sample())
    assert env.render() is None
    assert not np.array_equal(before, viewer._im.get_array())  # the window shows the new frame
    env.close()
    assert env.unwrapped._viewer is None


def test_demo_video_writes_a_readable_mp4_of_every_decision(tmp_path):
    pytest.importorskip("moviepy")
    cv2 = pytest.importorskip("cv2")
    from ipp_gym.experiments.demo import video

    path = tmp_path / "episode.mp4"
    frames = video(str(path), scenario="people_one_side_og", agent="random", seed=0)
    cap = cv2.VideoCapture(str(path))
    n, first = 0, None
    while True:
        ok, img = cap.read()
        if not ok:
            break
        first = img if first is None else first
        n += 1
    cap.release()
    assert frames > 3 and n == frames
    env = SearchEnv("people_one_side_og", render_mode="rgb_array")
    env.reset(seed=0)
    assert first.shape == env.render().shape
    with pytest.raises(ValueError, match="mp4"):
        video(str(tmp_path / "episode.avi"))


def test_people_random_side_draws_a_new_half_per_seed():
    """The RL comparison's world: seven people on one half of the field, which half and
    where drawn from the seed (the same seed, the same people)."""
    from ipp_gym.scenario import build

    halves = set()
    for seed in range(12):
        inst = build("people_random_side", seed)
        again = build("people_random_side", seed)
        assert np.array_equal(inst.truth, again.truth) and len(inst.target_cells) == 7
        c = np.concatenate([inst.grid.centers[t] for t in inst.target_cells])
        side = [(c[:, 0] < 0).all(), (c[:, 0] > 0).all(), (c[:, 1] < 0).all(), (c[:, 1] > 0).all()]
        assert any(side)
        halves.add(int(np.argmax(side)))
    assert len(halves) >= 3
    env = gym.make("ipp_gym/SearchSafeRandomPeople-v0")
    env.reset(seed=0)
    t0 = env.unwrapped.instance.truth.copy()
    env.reset(seed=1)
    assert not np.array_equal(t0, env.unwrapped.instance.truth)


def test_learnable_ids_cap_the_process_blas_threads_and_thesis_ids_leave_it():
    import subprocess
    import sys

    code = (
        "import gymnasium as gym, ipp_gym, scipy.linalg\n"
        "from threadpoolctl import threadpool_info, threadpool_limits\n"
        "threadpool_limits(2, user_api='blas')\n"
        "n = lambda: max(i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas')\n"
        "gym.make('ipp_gym/Search-v0').reset(seed=0); a = n()\n"
        "gym.make('ipp_gym/SearchSafeOG-v0').reset(seed=0); b = n()\n"
        "print(a, b)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["2", "1"]


def test_ipp_gym_train_runs_on_a_learnable_id_and_evaluates_whole_flights(tmp_path):
    """The issue's failure: `ipp-gym train` at 4096 steps crashed in its deterministic
    evaluation on the thesis id (the zero-mean policy flies into the building at step 1).
    On a learnable id, with the env's own action and reward, the same pipeline trains and
    its held-out evaluation flies whole budgets."""
    pytest.importorskip("stable_baselines3")
    import json
    import subprocess
    import sys

    cfg = tmp_path / "ppo_safe.yaml"
    cfg.write_text(
        "kind: agent\nname: ppo_safe\ntype: ppo\ndescription: test\n"
        f"params:\n  checkpoint: {tmp_path / 'm.zip'}\n  train:\n"
        "    env_id: ipp_gym/SearchSafeOG-v0\n    action: native\n    n_envs: 1\n    vec_env: dummy\n"
        "    total_timesteps: 512\n    n_steps: 256\n    eval_seeds: [1000, 1001]\n    eval_freq: 0\n"
        f"    checkpoint_freq: 0\n    output_dir: {tmp_path / 'out'}\n    progress_bar: false\n    tensorboard: false\n")
    out = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "train", str(cfg)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    summary = json.loads((tmp_path / "out" / "train.json").read_text())
    assert (tmp_path / "out" / "model.zip").is_file() and len(summary["eval_history"]) >= 2
    for ev in summary["eval_history"]:  # every held-out flight flew its whole budget: no crash
        for ep in ev["episodes"]:
            assert ep["steps"] > 100


def test_v1_gp_ids_are_the_v0_env_in_float32():
    """The -v1 GP ids fly the -v0 env with a float32 covariance: the same seed and actions
    give the same episode to single-precision rounding (rewards, metrics; the uint8 image
    at most one level apart in a few cells), and the precision holds over the user's
    overrides and reset options."""
    for v0, v1 in (("ipp_gym/SearchSafe-v0", "ipp_gym/SearchSafe-v1"),
                   ("ipp_gym/SearchSafeRandomPeople-v0", "ipp_gym/SearchSafeRandomPeople-v1")):
        assert ipp_gym.ENV_IDS[v1] == {**ipp_gym.ENV_IDS[v0], "gp_dtype": "float32"}
    e0, e1 = gym.make("ipp_gym/SearchSafe-v0"), gym.make("ipp_gym/SearchSafe-v1")
    o0, _ = e0.reset(seed=2)
    o1, _ = e1.reset(seed=2)
    assert e0.unwrapped._belief.dtype == "float64" and e1.unwrapped._belief.dtype == "float32"
    rng = np.random.default_rng(2)
    differ = 0
    for _ in range(25):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        o0, r0, t0, tr0, i0 = e0.step(a)
        o1, r1, t1, tr1, i1 = e1.step(a)
        assert (t0, tr0, i0["contact"], i0["targets_found"]) == (t1, tr1, i1["contact"], i1["targets_found"])
        assert r1 == pytest.approx(r0, abs=1e-5)
        assert i1["trace"] == pytest.approx(i0["trace"], rel=1e-5) and i1["rse"] == pytest.approx(i0["rse"], abs=1e-4)
        gap = np.abs(o0["belief"].astype(int) - o1["belief"].astype(int))
        assert gap.max() <= 1
        differ += int(np.count_nonzero(gap))
        assert np.array_equal(o0["pose"], o1["pose"])
    assert differ < 0.01 * 25 * o0["belief"].size
    env = gym.make("ipp_gym/SearchSafe-v1", overrides={"flight": {"budget_s": 60}})
    env.reset(seed=0, options={"map": {"gp": {"dtype": "float64"}}})
    assert env.unwrapped._belief.dtype == "float32" and env.unwrapped.instance.budget_s == 60
