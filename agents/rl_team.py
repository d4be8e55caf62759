"""A shared-parameter PPO policy for UAV teams (issue 7): SuperSuit + stable-baselines3.

One policy flies every UAV of the multi-UAV env (:class:`ipp_gym.envs.multi.MultiSearchEnv`).
SuperSuit turns the PettingZoo team env into a vector env whose sub-envs are the UAVs
(``MarkovVectorEnv``), several copies of it are concatenated in worker processes
(``MakeCPUAsyncConstructor``: ``ProcConcatVec``), and SB3's PPO trains on the result as if
every UAV were an env of its own, all sharing the network.

* :class:`TeamTrainingEnv` — the PettingZoo env the learner sees. Per UAV: the shared
  belief, its pose, the budget and its nearest teammate (:func:`nearest_teammate`: the
  offset in normalised coordinates and a presence flag, so the same network flies teams of
  any size, a single UAV included); one target point per decision, flown as a straight leg
  of at least ``min_leg_m`` (:func:`ipp_gym.agents.rl_env.leg_action`, as the single-UAV policy); the
  reward of every UAV is the drop of the team map's RSE (cooperative; ground truth in the
  reward only), less ``collision_penalty`` for a UAV that touched something or a teammate.
  A contact or the spent budget ends the episode for the whole team (so SuperSuit sees a
  fixed set of agents); episode ``k`` of copy ``i`` is reset with seed
  ``seed_start + i + k · stride``, disjoint from the harness's test seeds.
* :class:`TeamPPOAgent` (``type: ppo_team``) — the policy behind the Agent interface: one per
  UAV inside :class:`ipp_gym.agents.team.TeamAgent` (every member loads the same checkpoint), or
  alone on SearchEnv (no teammate). It reads only the observation, the context's position,
  mapping and waypoint count.
* :func:`train_team` — ``ipp-gym train`` for a ``ppo_team`` config (:class:`ipp_gym.agents.rl.
  TeamTrainSettings`): optional warm start from a single-UAV PPO checkpoint
  (:func:`warm_start`: every parameter copied, the new teammate inputs start at zero, so the
  team policy starts as the single-UAV policy on each UAV), checkpoints, TensorBoard, the
  held-out evaluation (mean final RSE of the team's map), ``train.json``.

This module imports neither torch nor SB3 at import time.
"""

from __future__ import annotations

import os
import sys
from functools import partial
from typing import Any, Callable, ClassVar

import numpy as np
from gymnasium import spaces
from pydantic import Field

from ipp_gym.agents.rl import PPOAgent, SB3Params, TeamTrainSettings, load_model, require_rl, resolve_path
from ipp_gym.agents.rl_env import leg_action, set_worker_threads
from ipp_gym.agents.rl_train import build_model, load_train_settings, prepare_run, run_training
from ipp_gym.agents.team import plan_in_turn
from ipp_gym.envs.multi import MultiSearchEnv
from ipp_gym.parallel import single_threaded_workers

try:  # PettingZoo is the `multi` extra
    from pettingzoo import ParallelEnv
except ImportError:  # pragma: no cover
    ParallelEnv = object  # type: ignore[misc,assignment]

__all__ = ["sb3_vec_env", "nearest_teammate", "team_observation", "TeamTrainingEnv", "TeamPPOParams", "TeamPPOAgent",
           "warm_start", "evaluate_team_rse", "train_team", "make_team_vec_env"]

NEAREST_DIM = 4


def nearest_teammate(pose: np.ndarray, teammates: np.ndarray | None) -> np.ndarray:
    """``[dx, dy, dz, present]``: the nearest teammate's offset from ``pose`` (both in the
    env's normalised ``[-1, 1]`` coordinates, the offset halved into ``[-1, 1]``) and 1; or
    zeros when there is no teammate."""
    out = np.zeros(NEAREST_DIM, dtype=np.float32)
    if teammates is None:
        return out
    mates = np.asarray(teammates, dtype=np.float64).reshape(-1, 3)
    if mates.shape[0] == 0:
        return out
    d = mates - np.asarray(pose, dtype=np.float64).reshape(1, 3)
    k = int(np.argmin(np.einsum("ij,ij->i", d, d)))
    out[:3] = np.clip(d[k] / 2.0, -1.0, 1.0)
    out[3] = 1.0
    return out


