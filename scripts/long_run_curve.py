"""The learning curve of a segmented run (ipp_gym.agents.long_run), as a plot and a table.

    python scripts/long_run_curve.py out/ppo_v2_1m --png docs/img/ppo_v2_1m_curve.png \
        [--every 100000] [--lawnmower 5.13 --lawnmower-found 4.7]

reads ``<run>/curve.csv`` (one row per rollout: the means over the last 100 training
episodes) and ``<run>/record.json`` (the sittings), plots return, people found and the share
of episodes ended by a contact against steps, with a dotted line where each sitting began
and, if given, the lawnmower's held-out mean as a reference, and prints a markdown table of
the rows nearest every ``--every`` steps.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ipp_gym.agents.long_run import read_curve  # noqa: E402


def table(rows: list[dict], every: int) -> str:
    steps = np.array([r["timesteps"] for r in rows])
    marks = list(range(every, int(steps.max()) + 1, every))
    picked = sorted({int(np.argmin(np.abs(steps - m))) for m in marks} | {len(rows) - 1})
    out = ["| steps | wall [h] | return | people found (of 7) | final RSE | episode length | ended by a contact |",
           "|---|---|---|---|---|---|---|"]
    for i in picked:
        r = rows[i]
        out.append(f"| {int(r['timesteps']):,} | {r['wall_s'] / 3600:.2f} | {r['return_mean']:.2f} | {r['found_mean']:.2f} "
                   f"| {r['rse_mean']:.2f} | {r['length_mean']:.1f} | {100 * r['contact_share']:.0f} % |")
    return "\n".join(out)


def plot(rows: list[dict], record: dict, png: Path, lawnmower: float | None, lawnmower_found: float | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([r["timesteps"] for r in rows]) / 1e3
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), constrained_layout=True)
    series = (("return_mean", "return (last 100 episodes)", lawnmower),
              ("found_mean", "people found of 7 (last 100 episodes)", lawnmower_found),
              ("contact_share", "share ended by a contact", None))
    for ax, (key, label, ref) in zip(axes, series):
        ax.plot(x, [r[key] for r in rows], lw=1.2)
        if ref is not None:
            ax.axhline(ref, ls="--", c="k", lw=0.8, label="lawnmower, held-out mean")
            ax.legend(loc="lower right", fontsize=8)
        for seg in record.get("segments", [])[1:]:
            ax.axvline(seg["first_step"] / 1e3, ls=":", c="grey", lw=0.8)
        if key == "contact_share":
            ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("training steps [thousands]")
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{record.get('algo', '').upper()} ({record.get('hyperparameters')}, {record.get('n_envs')} envs) on "
                 f"{record.get('env_id')}: {int(record.get('timesteps', 0)):,} of {int(record.get('total_steps', 0)):,} "
                 f"steps, {len(record.get('segments', []))} sitting(s), later ones dotted", fontsize=10)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run", type=Path, help="the run folder (curve.csv, record.json)")
    ap.add_argument("--png", type=Path, help="write the plot here")
    ap.add_argument("--every", type=int, default=100_000, help="table rows every this many steps")
    ap.add_argument("--lawnmower", type=float, help="the lawnmower's held-out mean return (a reference line)")
    ap.add_argument("--lawnmower-found", type=float, help="the lawnmower's held-out people found")
    args = ap.parse_args(argv)
    rows = read_curve(args.run)
    if not rows:
        ap.error(f"{args.run}: no curve.csv rows (has the run done a rollout?)")
    if args.every < 1:
        ap.error("--every must be positive")
    record = json.loads((args.run / "record.json").read_text())
    print(table(rows, args.every))
    if args.png:
        plot(rows, record, args.png, args.lawnmower, args.lawnmower_found)
        print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
