"""The ``ipp-gym`` command line.

Modules in the working directory import as they do under ``python -m``: the command puts
the working directory first on ``sys.path`` (an agent ``type: best_of_n:BestOfN`` finds
``./best_of_n.py`` without ``PYTHONPATH=.``); the workers of a run inherit the path.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path


def _cmd_validate(args: argparse.Namespace) -> int:
    from ipp_gym.config import validate_file

    status = 0
    for path in args.paths:
        errors = validate_file(path)
        if errors:
            status = 2
            print(f"{path}: invalid ({len(errors)} error{'s' if len(errors) != 1 else ''})")
            for err in errors:
                print(f"  {err}")
        else:
            print(f"{path}: ok")
    return status


def _cmd_demo(args: argparse.Namespace) -> int:
    from ipp_gym.experiments.demo import main as demo_main, video

    if args.video:
        from ipp_gym.config import ConfigError

        try:
            frames = video(args.video, scenario=args.scenario, agent=args.agent, seed=args.seed)
        except (ConfigError, ValueError, RuntimeError, KeyError) as exc:
            print(f"ipp-gym demo: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {args.video} ({frames} frames: {args.agent} on {args.scenario}, seed {args.seed})")
        return 0
    return demo_main(scenario=args.scenario, out=args.out, seed=args.seed)


#: what ``ipp-gym run`` with no experiment runs: the thesis planner, coverage at 10 m and
#: random sampling on the default scenario (Fig. 6.11), quick variant
MAIN_JOB = ("fig6_11", True)


def _cmd_fuzz(args: argparse.Namespace) -> int:
    from ipp_gym.experiments.fuzz import main as fuzz_main

    return fuzz_main(list(args.rest), cli_main=main)


def _cmd_run(args: argparse.Namespace) -> int:
    from ipp_gym.experiments.config import load_experiment
    from ipp_gym.experiments.harness import run_experiment
    from ipp_gym.config import ConfigError

    for flag, value in (("--trial-timeout", args.trial_timeout), ("--trial-memory-gb", args.trial_memory_gb)):
        if value is not None and not (math.isfinite(value) and value > 0):
            print(f"ipp-gym run: {flag} must be a positive number (got {value})", file=sys.stderr)
            return 2
    if args.workers is not None and args.workers < 1:
        print(f"ipp-gym run: --workers must be >= 1 (got {args.workers})", file=sys.stderr)
        return 2
    name, quick = (args.experiment, args.quick) if args.experiment else MAIN_JOB
    if not args.experiment:
        print(f"ipp-gym run: the main job, {name} --quick (the thesis IPP planner, coverage at 10 m and "
              "random sampling on people_one_side)", flush=True)
    from ipp_gym.experiments.calibration import is_calibration

    if is_calibration(name):
        return _run_calibration(args, name, quick)
    from ipp_gym.experiments.leaderboard import is_leaderboard

    if is_leaderboard(name):
        return _run_leaderboard(args, name, quick)
    if args.agent:
        print("ipp-gym run: --agent adds a row to a leaderboard; an experiment lists its agents in its YAML",
              file=sys.stderr)
        return 2
    try:
        exp = load_experiment(name)
        if quick:
            exp = exp.quick_variant()
    except ConfigError as exc:
        print(f"ipp-gym run: {exc}", file=sys.stderr)
        return 2
    backend = "ray" if (args.ray or args.address) else "local"
    n = len(exp.scenarios) * len(exp.agent_labels()) * len(exp.trial_seeds())
    teams = "" if tuple(exp.n_uavs) == (1,) else f" x {len(exp.n_uavs)} team size(s) {list(exp.n_uavs)}"
    print(f"{exp.name}: {len(exp.scenarios)} scenario(s) x {len(exp.agents)} agent(s){teams} x "
          f"{len(exp.trial_seeds())} seeds = {n} trials, on {backend}"
          f"{' at ' + args.address if args.address else ''}", flush=True)
    try:
        summary = run_experiment(exp, args.results, workers=args.workers, backend=backend, address=args.address,
                                 progress=not args.no_progress, force=args.force,
                                 trial_timeout_s=args.trial_timeout, trial_memory_gb=args.trial_memory_gb)
    except RuntimeError as exc:
        print(f"ipp-gym run: {exc}", file=sys.stderr)
        return 2
    rerun = sum(summary.rerun.values())
    print(f"{exp.name}: {summary.ran} trial(s) run, {summary.skipped} skipped (already complete), "
          f"{len(summary.failed)} failed, in {summary.wall_s:.1f} s")
    if rerun:
        why = "; ".join(f"{r} ({n})" for r, n in sorted(summary.rerun.items(), key=lambda kv: -kv[1]))
        print(f"{exp.name}: {rerun} of them re-run: {why}")
    if summary.interrupted:
        print("interrupted: the finished trials are written; run the same command again to resume", file=sys.stderr)
    print(f"results: {summary.folder}")
    if not args.no_report:
        from ipp_gym.experiments.report import write_report

        rep = write_report(summary.folder)
        print(f"plot:    {', '.join(str(p) for p in rep['plots'] if p.suffix == '.png')}")
        print(f"table:   {rep['report']}")
        if rep["partial"]:
            print(f"Partial results: {rep['complete']} of {rep['expected']} trials complete, "
                  f"{len(rep['errored'])} errored, {len(rep['missing'])} missing")
        print()
        print(rep["table"])
        if rep["claims"]:
            print()
            for line in rep["claims"]:
                print(f"- {line}")
    if summary.failed:
        print(f"\n{len(summary.failed)} trial(s) failed:", file=sys.stderr)
        for trial, err, side in summary.failed:
            print(f"  {trial}: {err}  (traceback in {side})", file=sys.stderr)
        return 1
    return 130 if summary.interrupted else 0


def _run_leaderboard(args: argparse.Namespace, name: str, quick: bool) -> int:
    """``ipp-gym run`` of a ``kind: leaderboard`` config: every entry's experiment, then the board."""
    from ipp_gym.config import ConfigError
    from ipp_gym.experiments.leaderboard import entry_experiments, load_leaderboard, run_leaderboard

    try:
        lb = load_leaderboard(name)
        if args.agent:
            lb = lb.with_agents(list(args.agent))
        plans = entry_experiments(lb, quick)
    except (ConfigError, ValueError) as exc:
        print(f"ipp-gym run: {exc}", file=sys.stderr)
        return 2
    n = sum(len(exp.agents) * len(exp.trial_seeds()) for _, exp in plans)
    print(f"{lb.name}{'_quick' if quick else ''}: {len(plans)} entries, {n} trials", flush=True)
    out = run_leaderboard(lb, args.results, quick=quick, workers=args.workers, progress=not args.no_progress,
                          force=args.force, trial_timeout_s=args.trial_timeout)
    print(f"board:   {out['report']}")
    if out["plot"]:
        print(f"plot:    {out['plot']}")
    print()
    print(out["markdown"])
    if out["failed"]:
        print(f"\n{len(out['failed'])} trial(s) failed:", file=sys.stderr)
        for entry, trial, err in out["failed"]:
            print(f"  {entry}: {trial}: {err}", file=sys.stderr)
        return 1
    return 0


