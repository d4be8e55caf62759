"""Does SB3's PPO, with its default hyperparameters, learn on a registered learnable id?

    python scripts/ppo_default_check.py [--env-id ipp_gym/SearchSafeOG-v0] [--steps 50000]
                                        [--seed 0] [--out out/ppo_default]

Trains ``PPO("MultiInputPolicy", env)`` (every hyperparameter SB3's default; one env, the
id as registered, wrapped only in SB3's Monitor) for ``--steps`` env steps, then flies the
deterministic policy and a uniform random policy on 20 held-out seeds (10000–10019, never
trained on) and tests "PPO's episode return is higher" with a one-sided Mann–Whitney U.
Also reports the final RSE and targets found of both. Writes ``result.json`` (the figures,
the command, versions, wall time) and the model under ``--out``. Needs the rl extra.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np


def _episode(env, act, seed: int) -> dict:
    obs, info = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        obs, r, term, trunc, info = env.step(act(obs))
        total += float(r)
        steps += 1
        done = term or trunc
    return {"seed": seed, "return": total, "steps": steps, "rse": float(info["rse"]),
            "targets_found": int(info["targets_found"]), "collisions": int(info["collisions"])}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env-id", default="ipp_gym/SearchSafeOG-v0")
    p.add_argument("--steps", type=int, default=50_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/ppo_default")
    args = p.parse_args(argv)

    import gymnasium as gym
    import stable_baselines3
    import torch
    from scipy.stats import mannwhitneyu
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor

    import ipp_gym

    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = Monitor(gym.make(args.env_id))
    env.reset(seed=args.seed)  # training episodes: the env's own seed sequence from here
    t0 = time.perf_counter()
    model = PPO("MultiInputPolicy", env, seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.steps)
    train_s = time.perf_counter() - t0
    model.save(out / "model.zip")

    held_out = list(range(10_000, 10_020))
    ev = gym.make(args.env_id)
    ppo = [_episode(ev, lambda o: model.predict(o, deterministic=True)[0], s) for s in held_out]
    rng_env = gym.make(args.env_id)
    rng_env.action_space.seed(args.seed)
    rnd = [_episode(rng_env, lambda o: rng_env.action_space.sample(), s) for s in held_out]
    a = np.array([e["return"] for e in ppo])
    b = np.array([e["return"] for e in rnd])
    test = mannwhitneyu(a, b, alternative="greater")
    result = {
        "command": "python scripts/ppo_default_check.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "env_id": args.env_id, "steps": args.steps, "seed": args.seed, "held_out_seeds": held_out,
        "train_wall_s": train_s, "ppo": ppo, "random": rnd,
        "return_mean": {"ppo": float(a.mean()), "random": float(b.mean())},
        "return_std": {"ppo": float(a.std(ddof=1)), "random": float(b.std(ddof=1))},
        "rse_mean": {"ppo": float(np.mean([e["rse"] for e in ppo])), "random": float(np.mean([e["rse"] for e in rnd]))},
        "mann_whitney_U": float(test.statistic), "p_one_sided": float(test.pvalue),
        "verdict": "PPO beats random" if test.pvalue < 0.05 else "not shown: PPO does not beat random at p < 0.05",
        "versions": {"ipp_gym": ipp_gym.__version__, "stable_baselines3": stable_baselines3.__version__,
                     "torch": torch.__version__, "python": platform.python_version()},
    }
    (out / "result.json").write_text(json.dumps(result, indent=1))
    print(f"{args.env_id}: PPO (SB3 defaults, {args.steps} steps, seed {args.seed}, {train_s:.0f} s) "
          f"return {a.mean():.3f} ± {a.std(ddof=1):.3f} vs random {b.mean():.3f} ± {b.std(ddof=1):.3f} on 20 held-out "
          f"seeds; one-sided Mann–Whitney U = {test.statistic:.0f}, p = {test.pvalue:.3g}: {result['verdict']}")
    print(f"final RSE: PPO {result['rse_mean']['ppo']:.3f}, random {result['rse_mean']['random']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
