"""Ship a default-SB3 policy (PPO or SAC) of a search id with its record (issue 26, points 5-6).

    python scripts/ppo_search_record.py --run out/ppo_search --yardstick out/yardstick.json \
        --env-id ipp_gym/SearchSafeProcedural-v0 --name ppo_search_procedural

copies ``<run>/model.zip`` (written by ``python -m ipp_gym.experiments.yardstick --train ppo``)
to ``models/<name>.zip`` and writes ``models/<name>.json``: the training record, the file's
SHA-256, and the held-out evaluation read from the yardstick's JSON (made with
``--ppo ID=models/<name>.zip``): people found, return and RSE per policy, the one-sided
Mann–Whitney tests "PPO finds more people than uniform random / than hovering", and whether
the policies' order by return is their order by people found.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu

ROOT = Path(__file__).resolve().parents[1]


def summary(result: dict, env_id: str, algo: str = "ppo") -> dict:
    pol = result[env_id]["policies"]
    if algo not in pol:
        raise SystemExit(f"the yardstick JSON has no {algo} episodes for {env_id}: run it with --{algo} {env_id}=PATH")
    stats = {}
    for name, eps in pol.items():
        f = np.array([e["found"] for e in eps], dtype=float)
        r = np.array([e["return"] for e in eps], dtype=float)
        stats[name] = {"found_mean": float(f.mean()), "found_std": float(f.std(ddof=1)), "return_mean": float(r.mean()),
                       "return_std": float(r.std(ddof=1)), "rse_mean": float(np.mean([e["rse"] for e in eps])),
                       "contacts_mean": float(np.mean([e["collisions"] for e in eps]))}
    ppo = [e["found"] for e in pol[algo]]
    tests = {}
    for other in ("uniform_random", "hover"):
        u = mannwhitneyu(ppo, [e["found"] for e in pol[other]], alternative="greater")
        tests[f"{algo} finds more people than {other}"] = {"test": "one-sided Mann-Whitney U", "U": float(u.statistic),
                                                         "p": float(u.pvalue), "holds": bool(u.pvalue < 0.05)}
    by_return = sorted(stats, key=lambda k: -stats[k]["return_mean"])
    by_found = sorted(stats, key=lambda k: -stats[k]["found_mean"])
    return {"seeds": result[env_id]["seeds"], "coverage_height_m": result[env_id]["coverage_height_m"],
            "policies": stats, "tests": tests,
            "order_by_return": by_return, "order_by_found": by_found,
            f"{algo}_rank_by_return": by_return.index(algo) + 1, f"{algo}_rank_by_found": by_found.index(algo) + 1}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", type=Path, required=True, help="the training folder (model.zip, record.json)")
    ap.add_argument("--yardstick", type=Path, required=True, help="the yardstick's --json output, with ppo")
    ap.add_argument("--env-id", required=True)
    ap.add_argument("--name", required=True, help="the shipped file's stem under models/")
    args = ap.parse_args(argv)
    for p in (args.run / "model.zip", args.run / "record.json", args.yardstick):
        if not p.is_file():
            ap.error(f"no file {p}")
    record = json.loads((args.run / "record.json").read_text())
    if record.get("segments") and not record.get("complete"):
        ap.error(f"{args.run}: the segmented run is not complete ({record['timesteps']:,} of "
                 f"{record['total_steps']:,} steps); resume it first")
    dest = ROOT / "models" / f"{args.name}.zip"
    shutil.copyfile(args.run / "model.zip", dest)
    # a segmented run (ipp_gym.agents.long_run) records its own command and total_steps
    command = record.get("command") or (f"python -m ipp_gym.experiments.yardstick --train {record['algo']} "
                                        f"--ids {args.env_id} --steps {record['total_timesteps']} --out {args.run.name}")
    record.update(file=dest.name, sha256=hashlib.sha256(dest.read_bytes()).hexdigest(), command=command,
                  evaluation=summary(json.loads(args.yardstick.read_text()), args.env_id, record["algo"]))
    (ROOT / "models" / f"{args.name}.json").write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(record["evaluation"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