#: the shield's candidate legs: the policy's leg turned by these angles [deg] in the
#: horizontal plane, at full and then half length
SHIELD_TURNS_DEG = (0, 30, -30, 60, -60, 90, -90, 135, -135, 180)
SHIELD_SCALES = (1.0, 0.5)


def shielded_action(ctx, target: np.ndarray, min_leg_m: float = 0.0) -> tuple[np.ndarray, bool]:
    """The policy's target point as the env's straight leg (:func:`ipp_gym.agents.rl_env.leg_action`),
    made safe: if the flown leg touches an obstacle, leaves the band or comes within twice
    the radius of a teammate's planned flight (``ctx.flight(...).terminated``: a
    :class:`~ipp_gym.envs.multi.TeamPlanningContext` in a team, the obstacles alone for one
    UAV), the first safe leg among the same leg turned by :data:`SHIELD_TURNS_DEG` and
    shortened by :data:`SHIELD_SCALES` replaces it. Returns the action and whether it was
    replaced; with no safe candidate the policy's own leg stands (the env then ends it)."""
    m = ctx.mapping
    k = int(ctx.n_waypoints)
    pos = np.asarray(ctx.position, dtype=float)
    first = leg_action(pos, target, m.low, m.high, k, min_leg_m)
    end = m.to_waypoints(first).reshape(-1, 3)[-1]
    d = end - pos
    for scale in SHIELD_SCALES:
        for turn in SHIELD_TURNS_DEG:
            if scale == 1.0 and turn == 0:
                action = first
            else:
                c, s = np.cos(np.radians(turn)), np.sin(np.radians(turn))
                dd = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]]) * scale
                cand = np.clip(pos + dd, m.low, m.high)
                action = leg_action(pos, m.to_action(cand[None]).reshape(3), m.low, m.high, k, min_leg_m)
            if not ctx.flight(m.to_waypoints(action)).terminated:
                return action, not (scale == 1.0 and turn == 0)
    return first, False


def team_observation(obs: dict) -> dict:
    """The team policy's observation from a SearchEnv or MultiSearchEnv observation."""
    return {"belief": obs["belief"], "pose": np.asarray(obs["pose"], dtype=np.float32),
            "budget": np.asarray(obs["budget"], dtype=np.float32),
            "nearest": nearest_teammate(obs["pose"], obs.get("teammates"))}


def team_observation_space(base: spaces.Dict) -> spaces.Dict:
    return spaces.Dict({"belief": base["belief"], "pose": base["pose"], "budget": base["budget"],
                        "nearest": spaces.Box(-1.0, 1.0, shape=(NEAREST_DIM,), dtype=np.float32)})