def _run_calibration(args: argparse.Namespace, name: str, quick: bool) -> int:
    """``ipp-gym run`` of a ``kind: calibration`` config (Fig. 3.13's protocol, in this process)."""
    from ipp_gym.config import ConfigError
    from ipp_gym.experiments.calibration import load_calibration, run_calibration

    try:
        cfg = load_calibration(name)
        if quick:
            cfg = cfg.quick_variant()
    except ConfigError as exc:
        print(f"ipp-gym run: {exc}", file=sys.stderr)
        return 2
    if args.workers is not None or args.ray or args.address:
        print("ipp-gym run: a calibration runs in this process (--workers, --ray and --address do not apply)",
              file=sys.stderr)
    n_h = len(cfg.heights())
    print(f"{cfg.name}: {len(cfg.scenarios)} scenario label(s) x {cfg.flights} flights x {n_h} heights = "
          f"{len(cfg.scenarios) * cfg.flights * n_h} images", flush=True)
    try:
        run = run_calibration(cfg, args.results, progress=not args.no_progress, report=not args.no_report)
    except (ConfigError, ValueError, RuntimeError, ImportError) as exc:
        print(f"ipp-gym run: {exc}", file=sys.stderr)
        return 2
    print(f"{cfg.name}: {run.images} images in {run.wall_s:.1f} s")
    print(f"results: {run.folder}")
    if run.report is not None:
        print(f"plot:    {', '.join(str(p) for p in run.plots if p.suffix == '.png')}")
        print(f"report:  {run.report}")
        print()
        for c in run.claims:
            print(f"- {c.line()}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ipp_gym.experiments.report import write_report

    folder = Path(args.results)
    if not folder.is_dir() and (Path("results") / args.results).is_dir():
        folder = Path("results") / args.results
    if (folder / "calibration.json").is_file():
        from ipp_gym.experiments.calibration import write_calibration_report

        rep = write_calibration_report(folder, args.out)
        print(rep["markdown"])
        print(f"plots:  {', '.join(str(p) for p in rep['plots'])}")
        print(f"report: {rep['report']}")
        return 0
    try:
        rep = write_report(folder, args.out)
    except FileNotFoundError as exc:
        print(f"ipp-gym report: {exc}", file=sys.stderr)
        return 2
    print(rep["markdown"])
    print(f"plots:  {', '.join(str(p) for p in rep['plots'])}")
    print(f"report: {rep['report']}")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from ipp_gym.config import ConfigError

    try:
        from ipp_gym.agents.training import train
    except ImportError as exc:
        print(f"ipp-gym train: {exc}", file=sys.stderr)
        return 2
    try:
        summary = train(args.config, output_dir=args.out, total_timesteps=args.total_timesteps,
                        progress_bar=False if args.no_progress else None)
    except (ConfigError, ImportError) as exc:
        print(f"ipp-gym train: {exc}", file=sys.stderr)
        return 2
    print(f"model:      {summary['files']['last']}")
    print(f"best model: {summary['files']['best']}")
    print(f"summary:    {Path(summary['files']['last']).parent / 'train.json'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ipp-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("validate", help="check config files; exit 2 if any is invalid",
                       description="Check config files (scenario, agent, experiment). Agent types that name "
                                   "modules in the working directory import as under python -m.")
    p.add_argument("paths", nargs="+", help="YAML config files (scenario, agent, experiment), or names of shipped ones")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("demo", help="a short scripted flight that writes a belief-map PNG")
    p.add_argument("--scenario", default="people_one_side", help="scenario name or YAML path")
    p.add_argument("--out", default="out/demo", help="output folder")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--video", default=None, metavar="PATH.mp4",
                   help="instead: fly one env episode and write it as an mp4 (the video extra)")
    p.add_argument("--agent", default="random", help="with --video: the agent that flies (default random)")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("run", help="run an experiment's trials (none named: the quick IPP vs coverage vs random)",
                       description="Run every (scenario, agent, seed) trial of an experiment that is not already "
                                   "complete, in parallel, then write its report. A trial is complete when its "
                                   "config and the code that flew it (the agent's class, distribution, version "
                                   "and source hash; ipp-gym's) are unchanged: anything else is re-run, and the "
                                   "command says how many and why. Modules in the working directory import as "
                                   "under python -m. With no experiment: the main job, fig6_11 --quick.")
    p.add_argument("experiment", nargs="?", help="experiment name (configs/experiments) or YAML path; a "
                   "kind: calibration config (fig3_13) runs the detector-calibration protocol instead")
    p.add_argument("--quick", action="store_true", help="the experiment's quick variant (results in <name>_quick)")
    p.add_argument("--workers", type=int, default=None, help="parallel trials (default: the CPU count)")
    p.add_argument("--ray", action="store_true", help="run the trials on Ray (a local Ray unless --address)")
    p.add_argument("--address", default=None, help="address of an existing Ray cluster (implies --ray)")
    p.add_argument("--results", default="results", help="results root (default: ./results)")
    p.add_argument("--no-report", action="store_true", help="skip the plots and table at the end")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true", help="run every trial again, complete ones included")
    p.add_argument("--agent", action="append", default=[], metavar="NAME",
                   help="(leaderboard) add an agent's row to every entry: an entry-point name, an import path "
                        "'package.module:Class' or an agent YAML; repeatable")
    p.add_argument("--trial-timeout", type=float, default=None, metavar="S",
                   help="kill a trial that runs longer than S seconds and record it as timed out "
                        "(default: the experiment's trial_timeout_s, else no limit; local backend)")
    p.add_argument("--trial-memory-gb", type=float, default=None, metavar="GB",
                   help="the address space one worker may take (RLIMIT_AS): a trial past it fails alone")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("fuzz", help="fuzz configs, actions, reset options and CLI arguments (issue 27)",
                       add_help=False)
    p.add_argument("rest", nargs=argparse.REMAINDER, help="--cases N --seed S --json PATH")
    p.set_defaults(func=_cmd_fuzz)

    p = sub.add_parser("report", help="plots, table and claim tests of one experiment's results folder")
    p.add_argument("results", help="a results folder (results/<experiment>) or an experiment name")
    p.add_argument("--out", default=None, help="output folder (default: RESULTS/report)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("train", help="train a learned policy (an agent config of type ppo/sac/a2c/td3; rl extra)",
                       description="Train the policy of an agent config's params.train with stable-baselines3: "
                                   "checkpoints, TensorBoard logs, held-out evaluation, train.json.")
    p.add_argument("config", help="agent config name (configs/agents) or YAML path")
    p.add_argument("--out", default=None, help="output folder (default: params.train.output_dir or out/train/<name>)")
    p.add_argument("--total-timesteps", type=int, default=None, help="override params.train.total_timesteps")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_train)
    return parser


def _import_from_cwd() -> None:
    """The working directory's modules importable, as under ``python -m``
    (:func:`ipp_gym.workdir.use_working_directory`: first on ``sys.path``, unless it holds
    a source checkout's ``ipp_gym/`` folder, which must not shadow the installed package)."""
    from ipp_gym.workdir import use_working_directory

    use_working_directory()


def main(argv: list[str] | None = None) -> int:
    _import_from_cwd()
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["fuzz"]:  # the fuzzer parses its own options (--cases, --seed, --json)
        return _cmd_fuzz(argparse.Namespace(rest=argv[1:]))
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
