"""The project's speed benchmark: ``python -m experiments.speed [--json PATH] [--only NAME ...]``.

Every figure is a ratio or a rate measured side by side in one run, so a noisy machine
shifts both sides alike. Nothing here is asserted by the tests; the issues' targets are
checked by reading this table. BLAS is pinned to one thread (the harness runs one BLAS
thread per worker process), so the figures are "on one core".

Keys written with ``--json`` (a flat object) are part of the interface:

* ``gp_update_ms_m{50,150,400}``, ``gp_dense_update_ms_m{...}``, ``gp_update_speedup_m{...}``
  — one GP Kalman update through the observed indices against the dense formula with a
  dense H in its cheapest order (B = P Hᵀ first: S = H B + R, K = B S⁻¹, P⁺ = P − K Bᵀ,
  O(n²m)), on the 40 × 40 thesis grid. ``gp_dense_naive_update_ms_m{...}`` and
  ``gp_update_speedup_naive_m{...}`` keep the textbook order K H P, whose (K H) P is an
  n³ product (the figure these keys once named). ``gp_update_fraction_of_peak_m{...}``:
  the physical floor — the update's n²m multiply-adds (the rank-m covariance downdate) at
  the core's measured FMA rate (``core_gflops``, a one-thread DGEMM) — over the update's
  time. The update's downdate is a symmetric rank-m DSYRK that writes one triangle, n²m/2
  multiply-adds, so its own floor is a fraction of 2 (above 1: it beats any form that
  writes the whole of P⁺).
* ``candidate_gain_ms_9shot_m150``, ``candidate_sequential_ms_9shot_m150``,
  ``candidate_gain_speedup_9shot_m150``, ``candidate_unique_cells_9shot_m150``,
  ``p_squared_ms`` — the trace-only gain of a 9-shot candidate (150 cells a shot,
  footprints 4 cells apart along a random path, as a candidate's shots are) against
  copying the map and updating it shot by shot; P² is computed once per planning call and
  reported on its own. The ``_disjoint`` keys repeat it with the 9 footprints scattered at
  random (little overlap: the merged problem is largest there).
* ``env_steps_per_s_gp``, ``env_steps_per_s_og`` — random-action steps per second of
  ``ipp_gym/Search-v0`` (GP) and ``ipp_gym/SearchOG-v0`` (OG) through ``gymnasium.make``,
  resets included; ``cartpole_steps_per_s`` — CartPole-v1 in the same run, the machine's
  yardstick, and the ratios ``env_{gp,og}_vs_cartpole``. Every steps-per-second figure
  (these and the next) is the best of three consecutive windows (``_steps_per_s``): a
  shared machine slows a window by up to 2x, and CartPole is measured the same way.
* ``env_steps_per_s_gp_random``, ``env_steps_per_s_og_random`` — random-policy steps per
  second, resets included, one process, of the learnable ids ``ipp_gym/SearchSafe-v2``
  (GP, float32 covariance) and ``ipp_gym/SearchSafeOG-v1`` (OG) with the search reward (issue
  26), and ``env_steps_per_s_search_random`` of the recommended id
  ``ipp_gym/SearchSafeProcedural-v0`` (GP, a new world per seed), whose random episodes
  last the whole budget (the thesis ids' end within two steps, so their figures above are
  mostly resets), with ``cartpole_steps_per_s_rl`` measured in the same group;
  ``env_steps_per_s_search_v1_random`` — the same for ``SearchSafeProcedural-v1`` (the id to
  learn on since issue 26's point 5), whose random episodes end at their first contact,
  within one to three steps: its figure is mostly resets (a reset pins the GP prior under
  the episode's new buildings, ~20 ms of a float64 rank-k downdate), reported without a target;
  ``env_steps_per_s_gp_random_v0`` — the same for ``SearchSafe-v0`` (float64, the
  training records' id); ``env_pickle_mb`` — the pickled size of a SearchSafe-v1 env
  mid-episode (``_before_reset`` too; ``_v0`` for SearchSafe-v0); ``render_fps_rgb_array``
  — ``render()`` calls per second of that env in ``rgb_array`` mode;
  ``env_{gp,og}_random_vs_cartpole`` — the two throughputs over CartPole's in the same run;
  ``env_gp_update_bound_steps_per_s`` — the ceiling the GP map's updates alone put on
  SearchSafe-v1's throughput: 1 / (``env_gp_updates_per_step`` × ``env_gp_update_ms``),
  the second the mean time of one of the env's own updates, its recorded looks fused again
  alone into the prior (one BLAS thread); ``env_gp_update_syrk_ms`` — the update's O(n²m)
  part alone, one syrk (in the map's precision, ssyrk for v1) of n ×
  ``env_gp_update_cells_mean`` (the symmetric downdate P − XXᵀ, the cheapest dense form);
  ``env_gp_update_bound_steps_per_s_v0`` and ``env_gp_update_ms_v0`` — the same for
  SearchSafe-v0 (dsyrk).
* ``replan_to_flight_time_ratio`` (median over one episode's decisions; ``_max`` too),
  ``replan_wall_s_median``, ``replan_flight_s_median`` — one replan of the default IPP
  planner (``configs/agents/ipp.yaml``) on ``people_one_side`` against the flight time of
  the plan it returns (cut at the budget).
* ``camera_fps`` — frames rendered (pybullet TinyRenderer), detected (OpenCV) and projected
  into cells per second by the camera sensor of ``green_blobs_camera`` at its default
  resolution (240 × 320), random poses in the flight band, scene built beforehand;
  ``camera_cells_per_s`` — cells updated (past the pixel consensus) per second of that;
  ``camera_render_ms`` — the ``getCameraImage`` call alone; ``camera_scene_build_ms`` —
  the scene (textured ground + obstacles) from scratch; ``camera_shot_ms`` and
  ``sensor_shot_ms`` — a predicted look (no rendering) of the camera sensor and of the
  simulated sensor of ``people_one_side_camera`` from the same poses (its building in the
  way); ``los_raytest_ms_1600`` and
  ``los_distance_field_ms_1600`` — line of sight to all 1600 cell centres by pybullet rays
  and by the World's distance field on ``random_tall_15`` (medians over poses).
* ``harness_parallel_efficiency_2w`` — the experiment harness's parallel efficiency at 2
  worker processes against 1, t1 / (2·t2), on the same batch of 8 short trials (the default
  IPP planner on ``people_one_side``, 8 seeds, 40 s budget: ~2 s each; worker start-up, file
  writes and the parent's bookkeeping included); ``harness_batch_s_1w``, ``harness_batch_s_2w``
  the two wall times (best of two interleaved runs each); ``harness_worker_busy_2w`` the
  share of the two workers' time spent inside trials (the trials' own wall times over
  2·t2: what start-up, bookkeeping and the tail leave idle); ``harness_load_avg_before``
  the 1-minute load average when it started. Other load on the machine shows in the
  efficiency first (where sessions share the cores, 2 workers get no more CPU than 1):
  read it on a quiet machine.
* ``growth_local_update_ms_{1600,10000,40000,160000}`` — one ``local_gp`` update of 150
  cells (a compact footprint at a random place; median of 22 after 2) on square fields of
  those sizes at 0.75 m; ``growth_local_mb_touched_{n}`` the MB its windows then hold and
  ``growth_local_mb_all_windows_{n}`` with every window stored (its upper bound);
  ``growth_dense_update_ms_{1600,10000}`` the dense map's update (where its covariance fits
  comfortably) and ``growth_dense_mb_{n}`` its covariance's size (n² float64: computed, not
  allocated); ``map_update_ms_160k_m150`` = ``growth_local_update_ms_160000``. The script
  prints them as one table after the figures.
* ``large_field_peak_rss_gb``, ``large_field_step_s`` (median env step),
  ``large_field_replan_to_flight_ratio`` (all replans' wall time over all plans' flight
  time), ``large_field_replan_wall_s_median``, ``large_field_decisions``,
  ``large_field_windows_stored``, ``large_field_episode_wall_s`` — one whole episode of the
  default IPP planner on ``large_field`` (160,000 cells, ``local_gp``) in a fresh process,
  at ``large_field_episode_budget_s`` (the experiment's quick budget, 1,500 s).
* ``scalable_vs_dense_final_rse_ratio_{ipp,coverage,random}`` — Fig. 6.11's planners on
  ``people_one_side`` (40 × 40 cells) with ``local_gp`` against the dense GP, seeds 0–3:
  the ratio of the mean final RSE; ``scalable_vs_dense_final_rse_ratio`` the one farthest
  from 1 (target: within 5 %); ``scalable_vs_dense_same_ordering`` 1 when the planners'
  ordering by final RSE is the same on both maps, ``scalable_vs_dense_ordering`` that
  ordering (best first).
* ``train_steps_per_s_1w``, ``train_steps_per_s_2w`` — env steps per second of training
  (``ipp_gym.agents.rl_train``: PPO with the belief CNN on ``ipp_gym/Search-v0``, one-waypoint
  actions, 128 steps and one update, starting from the shipped policy so that episodes are
  whole flights) with 1 and 2 ``SubprocVecEnv`` worker processes (one BLAS/torch thread
  each; start-up excluded); ``train_parallel_speedup_2w`` their ratio;
  ``train_cpu_parallel_ratio_2p`` two busy-loop processes against one in the same run (2 on
  an idle 2-core machine, ~1 when other load holds the cores: read the speedup against it).
  Needs the rl extra (the group is empty without it).
* ``reference_replan_to_flight_ratio`` — issue 28: the reference planner (``lookahead``)'s
  median replan wall time over the flight time of the leg it plans, the worse of the default
  world and ``large_field`` (a 300 s episode), each also as ``..._default`` /
  ``..._large_field`` with ``reference_replan_wall_s_median_*`` (target ≤ 0.1);
  ``leaderboard_trial_wall_s`` the summed wall time of the trials recorded under
  ``results/leaderboard`` (``leaderboard_trials_recorded`` of them; absent when the board has
  not been run in this working directory).
* Issue 29, learning at scale (group ``learning``): ``learning_env_steps_per_s_gp_random`` —
  random-policy steps per second, resets included, one process, of the learning id
  (``ipp_gym.LEARNING_ENV_ID``, ``SearchSafeProcedural-v2``: v1 on the learning map) beside
  ``learning_dense_env_steps_per_s_gp_random`` (v1, the dense map) and their ratio
  ``learning_vs_dense_steps_ratio``; ``vec_async_speedup_2w`` — ``gym.make_vec`` with 2 async
  envs of the learning id (its own autoreset, batched random actions; transitions counted,
  not the autoreset's reset calls) over one env stepped as above (``vec_sync_steps_per_s_1``,
  ``vec_async_steps_per_s_2w``; ``vec_cpu_parallel_ratio_2p`` the busy-loop yardstick of the
  cores free in the same run); ``vec_async_speedup_2w_pinned`` the same with each worker held
  to its own CPU; ``vec_lockstep_ceiling_2w`` what lock-step stepping of 2 envs allows at
  most, from one env's call times (``vec_call_ms_mean``, ``vec_call_cv``): each vector step
  waits for the slower of two calls; ``vec_lockstep_cpu_inflation_2w`` a step call's own CPU
  time when 2 envs step at once in async workers over one env's alone
  (``vec_call_cpu_ms_lockstep_2w``, ``vec_call_cpu_ms_alone``: 1 where the two cores do not
  slow each other), and ``vec_lockstep_ceiling_2w_here`` the ceiling divided by it, what
  lock-step stepping can reach on this machine with free hand-offs;
  ``learning_map_vs_dense_final_rse_ratio_{ipp,coverage,random}`` — Fig. 6.11's planners on
  ``people_one_side`` with the learning map (``ipp_gym.LEARNING_MAP``) against the dense GP,
  seeds :data:`LEARNING_ACCURACY_SEEDS`: the ratio of the mean final RSE, and the one farthest
  from 1 as ``learning_map_vs_dense_final_rse_ratio`` (target within 2 %), and
  ``..._{planner}_seed_se`` the standard error of the per-seed ratios' mean (how finely
  the seeds resolve it; 52 seeds bring the IPP planner's to about 0.01). Group ``ppo``:
  ``ppo_steps_per_s_2w`` — SB3 PPO with its defaults on the learning id in 2 ``SubprocVecEnv``
  workers, one rollout and its update over their wall time (``ppo_rollout_share_2w``,
  ``ppo_wall_s_2w``; ``ppo_update_s_2w`` the update's part and
  ``ppo_update_ceiling_steps_per_s_2w`` the steps over it, the figure with a free env);
  ``ppo_steps_per_s_2env_dummy`` (and its companions) the same with the 2 envs stepped in the
  learner's process (SB3's ``DummyVecEnv``, ``make_vec_env``'s default). A group that fails is reported and the others' figures still written.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path
from typing import Callable

import numpy as np

BENCHMARKS: dict[str, Callable[[], dict]] = {}


def benchmark(name: str):
    def deco(fn):
        BENCHMARKS[name] = fn
        return fn

    return deco


def _best_ms(fn: Callable[[], object], repeats: int = 5, setup: Callable[[], object] | None = None) -> float:
    """Median wall time [ms] of ``fn(setup())`` over ``repeats`` runs (setup untimed)."""
    times = []
    for _ in range(repeats):
        arg = setup() if setup else None
        t0 = time.perf_counter()
        fn(arg) if setup else fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def _thesis_gp():
    from ipp_gym.grid import Grid
    from ipp_gym.maps import GaussianProcessMap
    from ipp_gym.sensors import GaussianNoise

    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)
    return grid, GaussianProcessMap(grid, GaussianNoise(a=1.0, b=0.05), prior_mean=0.1)


def _block(grid, rng, m: int) -> np.ndarray:
    """m cells forming a compact rectangle at a random place (a camera footprint's shape)."""
    w = int(np.ceil(np.sqrt(m * 1.5)))
    h = int(np.ceil(m / w))
    x0 = rng.integers(0, grid.nx - w + 1)
    y0 = rng.integers(0, grid.ny - h + 1)
    iy, ix = np.mgrid[y0 : y0 + h, x0 : x0 + w]
    return np.sort((iy * grid.nx + ix).ravel()[:m])


def _selector(idx, n: int) -> np.ndarray:
    h = np.zeros((len(idx), n))
    h[np.arange(len(idx)), idx] = 1.0
    return h


def _dense_update_naive(mu, p, idx, z, r):
    """The textbook order: (K H) P is an n×n times n×n product, O(n³)."""
    h = _selector(idx, len(mu))
    s = h @ p @ h.T + np.diag(r)
    k = p @ h.T @ np.linalg.inv(s)
    return mu + k @ (z - h @ mu), p - k @ h @ p


def _dense_update(mu, p, idx, z, r):
    """The same dense formula in its cheapest order: B = P Hᵀ (n²m), S = H B + R (nm²),
    K = B S⁻¹ by a Cholesky solve (nm²), P⁺ = P − K Bᵀ (n²m)."""
    from scipy.linalg import cho_factor, cho_solve

    h = _selector(idx, len(mu))
    b = p @ h.T
    s = h @ b + np.diag(r)
    k = cho_solve(cho_factor(s), b.T).T
    return mu + k @ (z - h @ mu), p - k @ b.T


def _core_gflops() -> float:
    """Multiply-adds per second (×1e-9) of one core: the best of a few 1000² DGEMMs."""
    rng = np.random.default_rng(0)
    a, b = rng.random((1000, 1000)), rng.random((1000, 1000))
    ms = _best_ms(lambda: a @ b, repeats=5)
    return 1000.0 ** 3 / (ms * 1e-3) / 1e9


@benchmark("gp")
def bench_gp() -> dict:
    from ipp_gym.sensors import Measurement, Shot

    rng = np.random.default_rng(0)
    grid, base = _thesis_gp()
    # a realistic state: a few looks already fused
    for _ in range(5):
        c = _block(grid, rng, 200)
        base.update(Measurement(c, (rng.random(len(c)) < 0.1).astype(float), 10.0))
    out: dict = {}
    full = base.covariance
    n = full.shape[0]
    gflops = _core_gflops()
    out["core_gflops"] = gflops
    for m in (50, 150, 400):
        idx = _block(grid, rng, m)
        z = (rng.random(m) < 0.2).astype(float)
        meas = Measurement(idx, z, 12.0)
        r = np.full(m, base.noise.variance(12.0))
        fast = _best_ms(lambda mp: mp.update(meas), repeats=7, setup=base.copy)
        dense = _best_ms(lambda: _dense_update(base.mean, full, idx, z, r), repeats=3)
        naive = _best_ms(lambda: _dense_update_naive(base.mean, full, idx, z, r), repeats=3)
        out[f"gp_update_ms_m{m}"] = fast
        out[f"gp_dense_update_ms_m{m}"] = dense
        out[f"gp_update_speedup_m{m}"] = dense / fast
        out[f"gp_dense_naive_update_ms_m{m}"] = naive
        out[f"gp_update_speedup_naive_m{m}"] = naive / fast
        out[f"gp_update_fraction_of_peak_m{m}"] = (n * n * m / (gflops * 1e9) * 1e3) / fast

    t0 = time.perf_counter()
    base.p_squared()
    out["p_squared_ms"] = 1e3 * (time.perf_counter() - t0)

    def sequential(shots):
        mp = base.copy()
        for s in shots:
            mp.update(Measurement(s.cells, np.zeros(len(s.cells)), s.height))
        return base.trace() - mp.trace()

    # A candidate's shots lie along its path, so consecutive footprints overlap; the
    # "disjoint" variant scatters them at random, the worst case for the merged form.
    for label, shots in (("", _path_shots(grid, rng)), ("_disjoint", [Shot(_block(grid, rng, 150), float(h)) for h in np.linspace(6, 22, 9)])):
        fast = _best_ms(lambda: base.gain(shots), repeats=9)
        seq = _best_ms(lambda: sequential(shots), repeats=3)
        out[f"candidate_gain_ms_9shot_m150{label}"] = fast
        out[f"candidate_sequential_ms_9shot_m150{label}"] = seq
        out[f"candidate_gain_speedup_9shot_m150{label}"] = seq / fast
        out[f"candidate_unique_cells_9shot_m150{label}"] = int(len(np.unique(np.concatenate([s.cells for s in shots]))))
    return out


def _path_shots(grid, rng, n_shots: int = 9, m: int = 150, step_cells: int = 4):
    """9 footprints of m cells whose centres walk a random path, ``step_cells`` apart."""
    from ipp_gym.sensors import Shot

    w = int(np.ceil(np.sqrt(m * 1.5)))
    h = int(np.ceil(m / w))
    x, y = grid.nx // 2 - w // 2, grid.ny // 2 - h // 2
    heading = rng.uniform(0, 2 * np.pi)
    shots = []
    for k in range(n_shots):
        iy, ix = np.mgrid[y : y + h, x : x + w]
        shots.append(Shot(np.sort((iy * grid.nx + ix).ravel()[:m]), float(8 + k)))
        heading += rng.normal(0, 0.6)
        nx_, ny_ = x + step_cells * np.cos(heading), y + step_cells * np.sin(heading)
        if not (0 <= nx_ <= grid.nx - w and 0 <= ny_ <= grid.ny - h):
            heading += np.pi
            nx_, ny_ = x + step_cells * np.cos(heading), y + step_cells * np.sin(heading)
        x = int(np.clip(round(nx_), 0, grid.nx - w))
        y = int(np.clip(round(ny_), 0, grid.ny - h))
    return shots


def _steps_per_s(make, seconds: float = 4.0, seed: int = 0, windows: int = 3) -> float:
    """Random-action env steps per second (resets included, as an agent sees them): the
    best of ``windows`` consecutive windows of ``seconds / windows`` each, one env going
    on through them. The machines are shared and a neighbour's load slows a window by
    up to 2x; the fastest window is the code's rate (as timeit's best of repeats), and
    CartPole, the yardstick, is measured the same way."""
    env = make()
    env.action_space.seed(seed)
    env.reset(seed=seed)
    episode = 0
    best = 0.0
    for _ in range(windows):
        n = 0
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < seconds / windows:
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            n += 1
            if term or trunc:
                episode += 1
                env.reset(seed=seed + episode)
        best = max(best, n / (time.perf_counter() - t0))
    return best


@benchmark("env")
def bench_env() -> dict:
    import gymnasium as gym

    import ipp_gym  # noqa: F401  (registers the ids)

    out = {
        "cartpole_steps_per_s": _steps_per_s(lambda: gym.make("CartPole-v1"), seconds=2.0),
        "env_steps_per_s_gp": _steps_per_s(lambda: gym.make("ipp_gym/Search-v0")),
        "env_steps_per_s_og": _steps_per_s(lambda: gym.make("ipp_gym/SearchOG-v0")),
    }
    out["env_gp_vs_cartpole"] = out["env_steps_per_s_gp"] / out["cartpole_steps_per_s"]
    out["env_og_vs_cartpole"] = out["env_steps_per_s_og"] / out["cartpole_steps_per_s"]
    return out


def _gp_update_bound(steps: int = 150, seed: int = 0, env_id: str = "ipp_gym/SearchSafe-v1") -> dict:
    """What the GP map's Kalman updates alone allow a random policy on ``env_id``. The
    looks the env fuses over ``steps`` random steps are recorded (the measurements as the
    env draws them), then fused again, alone, into fresh copies of the episode's prior and
    timed: ``env_gp_update_bound_steps_per_s`` = 1 / (updates per step × the mean time of
    one update), the ceiling no saving elsewhere in the step can lift.
    ``env_gp_update_syrk_ms`` is the update's O(n²m) part on its own, one dsyrk at the
    looks' mean size m in the map's precision (the cheapest dense form of the downdate
    P − XXᵀ)."""
    import gymnasium as gym
    from scipy.linalg import blas
    from threadpoolctl import threadpool_limits

    from ipp_gym.maps import GaussianProcessMap

    looks: list = []
    original = GaussianProcessMap.update

    def recording(self, measurement):
        looks.append(measurement)
        return original(self, measurement)

    env = gym.make(env_id)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    prior = env.unwrapped.instance.new_belief()
    dtype = prior._cov.dtype
    GaussianProcessMap.update = recording  # a look's fusion (not the prior's obstacle pseudo-reading)
    try:
        episode = 0
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                episode += 1
                env.reset(seed=seed + episode)
    finally:
        GaussianProcessMap.update = original
    looks = [m for m in looks if len(m.cells)]
    per_step = len(looks) / steps
    sizes = [len(m.cells) for m in looks]
    with threadpool_limits(1):
        best = float("inf")
        for _ in range(2):  # the same looks into fresh priors, in chunks of one episode's length
            total = 0.0
            for k in range(0, len(looks), 25):
                belief = prior.copy()
                t0 = time.perf_counter()
                for m in looks[k:k + 25]:
                    belief.update(m)
                total += time.perf_counter() - t0
            best = min(best, total)
        update_ms = 1e3 * best / max(len(looks), 1)
        n_cells = prior.grid.n
        m_mean = int(round(float(np.mean(sizes)))) if sizes else 1
        x = np.asfortranarray(np.random.default_rng(seed).standard_normal((n_cells, m_mean)), dtype=dtype)
        c = np.asfortranarray(np.eye(n_cells), dtype=dtype)
        (syrk,) = blas.get_blas_funcs(("syrk",), (c,))
        syrk_ms = _best_ms(lambda: syrk(-1.0, x, beta=1.0, c=c, trans=0, lower=0, overwrite_c=1), repeats=7)
    return {
        "env_gp_updates_per_step": per_step,
        "env_gp_update_cells_mean": float(np.mean(sizes)) if sizes else 0.0,
        "env_gp_update_ms": update_ms,
        "env_gp_update_syrk_ms": syrk_ms,
        "env_gp_update_bound_steps_per_s": 1e3 / (per_step * update_ms) if per_step else float("inf"),
    }


def _make_quietly(env_id: str):
    """``gymnasium.make`` without Gymnasium's "out of date" warning: the speed script
    measures SearchSafe-v0 beside v1 on purpose (the training records' id)."""
    import gymnasium as gym

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return gym.make(env_id)


@benchmark("env_rl")
def bench_env_rl() -> dict:
    """What an RL user sees: random-policy throughput of the learnable ids (resets
    included, one process, the env's default one BLAS thread) beside CartPole, the pickled
    size of an env mid-episode, and rgb_array frames per second."""
    import pickle

    import gymnasium as gym

    import ipp_gym  # noqa: F401  (registers the ids)

    out = {
        "cartpole_steps_per_s_rl": _steps_per_s(lambda: gym.make("CartPole-v1"), seconds=2.0),
        "env_steps_per_s_gp_random": _steps_per_s(lambda: gym.make("ipp_gym/SearchSafe-v2"), seconds=6.0),
        "env_steps_per_s_og_random": _steps_per_s(lambda: gym.make("ipp_gym/SearchSafeOG-v1"), seconds=4.0),
        "env_steps_per_s_search_random": _steps_per_s(lambda: _make_quietly("ipp_gym/SearchSafeProcedural-v0"),
                                                      seconds=6.0),
        "env_steps_per_s_search_v1_random": _steps_per_s(lambda: gym.make("ipp_gym/SearchSafeProcedural-v1"),
                                                         seconds=6.0),
        "env_steps_per_s_gp_random_v0": _steps_per_s(lambda: _make_quietly("ipp_gym/SearchSafe-v0"), seconds=6.0),
    }
    out.update(_gp_update_bound())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # Gymnasium: "v0 is out of date" (on purpose)
        v0 = _gp_update_bound(env_id="ipp_gym/SearchSafe-v0")
    out["env_gp_update_ms_v0"] = v0["env_gp_update_ms"]
    out["env_gp_update_bound_steps_per_s_v0"] = v0["env_gp_update_bound_steps_per_s"]
    out["env_og_random_vs_cartpole"] = out["env_steps_per_s_og_random"] / out["cartpole_steps_per_s_rl"]
    out["env_gp_random_vs_cartpole"] = out["env_steps_per_s_gp_random"] / out["cartpole_steps_per_s_rl"]
    for suffix, env_id in (("", "ipp_gym/SearchSafe-v1"), ("_v0", "ipp_gym/SearchSafe-v0")):
        env = _make_quietly(env_id)
        env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(5):
            env.step(env.action_space.sample())
        out[f"env_pickle_mb{suffix}"] = len(pickle.dumps(env)) / 1e6
    fresh = gym.make("ipp_gym/SearchSafe-v1")
    out["env_pickle_mb_before_reset"] = len(pickle.dumps(fresh)) / 1e6
    env = gym.make("ipp_gym/SearchSafe-v1", render_mode="rgb_array")
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(8):
        env.step(env.action_space.sample())
    env.render()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 2.0:
        env.render()
        n += 1
    out["render_fps_rgb_array"] = n / (time.perf_counter() - t0)
    return out


def _timed_episode(env, agent, seed: int = 0):
    """One episode: each decision's wall time, the flight time of the plan it returned (cut at
    the budget) and the env step's wall time, as arrays, and the last step's info."""
    obs, info = env.reset(seed=seed)
    agent.reset(env.planning_context(), seed)
    walls, flights, steps = [], [], []
    done = False
    while not done and not getattr(agent, "finished", False):  # (a landed agent stops, as in run_episode)
        ctx = env.planning_context()
        t0 = time.perf_counter()
        action = agent.act(obs, ctx)
        walls.append(time.perf_counter() - t0)
        traj = ctx.plan(ctx.mapping.to_waypoints(action))
        flights.append(min(traj.duration, ctx.remaining_s))
        t0 = time.perf_counter()
        obs, _, term, trunc, info = env.step(action)
        steps.append(time.perf_counter() - t0)
        done = term or trunc
    return np.array(walls), np.array(flights), np.array(steps), info


@benchmark("planner")
def bench_planner() -> dict:
    """Wall time of one replan of the default IPP planner against the flight time of the
    plan it returns, over the decisions of one episode on the thesis scenario."""
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.envs import SearchEnv

    walls, flights, _, _ = _timed_episode(SearchEnv("people_one_side"), make_agent("ipp"))
    return {
        "replan_wall_s_median": float(np.median(walls)),
        "replan_flight_s_median": float(np.median(flights)),
        "replan_to_flight_time_ratio": float(np.median(walls / np.maximum(flights, 1e-6))),
        "replan_to_flight_time_ratio_max": float(np.max(walls / np.maximum(flights, 1e-6))),
    }


@benchmark("reference")
def bench_reference() -> dict:
    """Issue 28: the reference planner's replan wall time against the flight time of the leg
    it plans (median over one episode's decisions), on the default world and on large_field
    (a 300 s episode: the ratio is per decision, so a shorter flight measures the same
    thing), and the leaderboard's wall time as recorded in results/leaderboard (the summed
    wall time of its trials; absent when it has not been run here)."""
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.config import load_scenario, with_overrides
    from ipp_gym.envs import SearchEnv

    out = {}
    worst = 0.0
    for label, cfg in (("default", load_scenario("people_one_side")),
                       ("large_field", with_overrides(load_scenario("large_field"), {"flight": {"budget_s": 300.0}}))):
        walls, flights, _, _ = _timed_episode(SearchEnv(cfg), make_agent("lookahead"))
        ratio = float(np.median(walls / np.maximum(flights, 1e-6)))
        out[f"reference_replan_wall_s_median_{label}"] = float(np.median(walls))
        out[f"reference_replan_to_flight_ratio_{label}"] = ratio
        worst = max(worst, ratio)
    out["reference_replan_to_flight_ratio"] = worst
    board = Path("results") / "leaderboard"
    walls_s = [json.loads(f.read_text()).get("wall_s") or 0.0 for f in board.glob("*/*/*/seed_*.json")]
    if walls_s:
        out["leaderboard_trial_wall_s"] = float(np.sum(walls_s))
        out["leaderboard_trials_recorded"] = len(walls_s)
    return out


@benchmark("camera")
def bench_camera() -> dict:
    """The rendering camera (ipp_gym.sim): frames and cells per second, predicted looks, rays."""
    from ipp_gym.scenario import build
    from ipp_gym.sensors import Sensor
    from ipp_gym.sim.scene import Scene

    inst = build("green_blobs_camera", 0)
    cam, grid, world = inst.sensor, inst.grid, inst.world
    rng = np.random.default_rng(0)
    lo = [grid.x_min + 1, grid.y_min + 1, world.min_height_m]
    hi = [grid.x_max - 1, grid.y_max - 1, world.max_height_m]
    poses = rng.uniform(lo, hi, (40, 3))
    cam.frame(poses[0], grid, world, inst.truth)  # imports, builds and caches the scene
    t0 = time.perf_counter()
    Scene(world, grid, inst.truth, style=cam.style, texels_per_cell=cam.texels_per_cell).close()
    build_ms = 1e3 * (time.perf_counter() - t0)
    cells = 0
    t0 = time.perf_counter()
    for p in poses:
        cells += len(cam.frame(p, grid, world, inst.truth, exclude=inst.obstacle_mask).cells)
    dt = time.perf_counter() - t0
    scene = cam.scene(world, grid, inst.truth)
    w, h = cam.pinhole.resolution_px
    render = []
    for p in poses[:10]:
        view, proj, _ = cam.pinhole.matrices(p)
        t1 = time.perf_counter()
        scene.render(view, proj, w, h)
        render.append(time.perf_counter() - t1)
    # predicted looks where line of sight matters: the Fig. 5.10 world and its camera
    people = build("people_one_side_camera", 0)
    pc = people.sensor
    sim = Sensor(camera=pc.camera, noise=pc.noise, classifier=pc.classifier, measurement=pc.measurement,
                 frequency_hz=pc.frequency_hz)  # the simulated sensor of the same scenario
    free = poses[people.world.signed_distance(poses) > people.world.uav_radius_m]
    args = (people.grid, people.world, people.obstacle_mask)
    shot_ms = _best_ms(lambda: [pc.shot(p, *args) for p in free], repeats=3) / len(free)
    sim_ms = _best_ms(lambda: [sim.shot(p, *args) for p in free], repeats=3) / len(free)

    tall = build("random_tall_15", 0)
    ray_ms, df_ms = [], []
    with Scene(tall.world) as sight:
        for p in rng.uniform(lo, hi, (20, 3)):
            if tall.world.signed_distance(p[None])[0] < tall.world.uav_radius_m:
                continue
            t1 = time.perf_counter()
            sight.line_of_sight(p, tall.grid.centers3d)
            t2 = time.perf_counter()
            tall.world.line_of_sight(p, tall.grid.centers3d)
            t3 = time.perf_counter()
            ray_ms.append(t2 - t1)
            df_ms.append(t3 - t2)
    return {
        "camera_fps": len(poses) / dt,
        "camera_cells_per_s": cells / dt,
        "camera_render_ms": 1e3 * float(np.median(render)),
        "camera_scene_build_ms": build_ms,
        "camera_shot_ms": shot_ms,
        "sensor_shot_ms": sim_ms,
        "los_raytest_ms_1600": 1e3 * float(np.median(ray_ms)),
        "los_distance_field_ms_1600": 1e3 * float(np.median(df_ms)),
    }


@benchmark("harness")
def bench_harness() -> dict:
    """The same 8 short trials through the harness with 1 and with 2 worker processes."""
    import tempfile

    from ipp_gym.experiments.config import ExperimentConfig
    from ipp_gym.experiments.harness import run_experiment

    exp = ExperimentConfig.model_validate({"name": "speed_harness", "scenarios": ["people_one_side"],
                                           "agents": ["ipp"], "trials": 8, "budget_s": 40})
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    times: dict[int, list[float]] = {1: [], 2: []}
    busy: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(2):  # interleaved, the best of two each: other load on the machine shifts both
            for workers in (1, 2):
                t0 = time.perf_counter()
                summary = run_experiment(exp, f"{tmp}/{rep}_w{workers}", workers=workers, progress=False,
                                         log=lambda _: None)
                times[workers].append(time.perf_counter() - t0)
                assert summary.ran == 8 and not summary.failed, summary
                if workers == 2:  # the trials' own wall times, from their sidecars
                    walls = [json.loads(p.read_text())["wall_s"] for p in summary.folder.rglob("seed_*.json")]
                    busy.append(sum(walls) / (2 * times[2][-1]))
    t1, t2 = min(times[1]), min(times[2])
    return {"harness_batch_s_1w": t1, "harness_batch_s_2w": t2, "harness_parallel_efficiency_2w": t1 / (2 * t2),
            "harness_worker_busy_2w": max(busy), "harness_load_avg_before": load}


@benchmark("train")
def bench_train() -> dict:
    """Training env steps per second of a short PPO run (``ipp_gym.agents.rl_train``) with 1 and 2
    worker processes, side by side; empty without the rl extra."""
    try:
        from ipp_gym.agents.rl_train import measure_train_steps_per_s
    except ImportError:
        return {}
    one = measure_train_steps_per_s(1, steps=128)
    two = measure_train_steps_per_s(2, steps=128)
    return {"train_steps_per_s_1w": one, "train_steps_per_s_2w": two, "train_parallel_speedup_2w": two / one,
            "train_cpu_parallel_ratio_2p": _cpu_parallel_ratio()}


def _vec_steps_per_s(make, seconds: float = 6.0, seed: int = 0, windows: int = 3) -> float:
    """Env transitions per second of a Gymnasium vector env (its own autoreset), random
    batched actions: the best of ``windows`` windows, as :func:`_steps_per_s`.

    Only transitions count. In Gymnasium 1.x's default autoreset (``NEXT_STEP``) the call
    after an env's episode ends resets that env and ignores its action: that sub-env's
    share of the call is a reset, as the one-env figure's explicit reset is, not a step
    (issue 29: counting it as a step inflated the figure by a third on the learning id, whose
    random episodes last ~3 steps)."""
    venv = make()
    try:
        venv.action_space.seed(seed)
        venv.reset(seed=seed)
        step = _transition_counter(venv)
        best = 0.0
        for _ in range(windows):
            n = 0
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < seconds / windows:
                n += step()
            best = max(best, n / (time.perf_counter() - t0))
        return best
    finally:
        venv.close()


def _transition_counter(venv) -> Callable[[], int]:
    """A function that steps ``venv`` once with random actions and returns how many of its
    sub-envs made a transition: all of them, less (in ``NEXT_STEP`` autoreset) those whose
    episode ended at the call before, which this call only resets."""
    next_step = _autoreset_mode(venv) == "NextStep"
    ended = np.zeros(venv.num_envs, dtype=bool)

    def step() -> int:
        nonlocal ended
        _, _, term, trunc, _ = venv.step(venv.action_space.sample())
        n = venv.num_envs - int(ended.sum()) if next_step else venv.num_envs
        ended = np.logical_or(term, trunc)
        return n

    return step


def _autoreset_mode(venv) -> str:
    mode = getattr(venv, "autoreset_mode", None) or getattr(venv, "metadata", {}).get("autoreset_mode")
    return getattr(mode, "value", str(mode))


def _lockstep_ceiling(make, seconds: float = 4.0, seed: int = 0) -> dict:
    """What lock-step vectorisation of 2 envs could reach with free inter-process calls and
    two free cores: one env's call times, each step and each reset its own call (as the
    default autoreset makes them), paired with the same stream half a run later (an
    independent stretch of episodes): 2·E[t] / E[max(t_a, t_b)], since each vector step waits
    for the slower worker. ``vec_call_ms_mean``, ``vec_call_cv`` (the calls' spread) with it."""
    env = make()
    env.action_space.seed(seed)
    env.reset(seed=seed)
    times: list[float] = []
    episode = 0
    t_end = time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        times.append(time.perf_counter() - t0)
        if term or trunc:
            episode += 1
            t0 = time.perf_counter()
            env.reset(seed=seed + episode)
            times.append(time.perf_counter() - t0)
    t = np.asarray(times)
    return {"vec_lockstep_ceiling_2w": _lockstep_ratio(t),
            "vec_call_ms_mean": float(1e3 * t.mean()), "vec_call_cv": float(t.std() / t.mean())}


def _lockstep_ratio(times) -> float:
    """2·E[t] / E[max(t, t')] with t' the same call times half the run later."""
    t = np.asarray(times, dtype=float)
    return float(2 * t.mean() / np.maximum(t, np.roll(t, t.size // 2)).mean())


def _clocked(make: Callable):
    """``make()`` whose ``step`` puts its own CPU time (this thread's, seconds) in
    ``info["_call_cpu_s"]``: what a call costs the core it runs on, whatever else waits."""
    import gymnasium as gym

    class CallClock(gym.Wrapper):
        def step(self, action):
            c0 = time.thread_time()
            obs, reward, term, trunc, info = self.env.step(action)
            return obs, reward, term, trunc, {**info, "_call_cpu_s": time.thread_time() - c0}

    return CallClock(make())


def _lockstep_cpu_inflation(make: Callable, seconds: float = 2.0, rounds: int = 2, seed: int = 0) -> dict:
    """What a step call costs in CPU time when two envs step in lock-step, over what it costs
    alone: ``make()`` stepped in this process (random actions, resets), then 2 of them in
    ``gym.vector.AsyncVectorEnv`` workers (``gym.make_vec``'s async), alternated ``rounds``
    times; each step call's own thread CPU time, so neither waiting nor the hand-offs nor the
    resets count. 1 where the two cores do not slow each other; above 1 where stepping both at
    once and sleeping between calls slows each core's work (shared caches and memory
    bandwidth, a core woken from idle, the host's other load). ``vec_lockstep_ceiling_2w``
    assumes 1: divided by this it is what lock-step stepping can reach here with free
    hand-offs."""
    from functools import partial

    import gymnasium as gym

    alone: list[float] = []
    both: list[float] = []
    for r in range(rounds):
        env = _clocked(make)
        env.action_space.seed(seed + r)
        env.reset(seed=seed + r)
        t_end = time.perf_counter() + seconds
        episode = 0
        while time.perf_counter() < t_end:
            _, _, term, trunc, info = env.step(env.action_space.sample())
            alone.append(info["_call_cpu_s"])
            if term or trunc:
                episode += 1
                env.reset(seed=seed + r + 1000 * episode)
        env.close()
        venv = gym.vector.AsyncVectorEnv([partial(_clocked, make)] * 2)
        try:
            venv.action_space.seed(seed + r)
            venv.reset(seed=seed + r)
            t_end = time.perf_counter() + seconds
            while time.perf_counter() < t_end:
                _, _, _, _, info = venv.step(venv.action_space.sample())
                if "_call_cpu_s" in info:  # the envs that stepped (not the autoreset's resets)
                    both.extend(np.asarray(info["_call_cpu_s"])[np.asarray(info["__call_cpu_s"])].tolist())
        finally:
            venv.close()
    a, b = float(np.mean(alone)), float(np.mean(both))
    return {"vec_call_cpu_ms_alone": 1e3 * a, "vec_call_cpu_ms_lockstep_2w": 1e3 * b,
            "vec_lockstep_cpu_inflation_2w": b / a}


def _pinned_make(env_id: str, cpu: int):
    """A sub-env factory whose worker process is held to one CPU (``os.sched_setaffinity``)."""
    import gymnasium as gym

    os.sched_setaffinity(0, {cpu})
    return gym.make(env_id)


def _pinned_async(env_id: str, num_envs: int = 2):
    """``AsyncVectorEnv`` of ``env_id`` with worker i held to the i-th CPU this process may
    use (round robin): the same envs as ``gym.make_vec(..., "async")``, the workers pinned."""
    from functools import partial

    import gymnasium as gym

    cpus = sorted(os.sched_getaffinity(0))
    return gym.vector.AsyncVectorEnv([partial(_pinned_make, env_id, cpus[i % len(cpus)]) for i in range(num_envs)])


#: the seeds of the learning map's accuracy check (issue 29), Fig. 6.11's planners on each.
#: The IPP planner plans on the map, so its flights differ between the two maps and its
#: per-seed ratios spread: on 4 seeds (0-3, at 75d7183) their standard deviation was 0.072,
#: a standard error of 0.036, wider than the 2 % target itself. The count is the one that
#: brings that standard error to 0.01 (half the target's width), n = (0.072 / 0.01)^2 = 52,
#: fixed before the 52 seeds were flown; the two map-blind planners fly the same paths on
#: both maps and need no more. About 4 min of the ``learning`` group's run.
LEARNING_ACCURACY_SEEDS = tuple(range(52))


@benchmark("learning")
def bench_learning() -> dict:
    """Issue 29: the learning map and learning throughput (see the module doc)."""
    import gymnasium as gym

    import ipp_gym

    env_id = ipp_gym.LEARNING_ENV_ID
    out: dict = {"learning_env_steps_per_s_gp_random": _steps_per_s(lambda: gym.make(env_id), seconds=6.0),
                 "learning_dense_env_steps_per_s_gp_random":
                     _steps_per_s(lambda: _make_quietly(ipp_gym.LEARNING_DENSE_ID), seconds=6.0)}
    out["learning_vs_dense_steps_ratio"] = (out["learning_env_steps_per_s_gp_random"]
                                            / out["learning_dense_env_steps_per_s_gp_random"])
    one = _steps_per_s(lambda: gym.make(env_id), seconds=6.0)
    two = _vec_steps_per_s(lambda: gym.make_vec(env_id, num_envs=2, vectorization_mode="async"), seconds=6.0)
    out.update(vec_sync_steps_per_s_1=one, vec_async_steps_per_s_2w=two, vec_async_speedup_2w=two / one,
               vec_cpu_parallel_ratio_2p=_cpu_parallel_ratio())
    if hasattr(os, "sched_setaffinity"):
        pinned = _vec_steps_per_s(lambda: _pinned_async(env_id), seconds=6.0)
        out.update(vec_async_steps_per_s_2w_pinned=pinned, vec_async_speedup_2w_pinned=pinned / one)
    out.update(_lockstep_ceiling(lambda: gym.make(env_id)))
    out.update(_lockstep_cpu_inflation(lambda: gym.make(env_id)))
    out["vec_lockstep_ceiling_2w_here"] = out["vec_lockstep_ceiling_2w"] / out["vec_lockstep_cpu_inflation_2w"]
    out.update(_learning_map_accuracy())
    return out


def _learning_map_accuracy() -> dict:
    """Fig. 6.11's planners (:data:`SCALABLE_AGENTS`) on ``people_one_side`` with the dense GP
    and with the learning map (:data:`ipp_gym.LEARNING_MAP`), seeds
    :data:`LEARNING_ACCURACY_SEEDS`: the ratio of the mean final RSE per planner, and the one
    farthest from 1 as ``learning_map_vs_dense_final_rse_ratio``."""
    import ipp_gym
    from ipp_gym.config import load_scenario, with_overrides

    base = load_scenario("people_one_side")
    per_seed: dict = {}
    finals = _planner_finals({"gp": base, "learning": with_overrides(base, ipp_gym.LEARNING_MAP)},
                             LEARNING_ACCURACY_SEEDS, per_seed=per_seed)
    out = _final_rse_ratios(finals, "learning", "learning_map_vs_dense_final_rse_ratio")
    out.update(_seed_ratio_spread(per_seed, "learning", "learning_map_vs_dense_final_rse_ratio"))
    return out


def _seed_ratio_spread(per_seed: dict, kind: str, key: str) -> dict:
    """``{key}_{planner}_seed_se``: the standard error of the mean of the per-seed ratios
    (map ``kind``'s final RSE over the dense map's on the same seed), how finely the seeds
    resolve the planner's ratio: a planner whose flights differ between the maps spreads wide."""
    out: dict = {}
    for name in SCALABLE_AGENTS:
        r = np.asarray(per_seed[(kind, name)]) / np.asarray(per_seed[("gp", name)])
        out[f"{key}_{name}_seed_se"] = float(r.std(ddof=1) / np.sqrt(r.size)) if r.size > 1 else float("nan")
    return out


def _planner_finals(maps: dict, seeds, per_seed: dict | None = None) -> dict:
    """{(map kind, planner): mean final RSE} of Fig. 6.11's planners (:data:`SCALABLE_AGENTS`)
    flown on each scenario config of ``maps`` over ``seeds`` (each seed's final RSE into
    ``per_seed`` under the same key, when given)."""
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.agents.rollout import run_episode
    from ipp_gym.envs import SearchEnv

    finals: dict = {}
    for kind, cfg in maps.items():
        env = SearchEnv(cfg)
        for name in SCALABLE_AGENTS:
            values = [float(run_episode(env, make_agent(name), seed)["curve"][-1]["rse"]) for seed in seeds]
            finals[(kind, name)] = float(np.mean(values))
            if per_seed is not None:
                per_seed[(kind, name)] = values
    return finals


def _final_rse_ratios(finals: dict, kind: str, key: str) -> dict:
    """``{key}_{planner}``: map ``kind``'s mean final RSE over the dense map's ("gp"), per
    planner, and ``key`` the one farthest from 1."""
    out: dict = {}
    worst = 1.0
    for name in SCALABLE_AGENTS:
        ratio = finals[(kind, name)] / finals[("gp", name)]
        out[f"{key}_{name}"] = ratio
        if abs(ratio - 1.0) > abs(worst - 1.0):
            worst = ratio
    out[key] = worst
    return out


@benchmark("ppo")
def bench_ppo() -> dict:
    """Issue 29: ``ppo_steps_per_s_2w``, SB3 PPO with its defaults (``MultiInputPolicy``, 2048
    steps per env per rollout, 10 epochs of batches of 64) on :data:`ipp_gym.LEARNING_ENV_ID`
    with 2 ``SubprocVecEnv`` workers (one BLAS and one torch thread each), learning included:
    the env steps of one whole rollout and its update over their wall time (start-up
    excluded); ``ppo_rollout_share_2w`` the rollout's share of it. Empty without the rl extra."""
    try:
        from ipp_gym.agents.rl_train import measure_ppo_defaults_steps_per_s
    except ImportError:
        return {}
    out = measure_ppo_defaults_steps_per_s()
    out.update(measure_ppo_defaults_steps_per_s(vec_env="dummy"))
    return out


#: the growth table's field sizes [cells] (square fields at 0.75 m: 30, 75, 150, 300 m a side)
GROWTH_SIDES = (40, 100, 200, 400)
#: the dense GP is timed where its covariance fits comfortably (10,000 cells: 0.8 GB)
GROWTH_DENSE_MAX_CELLS = 10_000


def _local_update_ms(side: int, m: int = 150, updates: int = 24, seed: int = 0) -> tuple[float, float, float]:
    """Median ms of a ``local_gp`` update of m cells (compact footprints at random places),
    the MB its windows then hold, and the MB with every window stored (the upper bound)."""
    from ipp_gym.grid import Grid
    from ipp_gym.maps_local import LocalGPMap
    from ipp_gym.sensors import GaussianNoise, Measurement

    grid = Grid(0.0, 0.0, 0.75, side, side)
    local = LocalGPMap(grid, GaussianNoise(a=1.0, b=0.05), prior_mean=0.1)
    rng = np.random.default_rng(seed)
    times = []
    for _ in range(updates):
        idx = _block(grid, rng, m)
        meas = Measurement(idx, (rng.random(m) < 0.1).astype(float), 12.0)
        t0 = time.perf_counter()
        local.update(meas)
        times.append(time.perf_counter() - t0)
    lay = local.layout
    itemsize = np.dtype(local.dtype).itemsize
    full = sum(lay.window(t)[4].size ** 2 for t in range(lay.n_tiles)) * itemsize + 2 * grid.n * 8
    return 1e3 * float(np.median(times[2:])), local.nbytes() / 1e6, full / 1e6


@benchmark("growth")
def bench_growth() -> dict:
    """How a GP update's cost and memory grow with the field: the dense map (where it fits)
    and ``local_gp`` at 1,600, 10,000, 40,000 and 160,000 cells, m = 150."""
    from ipp_gym.grid import Grid
    from ipp_gym.maps import GaussianProcessMap
    from ipp_gym.sensors import GaussianNoise, Measurement

    out: dict = {}
    for side in GROWTH_SIDES:
        n = side * side
        ms, mb, mb_full = _local_update_ms(side)
        out[f"growth_local_update_ms_{n}"] = ms
        out[f"growth_local_mb_touched_{n}"] = mb
        out[f"growth_local_mb_all_windows_{n}"] = mb_full
        out[f"growth_dense_mb_{n}"] = n * n * 8 / 1e6  # its covariance alone (float64)
        if n <= GROWTH_DENSE_MAX_CELLS:
            grid = Grid(0.0, 0.0, 0.75, side, side)
            dense = GaussianProcessMap(grid, GaussianNoise(a=1.0, b=0.05), prior_mean=0.1)
            rng = np.random.default_rng(0)

            def one(_=None):
                idx = _block(grid, rng, 150)
                dense.update(Measurement(idx, (rng.random(150) < 0.1).astype(float), 12.0))

            out[f"growth_dense_update_ms_{n}"] = _best_ms(one, repeats=7)
            del dense
    out["map_update_ms_160k_m150"] = out[f"growth_local_update_ms_{GROWTH_SIDES[-1] ** 2}"]
    return out


def _peak_rss_gb() -> float:
    """This process's peak resident set size [GB]: VmHWM of /proc/self/status, the high-water
    mark of its own address space (getrusage's ru_maxrss survives exec: a child started by a
    big parent would report the parent's peak at the fork)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024 / 1e9
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9  # Linux: kB


def _large_field_episode(budget_s: float, agent: str = "ipp") -> dict:
    """One whole large_field episode of ``agent`` (run in a fresh process by
    :func:`bench_large_field`): its peak RSS, env-step and replan wall times."""
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.config import load_scenario, with_overrides
    from ipp_gym.envs import SearchEnv

    cfg = with_overrides(load_scenario("large_field"), {"flight": {"budget_s": budget_s}})
    env = SearchEnv(cfg)
    walls, flights, steps, info = _timed_episode(env, make_agent(agent))
    belief = env.unwrapped._belief
    return {
        "peak_rss_gb": _peak_rss_gb(),
        "step_s": float(np.median(steps)),
        "replan_to_flight": float(np.sum(walls) / max(float(np.sum(flights)), 1e-6)),
        "replan_wall_s_median": float(np.median(walls)),
        "decisions": int(len(walls)),
        "windows": int(getattr(belief, "windows_stored", -1)),
        "final_rse": float(info.get("rse", np.nan)),
    }


#: the large-field episode's budget: the experiment's quick variant (a tenth of the scenario's)
LARGE_FIELD_BENCH_BUDGET_S = 1500.0


@benchmark("large_field")
def bench_large_field() -> dict:
    """A whole large_field episode (300 m x 300 m, 160,000 cells, ``local_gp``) of the IPP
    planner in a fresh process, at the experiment's quick budget."""
    import subprocess

    code = ("import json, sys; from ipp_gym.experiments import speed; "
            f"print('RESULT' + json.dumps(speed._large_field_episode({LARGE_FIELD_BENCH_BUDGET_S!r})))")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT")), None)
    if proc.returncode != 0 or line is None:
        raise RuntimeError(f"the large_field episode failed (exit {proc.returncode}): {proc.stderr[-2000:]}")
    r = json.loads(line[len("RESULT"):])
    return {
        "large_field_peak_rss_gb": r["peak_rss_gb"],
        "large_field_step_s": r["step_s"],
        "large_field_replan_to_flight_ratio": r["replan_to_flight"],
        "large_field_replan_wall_s_median": r["replan_wall_s_median"],
        "large_field_decisions": r["decisions"],
        "large_field_windows_stored": r["windows"],
        "large_field_episode_budget_s": LARGE_FIELD_BENCH_BUDGET_S,
        "large_field_episode_wall_s": wall,
    }


#: agents and seeds of the scalable-vs-dense comparison (Fig. 6.11's planners)
SCALABLE_AGENTS = ("ipp", "coverage", "random")
SCALABLE_SEEDS = (0, 1, 2, 3)


@benchmark("scalable_vs_dense")
def bench_scalable_vs_dense() -> dict:
    """Fig. 6.11's planners on people_one_side (40 x 40 cells) with the dense GP and with
    ``local_gp``, the same seeds: the ratio of their mean final RSE, per planner and the
    one farthest from 1, and whether the planners' ordering by final RSE is the same."""
    from ipp_gym.config import load_scenario, with_overrides

    base = load_scenario("people_one_side")
    maps = {"gp": base, "local_gp": with_overrides(base, {"map": {"type": "local_gp"}})}
    finals = _planner_finals(maps, SCALABLE_SEEDS)
    out = _final_rse_ratios(finals, "local_gp", "scalable_vs_dense_final_rse_ratio")
    order = {k: tuple(sorted(SCALABLE_AGENTS, key=lambda a: finals[(k, a)])) for k in maps}
    out["scalable_vs_dense_same_ordering"] = int(order["gp"] == order["local_gp"])
    out["scalable_vs_dense_ordering"] = " < ".join(order["local_gp"])
    return out


def _burn(seconds: float) -> int:
    t0 = time.perf_counter()
    n = 0
    while time.perf_counter() - t0 < seconds:
        n += 1
    return n


def _cpu_parallel_ratio(seconds: float = 1.5) -> float:
    """Work done by two busy-loop processes over one in the same time: 2 on an idle 2-core
    machine, ~1 where other load already holds the cores (the yardstick of the speedup)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(1) as pool:
        one = sum(pool.map(_burn, [seconds]))
    with ctx.Pool(2) as pool:
        two = sum(pool.map(_burn, [seconds, seconds]))
    return two / one


TARGETS = {
    "gp_update_speedup_m150": (">=", 10.0),
    "candidate_gain_speedup_9shot_m150": (">=", 5.0),
    "env_steps_per_s_gp": (">=", 20.0),
    "env_steps_per_s_og": (">=", 200.0),
    "env_steps_per_s_gp_random": (">=", 100.0),
    "env_steps_per_s_og_random": (">=", 2000.0),  # issue 29 (issue 23: 1,000)
    "env_steps_per_s_search_random": (">=", 100.0),
    "render_fps_rgb_array": (">=", 10.0),
    "replan_to_flight_time_ratio": ("<=", 1.0),
    "harness_parallel_efficiency_2w": (">=", 0.8),
    "large_field_peak_rss_gb": ("<=", 4.0),
    "large_field_replan_to_flight_ratio": ("<=", 0.1),
    "reference_replan_to_flight_ratio": ("<=", 0.1),
    "scalable_vs_dense_same_ordering": (">=", 1),
    "learning_env_steps_per_s_gp_random": (">=", 500.0),
    "vec_async_speedup_2w": (">=", 1.6),
    "ppo_steps_per_s_2w": (">=", 280.0),
}
#: targets on the distance from 1 (a ratio that should be 1 within a tolerance)
NEAR_ONE = {"scalable_vs_dense_final_rse_ratio": 0.05, "learning_map_vs_dense_final_rse_ratio": 0.02}


def _format(figures: dict) -> str:
    lines = [f"{'figure':44s} {'value':>12s}  target"]
    lines.append("-" * 70)
    for k, v in figures.items():
        tgt = ""
        if k in TARGETS:
            op, t = TARGETS[k]
            ok = v >= t if op == ">=" else v <= t
            tgt = f"{op} {t:g}  {'ok' if ok else 'MISSED'}"
        elif k in NEAR_ONE:
            ok = abs(v - 1.0) <= NEAR_ONE[k]
            tgt = f"1 ± {NEAR_ONE[k]:g}  {'ok' if ok else 'MISSED'}"
        val = f"{v:12.4g}" if isinstance(v, float) else f"{v!s:>12s}"
        lines.append(f"{k:44s} {val}  {tgt}")
    return "\n".join(lines)


def _growth_table(figures: dict) -> str:
    """The growth figures as one table (empty without the growth group)."""
    sides = [s for s in GROWTH_SIDES if f"growth_local_update_ms_{s * s}" in figures]
    if not sides:
        return ""
    lines = ["| cells | field | local_gp update [ms] | local_gp MB (touched / every window) | dense update [ms] | dense covariance MB |",
             "|---|---|---|---|---|---|"]
    for side in sides:
        n = side * side
        dense = figures.get(f"growth_dense_update_ms_{n}")
        lines.append(f"| {n:,} | {side * 0.75:g} m | {figures[f'growth_local_update_ms_{n}']:.1f} | "
                     f"{figures[f'growth_local_mb_touched_{n}']:.0f} / {figures[f'growth_local_mb_all_windows_{n}']:.0f} | "
                     f"{'–' if dense is None else f'{dense:.1f}'} | {figures[f'growth_dense_mb_{n}']:,.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.speed", description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH", help="write the figures as a flat JSON object")
    parser.add_argument("--only", nargs="*", choices=sorted(BENCHMARKS), help="run only these groups")
    parser.add_argument("--threads", type=int, default=1, help="BLAS threads (default 1: one core)")
    args = parser.parse_args(argv)

    from threadpoolctl import threadpool_limits

    # threadpool_limits reaches only the BLAS libraries loaded when it is entered, and
    # SciPy ships its own OpenBLAS beside NumPy's: load both first (else the maps' LAPACK
    # calls run on every core, and two threads on a busy 2-core machine made a 525-cell
    # Cholesky 50x slower)
    import scipy.linalg  # noqa: F401
    import ipp_gym.maps  # noqa: F401

    figures: dict = {}
    failed: list[str] = []
    with threadpool_limits(limits=args.threads):
        for name in args.only or list(BENCHMARKS):
            try:
                figures.update(BENCHMARKS[name]())
            except Exception as exc:  # one group's failure loses no other group's figures
                failed.append(name)
                print(f"speed: group {name!r} failed: {type(exc).__name__}: {exc}", file=sys.stderr)
    print(f"ipp-gym speed benchmark — python {platform.python_version()}, numpy {np.__version__}, "
          f"BLAS threads {args.threads}")
    print(_format(figures))
    growth = _growth_table(figures)
    if growth:
        print()
        print(growth)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2, sort_keys=True)
        print(f"wrote {args.json}")
    if failed:
        print(f"speed: {len(failed)} group(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