class TeamTrainingEnv(ParallelEnv):
    """The team env as the learner sees it (see the module docstring)."""

    metadata = {"name": "ipp_gym_team_training_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, scenario: str | None = None, n_uavs: int = 2, n_waypoints: int | None = None,
                 overrides: dict | None = None, start_spacing_m: float = 3.0, min_leg_m: float = 4.0,
                 reward_scale: float = 1.0, collision_penalty: float = 1.0, seed_start: int | None = None,
                 seed_stride: int = 1, index: int = 0, threads: int | None = 1, shield: bool = True) -> None:
        if threads is not None:
            set_worker_threads(threads)
        kwargs: dict[str, Any] = {"n_uavs": n_uavs, "overrides": overrides, "start_spacing_m": start_spacing_m}
        if n_waypoints is not None:
            kwargs["n_waypoints"] = n_waypoints
        if scenario is not None:
            kwargs["scenario"] = scenario
        self.env = MultiSearchEnv(**kwargs)
        self.possible_agents = list(self.env.possible_agents)
        self.agents: list[str] = []
        self.render_mode = None
        self.min_leg_m = float(min_leg_m)
        self.reward_scale = float(reward_scale)
        self.collision_penalty = float(collision_penalty)
        self.seed_start = seed_start
        self.seed_stride = int(seed_stride)
        self.index = int(index)
        self.shield = bool(shield)
        self.shielded = 0
        self.episode = 0
        self.last_seed: int | None = None
        self._obs_space = team_observation_space(self.env.observation_space(self.possible_agents[0]))
        self._act_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._rse = 0.0

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    def reset(self, seed: int | None = None, options: dict | None = None):
        if self.seed_start is not None:  # the caller's seed is ignored on purpose (see SeededEpisodes)
            seed = self.seed_start + self.index + self.episode * self.seed_stride
        self.episode += 1
        self.last_seed = seed
        obs, infos = self.env.reset(seed=seed, options=options)
        self.agents = list(self.env.agents)
        self._rse = float(next(iter(infos.values()))["rse"])
        return {a: team_observation(o) for a, o in obs.items()}, infos

    def step(self, actions: dict):
        env = self.env
        k = env.n_waypoints
        m = env.mapping
        if self.shield:  # in turn, as the team agent plans: each UAV around the earlier ones' flights
            def choose(a, ctx):
                action, replaced = shielded_action(ctx, actions[a], self.min_leg_m)
                self.shielded += int(replaced)
                return action

            native = plan_in_turn(env, list(env.agents), choose, predict_looks=False, copy_belief=False)
        else:
            native = {a: leg_action(env.position(a), actions[a], m.low, m.high, k, self.min_leg_m) for a in env.agents}
        obs, _, terms, truncs, infos = env.step(native)
        rse = float(next(iter(infos.values()))["rse"])
        shared = self.reward_scale * (self._rse - rse)
        self._rse = rse
        rewards = {a: shared - (self.collision_penalty if terms.get(a) else 0.0) for a in self.possible_agents}
        done = any(terms.values()) or any(truncs.values()) or not env.agents
        # one end for the team: a contact or the budget ends every UAV's episode (the budget is observed)
        terminations = {a: bool(done) for a in self.possible_agents}
        truncations = {a: False for a in self.possible_agents}
        out_obs = {a: team_observation(o) for a, o in obs.items()}
        full_infos = {}
        for a in self.possible_agents:
            info = dict(infos.get(a, next(iter(infos.values()))))
            info.pop("path", None)
            info.pop("shot_poses", None)
            info.pop("waypoints", None)
            info["contact"] = bool(terms.get(a, False))
            full_infos[a] = info
        self.agents = [] if done else list(self.possible_agents)
        return out_obs, rewards, terminations, truncations, full_infos

    def close(self) -> None:
        self.env.close()


# --------------------------------------------------------------------------- the agent


class TeamPPOParams(SB3Params):
    ALGO: ClassVar[str | None] = "ppo"
    train: TeamTrainSettings | None = None
    shield: bool = Field(True, description="replace a leg that would touch something or a teammate "
                                           "(shielded_action), as in training")


class TeamPPOAgent(PPOAgent):
    """The shared team policy as an agent (one per UAV in a TeamAgent, or alone)."""

    ALGO = "ppo"
    Params = TeamPPOParams

    def __init__(self, params: TeamPPOParams | None = None) -> None:
        super().__init__(params)
        self.name = "ppo_team"

    def act(self, observation: Any, context: Any) -> np.ndarray:
        if context is None or not self.params.shield:
            return super().act(team_observation(observation), context)
        target, _ = self.model.predict(team_observation(observation), deterministic=self.params.deterministic)
        action, _ = shielded_action(context, np.asarray(target, dtype=np.float32).reshape(-1),
                                    float(self.action_settings.get("min_leg_m", 0.0)))
        return action


# --------------------------------------------------------------------------- training


