"""The ``ipp-gym`` command line."""

from __future__ import annotations

import argparse
import sys


def _cmd_validate(args: argparse.Namespace) -> int:
    import agents.config  # noqa: F401  (registers the "agent" config kind)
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
    from experiments.demo import main as demo_main

    return demo_main(scenario=args.scenario, out=args.out, seed=args.seed)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ipp-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("validate", help="check config files; exit 2 if any is invalid")
    p.add_argument("paths", nargs="+", help="YAML config files (scenario, agent, experiment)")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("demo", help="a short scripted flight that writes a belief-map PNG")
    p.add_argument("--scenario", default="people_one_side", help="scenario name or YAML path")
    p.add_argument("--out", default="out/demo", help="output folder")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
