"""The yardstick of the learnable ids: what simple policies return, find and map on held-out seeds.

``python -m ipp_gym.experiments.yardstick`` (from a checkout also ``python -m experiments.yardstick``)
flies, for each learnable id, on the held-out seeds (:data:`ipp_gym.TEST_SEEDS`; none of them
is a training seed, :data:`ipp_gym.TRAIN_SEED_START` on):

* ``uniform_random`` — an action drawn uniformly from the action box every step;
* ``hover`` — the action pointing where the UAV already is (the env's minimum leg moves it
  ``min_leg_m`` up or down: the closest a learnable id lets a policy come to hovering);
* ``coverage_best`` — the lawnmower (the coverage baseline, one pass) at the height of
  :data:`COVERAGE_HEIGHTS_M` with the highest mean return on the *training* seeds
  :data:`SELECTION_SEEDS` (chosen there, measured here);
* ``blind_lawnmower`` — the same lawnmower at :data:`BLIND_HEIGHT_M`, above the detector's
  saturation height h_sat = 20 m (Fig. 3.13): it sees nothing;
* ``ppo``, ``sac`` — saved SB3 policies, if given (``--ppo ID=PATH``, ``--sac ID=PATH``).

It prints (and with ``--markdown PATH`` writes) one table per id: return, people found, false
alarms, RSE and contacts, mean ± std over the seeds; ``--json PATH`` writes every episode.
The README's yardstick table is this module's output, with the command that made it.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

import ipp_gym
from ipp_gym.agents.base import BaseAgent
from ipp_gym.agents.registry import make_agent
from ipp_gym.agents.rollout import run_episode

__all__ = ["LEARNABLE_IDS", "COVERAGE_HEIGHTS_M", "BLIND_HEIGHT_M", "SELECTION_SEEDS", "HoverAgent",
           "UniformRandomAgent", "policy", "evaluate", "best_coverage_height", "yardstick", "markdown", "main"]

#: the learnable ids with the search reward (issue 26)
LEARNABLE_IDS = ("ipp_gym/SearchSafeProcedural-v2", "ipp_gym/SearchSafeProcedural-v1", "ipp_gym/SearchSafeProcedural-v0", "ipp_gym/SearchSafe-v2",
                 "ipp_gym/SearchSafeRandomPeople-v2", "ipp_gym/SearchSafeOG-v1", "ipp_gym/SearchSafeMoving-v0")
#: the lawnmower heights the best one is chosen from [m]: around the detector's h_opt 10 m
COVERAGE_HEIGHTS_M = (5.0, 7.5, 10.0, 12.5, 15.0)
#: the blind lawnmower's height [m]: above h_sat 20 m (Fig. 3.13, l. 868), inside the 26 m band
BLIND_HEIGHT_M = 25.0
#: training seeds the best coverage height is chosen on (never test seeds)
SELECTION_SEEDS = tuple(range(ipp_gym.TRAIN_SEED_START, ipp_gym.TRAIN_SEED_START + 5))


class HoverAgent(BaseAgent):
    """Points where the UAV already is, every step (the env's minimum leg decides the rest)."""

    name = "hover"

    def act(self, observation: Any, context: Any) -> np.ndarray:
        wps = np.repeat(np.asarray(context.position, dtype=float)[None, :], context.n_waypoints, axis=0)
        return np.clip(context.mapping.to_action(wps), -1.0, 1.0)


class UniformRandomAgent(BaseAgent):
    """An action drawn uniformly from the action box [-1, 1]^(3K) every step (seeded)."""

    name = "uniform_random"

    def act(self, observation: Any, context: Any) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, 3 * context.n_waypoints).astype(np.float32)


def train_default(env_id: str, out: Path, steps: int = 200_000, algo: str = "ppo",
                  seed: int = ipp_gym.TRAIN_SEED_START) -> dict:
    """Train SB3's ``algo`` (``ppo`` or ``sac``) with its default hyperparameters (``MultiInputPolicy``, one env,
    SB3's own defaults for everything else) for ``steps`` on ``env_id``, the episodes seeded
    from ``seed`` (a training seed: :data:`ipp_gym.TRAIN_SEED_START`); save ``out/model.zip``
    and ``out/record.json`` (what was run, on what, how long). One torch thread."""
    import platform
    import time

    import gymnasium as gym
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]
    # the episodes' returns and lengths as they come (SB3's Monitor CSV): the learning curve
    venv = make_vec_env(env_id, n_envs=1, seed=seed, monitor_dir=str(out / "monitor"))
    model = cls("MultiInputPolicy", venv, seed=seed, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=int(steps))
    wall = time.perf_counter() - t0
    # the env's own action, in its frame (the one rule long runs use too)
    from ipp_gym.agents.long_run import native_action_settings

    model.ipp_gym_action = native_action_settings(env_id)
    model.save(out / "model.zip")
    venv.close()
    record = {"env_id": env_id, "algo": algo, "policy": "MultiInputPolicy", "hyperparameters": "SB3 defaults",
              "total_timesteps": int(steps), "seed": int(seed), "wall_s": wall, "steps_per_s": steps / wall,
              "versions": {"ipp_gym": ipp_gym.__version__, "stable_baselines3": sb3.__version__,
                           "torch": torch.__version__, "gymnasium": gym.__version__,
                           "python": platform.python_version()}}
    (out / "record.json").write_text(json.dumps(record, indent=1) + "\n")
    return record