def warm_start(model, path: str | os.PathLike[str]) -> dict:
    """Copy a single-UAV PPO checkpoint's parameters into ``model``'s policy: equal shapes
    as they are; a layer with more inputs (the teammate features) gets the old columns and
    zeros in the new ones, so the policy acts exactly as the single-UAV one until it learns
    to use them. Returns what was copied, padded and left."""
    import torch


    old = load_model("ppo", resolve_path(path)).policy.state_dict()
    new = model.policy.state_dict()
    report = {"copied": [], "padded": [], "kept": []}
    with torch.no_grad():
        for key, value in new.items():
            src = old.get(key)
            if src is None:
                report["kept"].append(key)
            elif src.shape == value.shape:
                value.copy_(src)
                report["copied"].append(key)
            elif src.ndim == value.ndim == 2 and src.shape[0] == value.shape[0] and src.shape[1] < value.shape[1]:
                value.zero_()
                value[:, : src.shape[1]] = src
                report["padded"].append(key)
            else:
                report["kept"].append(key)
    model.policy.load_state_dict(new)
    return report


def evaluate_team_rse(model, env: TeamTrainingEnv, seeds, deterministic: bool = True) -> list[dict]:
    """Fly the shared policy on every UAV of ``env`` once per seed; per episode: the team
    map's final RSE, the summed return, contact, steps."""
    out = []
    for s in seeds:
        env.seed_start = None
        obs, infos = env.reset(seed=int(s))
        rse0 = float(next(iter(infos.values()))["rse"])
        ret, steps, contact = 0.0, 0, False
        while env.agents:
            batch = {key: np.stack([obs[a][key] for a in env.possible_agents]) for key in obs[env.possible_agents[0]]}
            acts, _ = model.predict(batch, deterministic=deterministic)
            obs, rew, terms, truncs, infos = env.step({a: acts[i] for i, a in enumerate(env.possible_agents)})
            ret += float(sum(rew.values()))
            contact |= any(i.get("contact") for i in infos.values())
            steps += 1
        info = next(iter(infos.values()))
        out.append({"seed": int(s), "rse0": rse0, "rse": float(info["rse"]), "return": ret, "env_return": ret,
                    "collided": bool(contact), "steps": steps, "targets_found": info.get("targets_found")})
    return out


def _make_markov(ts: TeamTrainSettings, seed_start: int | None, index: int, threads: int | None = 1):
    import supersuit  # noqa: F401 - fail here, clearly, without the multi extra
    from supersuit.vector import MarkovVectorEnv

    env = TeamTrainingEnv(ts.scenario, ts.n_uavs, ts.n_waypoints, dict(ts.overrides) or None, ts.start_spacing_m,
                          ts.min_leg_m, ts.reward.scale, ts.reward.collision_penalty, seed_start=seed_start,
                          seed_stride=ts.n_envs, index=index, threads=threads, shield=ts.shield)
    return MarkovVectorEnv(env)


def make_team_vec_env(ts: TeamTrainSettings, seed_start: int | None = None):
    """``n_envs`` copies of the team env, each a SuperSuit ``MarkovVectorEnv`` (one sub-env per
    UAV), concatenated in ``n_envs`` worker processes (``subproc``) or in this one (``dummy``),
    as an SB3 VecEnv (``SB3VecEnvWrapper``) with episode statistics (``VecMonitor``)."""
    from stable_baselines3.common.vec_env import VecMonitor
    from supersuit.vector import MakeCPUAsyncConstructor
    from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper


    start = ts.train_seed_start if seed_start is None else seed_start
    fns = [partial(_make_markov, ts, start, i) for i in range(ts.n_envs)]
    cpus = ts.n_envs if ts.vec_env == "subproc" else 0
    with single_threaded_workers():
        probe = fns[0]()
        vec = MakeCPUAsyncConstructor(cpus)(fns, probe.observation_space, probe.action_space)
        probe.close()
    class _SeededBySchedule(SB3VecEnvWrapper):
        """SuperSuit's SB3 wrapper; ``seed`` is a no-op: every episode's seed is fixed by
        :class:`TeamTrainingEnv`'s schedule (SuperSuit's vector envs have no ``seed``)."""

        def seed(self, seed=None):
            return [None] * self.num_envs

        def get_attr(self, attr_name, indices=None):
            if attr_name == "render_mode":  # the team env does not render
                return [None] * self.num_envs
            return super().get_attr(attr_name, indices)

    return VecMonitor(_SeededBySchedule(vec))