def _coverage(height_m: float) -> BaseAgent:
    return make_agent("coverage", altitude_m=float(height_m), passes=1, return_to_start=False)


def policy(name: str, height_m: float | None = None, ppo_path: str | None = None) -> BaseAgent:
    """A yardstick policy by name (``coverage`` needs ``height_m``, ``ppo`` a checkpoint)."""
    if name == "uniform_random":
        return UniformRandomAgent()
    if name == "hover":
        return HoverAgent()
    if name == "coverage":
        return _coverage(height_m)
    if name == "blind_lawnmower":
        return _coverage(BLIND_HEIGHT_M)
    if name in ("ppo", "sac"):  # the project's SB3 agents (ipp_gym.agents.rl), deterministic
        return make_agent(name, checkpoint=str(ppo_path), deterministic=True)
    raise ValueError(f"unknown yardstick policy {name!r}")


@dataclass(frozen=True)
class Episode:
    seed: int
    ret: float
    found: int
    total: int
    false_alarms: int
    rse: float
    collisions: int
    steps: int

    def as_dict(self) -> dict:
        return {"seed": self.seed, "return": self.ret, "found": self.found, "total": self.total,
                "false_alarms": self.false_alarms, "rse": self.rse, "collisions": self.collisions,
                "steps": self.steps}


def evaluate(env_id: str, make: Callable[[], BaseAgent], seeds, env_kwargs: dict | None = None) -> list[Episode]:
    """Fly a fresh ``make()`` agent once per seed in ``gymnasium.make(env_id)``; the episodes."""
    import gymnasium as gym

    out = []
    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        for seed in seeds:
            res = run_episode(env, make(), int(seed))
            last = res["curve"][-1]
            out.append(Episode(int(seed), float(res["return"]), int(last["targets_found"]),
                               int(last["targets_total"]), int(last.get("false_alarms", 0)), float(last["rse"]),
                               int(last["collisions"]), int(res["steps"])))
    finally:
        env.close()
    return out


def prior_rse(env_id: str, seeds, env_kwargs: dict | None = None) -> list[float]:
    """The RSE of the map at reset (no flight) on each seed: the bar every flight is read
    against, since the worlds' priors differ by seed (a flight that sees nothing new ends
    at its own seed's prior, not at the mean's)."""
    import gymnasium as gym

    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        return [float(env.reset(seed=int(s))[1]["rse"]) for s in seeds]
    finally:
        env.close()


def best_coverage_height(env_id: str, seeds=SELECTION_SEEDS, heights=COVERAGE_HEIGHTS_M) -> tuple[float, dict]:
    """The lawnmower height of ``heights`` with the highest mean return on ``seeds`` (training seeds)."""
    means = {h: float(np.mean([e.ret for e in evaluate(env_id, lambda h=h: _coverage(h), seeds)])) for h in heights}
    return max(means, key=lambda h: (means[h], -h)), means


def yardstick(env_ids=LEARNABLE_IDS, seeds=None, ppo: dict | None = None, progress: bool = True,
              sac: dict | None = None) -> dict:
    """Every yardstick policy on every id: ``{env_id: {"coverage_height_m", "selection", "policies":
    {name: [episode dicts]}}}``; ``ppo``/``sac`` map an id to a saved policy to fly beside them."""
    seeds = tuple(ipp_gym.TEST_SEEDS[:10] if seeds is None else seeds)
    out = {}
    for env_id in env_ids:
        h, means = best_coverage_height(env_id)
        runs = {"uniform_random": lambda: policy("uniform_random"), "hover": lambda: policy("hover"),
                f"coverage_{h:g}m": lambda: policy("coverage", h), "blind_lawnmower": lambda: policy("blind_lawnmower")}
        if ppo and env_id in ppo:
            runs["ppo"] = lambda: policy("ppo", ppo_path=ppo[env_id])
        if sac and env_id in sac:
            runs["sac"] = lambda: policy("sac", ppo_path=sac[env_id])
        res = {}
        for name, make in runs.items():
            res[name] = [e.as_dict() for e in evaluate(env_id, make, seeds)]
            if progress:
                r = [e["return"] for e in res[name]]
                print(f"{env_id} {name}: return {np.mean(r):.3f} ± {np.std(r, ddof=1):.3f}", file=sys.stderr)
        out[env_id] = {"coverage_height_m": h, "selection": {f"{k:g}": v for k, v in means.items()},
                       "seeds": list(seeds), "prior_rse": prior_rse(env_id, seeds), "policies": res}
    return out


def _ms(values) -> str:
    v = np.asarray(values, dtype=float)
    sd = float(np.std(v, ddof=1)) if v.size > 1 else 0.0
    return f"{v.mean():.2f} ± {sd:.2f}"


def markdown(result: dict) -> str:
    """The yardstick tables (one per id) as markdown."""
    lines = []
    for env_id, r in result.items():
        n = len(r["seeds"])
        lines += [f"**`{env_id}`** — {n} held-out seeds ({r['seeds'][0]}–{r['seeds'][-1]}); coverage height "
                  f"{r['coverage_height_m']:g} m, chosen on training seeds {SELECTION_SEEDS[0]}–{SELECTION_SEEDS[-1]}",
                  "", "| policy | return | people found | false alarms | RSE | contacts |", "|---|---|---|---|---|---|"]
        if r.get("prior_rse"):
            lines.append(f"| *prior* (no flight) | – | – | – | {_ms(r['prior_rse'])} | – |")
        for name, eps in r["policies"].items():
            total = eps[0]["total"] if eps else 0
            lines.append(f"| {name} | {_ms([e['return'] for e in eps])} | {_ms([e['found'] for e in eps])} of {total} "
                         f"| {_ms([e['false_alarms'] for e in eps])} | {_ms([e['rse'] for e in eps])} "
                         f"| {_ms([e['collisions'] for e in eps])} |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ids", nargs="*", default=list(LEARNABLE_IDS), help="env ids (default: every learnable id)")
    ap.add_argument("--seeds", type=int, default=10, help="how many held-out seeds (from ipp_gym.TEST_SEEDS)")
    ap.add_argument("--ppo", action="append", default=[], metavar="ID=PATH", help="a saved SB3 PPO policy for an id")
    ap.add_argument("--sac", action="append", default=[], metavar="ID=PATH", help="a saved SB3 SAC policy for an id")
    ap.add_argument("--json", type=Path, help="write every episode here")
    ap.add_argument("--markdown", type=Path, help="write the tables here")
    ap.add_argument("--train", choices=["ppo", "sac"], help="instead: train this SB3 algorithm with its defaults "
                    "on the first --ids id and save it in --out (train_default)")
    ap.add_argument("--steps", type=int, default=200_000, help="(--train) total timesteps")
    ap.add_argument("--out", type=Path, help="(--train) output folder (model.zip, record.json)")
    ap.add_argument("--envs", type=int, default=1,
                    help="(--train ppo) SubprocVecEnv workers; above 1 (or with --segment-s/--resume) the run "
                         "is segmented (ipp_gym.agents.long_run: checkpoint.zip, curve.csv, record.json)")
    ap.add_argument("--segment-s", type=float, default=None,
                    help="(--train ppo) stop this sitting at the first rollout boundary after S seconds")
    ap.add_argument("--resume", action="store_true", help="(--train ppo) go on with the run in --out")
    args = ap.parse_args(argv)
    if args.train:
        if args.out is None or args.steps < 1:
            ap.error("--train needs --out and a positive --steps")
        if args.envs < 1:
            ap.error("--envs must be at least 1")
        if args.envs > 1 or args.segment_s is not None or args.resume:
            from ipp_gym.agents.long_run import RunFolderError, train_segment

            if args.train != "ppo":
                ap.error("a segmented run (--envs > 1, --segment-s, --resume) is PPO only")
            command = "python -m ipp_gym.experiments.yardstick " + " ".join(sys.argv[1:] if argv is None else argv)
            try:
                record = train_segment(args.ids[0], args.out, args.steps, n_envs=args.envs,
                                       segment_s=args.segment_s, resume=args.resume, command=command)
            except RunFolderError as exc:
                ap.error(str(exc))
            print(json.dumps({k: v for k, v in record.items() if k != "segments"}, indent=1))
            return 0
        print(json.dumps(train_default(args.ids[0], args.out, args.steps, args.train), indent=1))
        return 0
    if args.seeds < 2:
        ap.error("--seeds must be at least 2 (a std needs two)")
    saved: dict[str, dict] = {"ppo": {}, "sac": {}}
    for algo in saved:
        for item in getattr(args, algo):
            if "=" not in item:
                ap.error(f"--{algo} takes ID=PATH, got {item!r}")
            k, v = item.split("=", 1)
            if not Path(v).is_file():
                ap.error(f"--{algo} {k}: no file {v}")
            saved[algo][k] = v
    unknown = [i for i in args.ids if i not in ipp_gym.ENV_IDS]
    if unknown:
        ap.error(f"unknown env ids {unknown}; learnable ones: {list(LEARNABLE_IDS)}")
    result = yardstick(args.ids, ipp_gym.TEST_SEEDS[:args.seeds], saved["ppo"], sac=saved["sac"])
    text = markdown(result)
    print(text)
    if args.markdown:
        args.markdown.write_text(text + "\n")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