def sb3_vec_env(num_vec_envs: int = 1, num_cpus: int = 0, **env_kwargs):
    """``multi_search_v0`` through SuperSuit as an SB3 VecEnv that takes a seed, so
    ``PPO("MlpPolicy", sb3_vec_env(), seed=0)`` works (SuperSuit's own SB3 wrapper forwards
    ``seed()`` to its ``ConcatVecEnv``, which has none: ``'ConcatVecEnv' object has no
    attribute 'seed'``). The seed is kept and passed to the next reset, as SB3's own VecEnvs
    do: the vector env's copy ``i`` is reset with ``seed + i`` (SuperSuit's rule), every later
    episode draws from the generators that seed started. One sub-env per UAV
    (``pettingzoo_env_to_vec_env_v1``), ``num_vec_envs`` copies (``concat_vec_envs_v1``, in
    ``num_cpus`` worker processes; 0 in this one). ``env_kwargs`` go to
    :func:`ipp_gym.multi_search_v0.parallel_env` (``observation="box"`` unless given)."""
    import supersuit as ss
    from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

    from ipp_gym import multi_search_v0

    class SeededSB3VecEnv(SB3VecEnvWrapper):
        """SuperSuit's SB3 wrapper with a ``seed`` that SB3 can call."""

        def __init__(self, venv) -> None:
            super().__init__(venv)
            self._seed = None

        def seed(self, seed=None):
            self._seed = seed
            return [None if seed is None else seed + i for i in range(self.num_envs)]

        def reset(self, seed=None, options=None):
            seed, self._seed = (self._seed if seed is None else seed), None
            observations, self.reset_infos = self.venv.reset(seed=seed, options=options)
            return observations

    par = multi_search_v0.parallel_env(**{"observation": "box", **env_kwargs})
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(par), num_vec_envs, num_cpus=num_cpus,
                                 base_class="stable_baselines3")
    return SeededSB3VecEnv(venv.venv)


def train_team(config: Any, output_dir: str | os.PathLike[str] | None = None, total_timesteps: int | None = None,
               progress_bar: bool | None = None, log: Callable[[str], None] | None = None) -> dict:
    """Train a ``ppo_team`` config's shared policy (see the module docstring). Steps count
    UAV decisions (SB3's env steps: each UAV is one env). Returns ``train.json``'s summary."""
    require_rl()
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    cfg, params, ts = load_train_settings(config)
    if not isinstance(ts, TeamTrainSettings):
        raise TypeError(f"{cfg.name}: not a team policy config (type ppo_team)")
    steps, out, bar = prepare_run(cfg, ts, output_dir, total_timesteps, progress_bar)
    say(f"train {cfg.name}: shared-parameter PPO for {ts.n_uavs} UAVs on {ts.scenario or 'the default scenario'}, "
        f"{steps} UAV steps, {ts.n_envs} team env(s) x {ts.n_uavs} UAVs, seed {ts.seed}; writing {out}")
    venv = make_team_vec_env(ts)
    try:
        model = build_model(ts, venv, out, ts.seed)
        model.ipp_gym_action = {"action": "waypoint", "min_leg_m": ts.min_leg_m, "env_id": "multi_search_v0",
                                "observation": "team", "shield": ts.shield}
        warm = warm_start(model, ts.init_from) if ts.init_from else None
    except BaseException:
        venv.close()
        raise
    if warm is not None:
        say(f"warm start from {ts.init_from}: {len(warm['copied'])} tensors copied, padded {warm['padded']}, "
            f"kept {warm['kept']}")
    make_eval = partial(TeamTrainingEnv, ts.scenario, ts.n_uavs, ts.n_waypoints, dict(ts.overrides) or None,
                        ts.start_spacing_m, ts.min_leg_m, ts.reward.scale, ts.reward.collision_penalty,
                        threads=None, shield=ts.shield)
    extra = {"team": True, "n_uavs": ts.n_uavs, "warm_start": {"from": ts.init_from, **warm} if warm else None}
    return run_training(model, venv, cfg, ts, out, steps, bar, say, make_eval, evaluate_fn=evaluate_team_rse,
                        extra=extra, unit="UAV steps")
