"""A seeded fuzzer over what users hand ipp-gym: configs, actions, reset options, CLI arguments.

``ipp-gym fuzz --cases 5000`` runs the slow mode (``python -m ipp_gym.experiments.fuzz`` runs
it without the CLI cases: the CLI sits above this layer and hands itself in); the test suite
runs 200 cases (``tests/test_fuzz.py``). Every case must end in one of two ways:

* **refused cleanly**: ``validate_file`` returns its problems (it never raises), an env
  raises ``ValueError`` (``ConfigError`` is one) naming what is wrong, the CLI exits with 2
  and a message;
* **accepted and working**: a config that validates is *used* — a scenario is built and flown
  for a few steps, an agent is built, an experiment's trials are planned — an action or
  reset option that is accepted steps the env.

Anything else is a finding: a traceback (an exception of another type), a hang (a case
past :data:`CASE_LIMIT_S`, stopped by ``SIGALRM``), or a config accepted and then crashed.
The mutants come from the shipped configs and 26 operators (:data:`OPERATORS`), each at a
random path of the parsed YAML; every draw comes from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import signal
import sys
import tempfile
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

__all__ = ["OPERATORS", "CASE_LIMIT_S", "FuzzReport", "run", "main"]

#: the wall time one case may take before it counts as a hang [s]
CASE_LIMIT_S = 60


class _Hang(BaseException):  # not an Exception: nothing under test may swallow it
    pass


@dataclass
class FuzzReport:
    """What a fuzz run found: cases by kind and outcome, and the findings (none is the goal)."""

    seed: int
    cases: Counter = field(default_factory=Counter)
    outcomes: Counter = field(default_factory=Counter)
    findings: list[dict] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.findings

    def as_dict(self) -> dict:
        return {"seed": self.seed, "cases": dict(self.cases), "outcomes": dict(self.outcomes),
                "findings": self.findings}


# --------------------------------------------------------------------------- config mutants

def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, prefix + (i,))
    return out


def _get(node: Any, path: tuple) -> Any:
    for p in path:
        node = node[p]
    return node


def _set(node: Any, path: tuple, value: Any) -> Any:
    if not path:
        return value
    parent = _get(node, path[:-1])
    parent[path[-1]] = value
    return node


def _delete(node: Any, path: tuple) -> Any:
    if not path:
        return {}
    parent = _get(node, path[:-1])
    del parent[path[-1]]
    return node


def _deep(n: int) -> str:
    """A placeholder for an ``n``-deep flow sequence, spliced into the YAML text (PyYAML's own
    dumper recurses and cannot write one)."""
    return f"__DEEP_{n}__"


#: the mutation operators: (name, function(value, rng) -> new value), applied at a random path
OPERATORS: list[tuple[str, Callable[[Any, np.random.Generator], Any]]] = [
    ("none", lambda v, r: None),
    ("true", lambda v, r: True),
    ("false", lambda v, r: False),
    ("zero", lambda v, r: 0),
    ("negative", lambda v, r: -abs(v) - 1 if isinstance(v, (int, float)) and not isinstance(v, bool) else -1),
    ("huge", lambda v, r: 1e300),
    ("big_int", lambda v, r: 2**63),
    ("nan", lambda v, r: float("nan")),
    ("inf", lambda v, r: float("inf")),
    ("tiny", lambda v, r: 1e-300),
    ("numeric_string", lambda v, r: str(v) if not isinstance(v, (dict, list)) else "1"),
    ("junk_string", lambda v, r: "\x00../../etc/passwd;$(touch /tmp/x)"),
    ("long_string", lambda v, r: "x" * 5000),
    ("empty_list", lambda v, r: []),
    ("empty_dict", lambda v, r: {}),
    ("list_of_v", lambda v, r: [v, v]),
    ("dict_of_v", lambda v, r: {"type": v}),
    ("deep_list", lambda v, r: _deep(int(r.integers(50, 3000)))),
    ("scale_up", lambda v, r: v * 1000 if isinstance(v, (int, float)) and not isinstance(v, bool) else v),
    ("scale_down", lambda v, r: v / 1000 if isinstance(v, (int, float)) and not isinstance(v, bool) else v),
    ("swap_sign_list", lambda v, r: [-x if isinstance(x, (int, float)) and not isinstance(x, bool) else x for x in v]
     if isinstance(v, list) else v),
    ("reverse_list", lambda v, r: list(reversed(v)) if isinstance(v, list) else v),
    ("drop_item", lambda v, r: v[1:] if isinstance(v, list) else v),
    ("complex", lambda v, r: "1+2j"),
    ("unknown_key", lambda v, r: {**v, "no_such_field": 1} if isinstance(v, dict) else v),
    ("delete", None),  # handled apart: removes the key
]


def _shipped_configs() -> list[Path]:
    from ipp_gym.resources import configs_root

    root = Path(str(configs_root()))
    return sorted(p for p in root.rglob("*.yaml"))


def _mutant(rng: np.random.Generator, sources: list[Path]) -> tuple[str, dict | None, str]:
    """(description, mutated data or None, YAML text) of one mutant."""
    src = sources[int(rng.integers(len(sources)))]
    data = yaml.safe_load(src.read_text())
    paths = [p for p in _paths(data) if p and p[0] not in ("kind",)] or [()]
    path = paths[int(rng.integers(len(paths)))]
    name, op = OPERATORS[int(rng.integers(len(OPERATORS)))]
    data = copy.deepcopy(data)
    if op is None:
        data = _delete(data, path)
    else:
        data = _set(data, path, op(copy.deepcopy(_get(data, path)), rng))
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True) if isinstance(data, dict) else "x: 1\n"
    import re

    text = re.sub(r"'?__DEEP_(\d+)__'?", lambda m: "[" * int(m.group(1)) + "0" + "]" * int(m.group(1)), text)
    return f"{src.name}: {name} at {'.'.join(map(str, path)) or '(root)'}", data, text


def _use(path: Path) -> None:
    """Use a config that validated, as a run would: fly a scenario a few steps, build an
    agent, plan an experiment's trials."""
    from ipp_gym.configio import declared_kind

    kind = declared_kind(path)
    if kind == "scenario":
        from ipp_gym.config import load_scenario
        from ipp_gym.envs import SearchEnv

        cfg = load_scenario(path)
        if cfg.field.nx * cfg.field.ny > 6_400:  # 4x the thesis's field: bigger ones are the speed suite's job
            return
        env = SearchEnv(cfg, n_waypoints=1, contact="stop")
        env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(2):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                break
    elif kind == "agent":
        from ipp_gym.agents.config import agent_from_config, load_agent_config

        cfg = load_agent_config(path)
        if cfg.type in ("ppo", "sac", "a2c", "td3", "ppo_team"):
            return  # loading a policy is tested apart (tests/test_model_files.py)
        agent_from_config(cfg)
    elif kind == "experiment":
        from ipp_gym.experiments.config import load_experiment
        from ipp_gym.experiments.harness import plan_trials

        plan_trials(load_experiment(path))


def _config_case(rng, sources, tmp: Path) -> tuple[str, str, str | None]:
    from ipp_gym.configio import validate_file

    what, _, text = _mutant(rng, sources)
    path = tmp / "mutant.yaml"
    path.write_text(text)
    problems = validate_file(path)
    if not isinstance(problems, list):
        return what, "finding", f"validate_file returned {type(problems).__name__}"
    if any("unexpected error" in p or "internal error" in p for p in problems):
        return what, "finding", f"an internal error, no field path: {problems[0][:300]}"
    if problems:
        return what, "refused", None
    try:
        _use(path)
    except ValueError:
        return what, "accepted, refused on use", None  # a clean error at use time (e.g. a reset check)
    except Exception as exc:  # noqa: BLE001 - the finding
        return what, "finding", f"accepted, then crashed: {type(exc).__name__}: {exc}"[:400]
    return what, "accepted", None


# --------------------------------------------------------------------------- actions, reset options

def _garbage(rng: np.random.Generator, shape: tuple) -> Any:
    k = int(rng.integers(9))
    if k == 0:
        return rng.uniform(-3, 3, shape).astype(np.float32)
    if k == 1:
        a = rng.uniform(-1, 1, shape)
        a[int(rng.integers(a.size))] = rng.choice([np.nan, np.inf, -np.inf])
        return a
    if k == 2:
        return rng.uniform(-1, 1, (int(rng.integers(0, 8)),))
    if k == 3:
        return rng.uniform(-1, 1, shape) + 1j
    if k == 4:
        return ["a"] * int(np.prod(shape))
    if k == 5:
        return None
    if k == 6:
        return {"x": 1}
    if k == 7:
        return np.zeros(shape, dtype=np.int64)
    return rng.uniform(-1, 1, shape + (2,))


def _action_case(rng, env) -> tuple[str, str, str | None]:
    a = _garbage(rng, env.action_space.shape)
    what = f"action {type(a).__name__} {getattr(a, 'shape', '')}"
    try:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset(seed=int(rng.integers(1000)))
    except ValueError:
        return what, "refused", None
    except Exception as exc:  # noqa: BLE001
        return what, "finding", f"{type(exc).__name__}: {exc}"[:300]
    return what, "accepted", None


_OPTION_VALUES = [None, 1, "x", [1, 2], {"flight": {"budget_s": -1}}, {"flight": {"budget_s": 20}},
                  {"overrides": "flight"}, {"overrides": {"sensor": {"frequency_hz": float("nan")}}},
                  {"scenario": "no_such_scenario"}, {"scenario": 5}, {"field": {"x_m": [5, -5]}},
                  {"unknown": 1}, {"overrides": {"map": {"type": "nope"}}}, {"flight": None},
                  {"overrides": {"flight": {"start_m": [0, 0, 1e9]}}}, {}]


def _reset_case(rng, env) -> tuple[str, str, str | None]:
    opts = _OPTION_VALUES[int(rng.integers(len(_OPTION_VALUES)))]
    what = f"reset options {opts!r}"[:120]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env.reset(seed=int(rng.integers(1000)), options=opts)
    except ValueError:
        env.reset(seed=0)
        return what, "refused", None
    except Exception as exc:  # noqa: BLE001
        env.reset(seed=0)
        return what, "finding", f"{type(exc).__name__}: {exc}"[:300]
    return what, "accepted", None


# --------------------------------------------------------------------------- CLI

_CLI_WORDS = ["validate", "report", "run", "list", "train", "--quick", "--workers", "-1", "0", "nan", "--results",
              "/nonexistent", "--trial-timeout", "--trial-memory-gb", "inf", "fig6_11_nope", "x.yaml", "--force",
              "--bogus", "", "people_one_side", "--out", "..", "\x00", "--ray", "--address"]


def _cli_case(rng, cli_main: Callable) -> tuple[str, str, str | None]:
    n = int(rng.integers(1, 5))
    argv = [_CLI_WORDS[int(rng.integers(len(_CLI_WORDS)))] for _ in range(n)]
    if argv[0] == "run" and not any(w.startswith("--") or w in ("-1", "0", "nan", "inf") for w in argv[1:]) \
            and any(w == "people_one_side" for w in argv):
        argv.append("--bogus")  # never start a real sweep from the fuzzer
    what = f"cli {argv!r}"
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli_main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 2
    except Exception as exc:  # noqa: BLE001
        return what, "finding", f"traceback: {type(exc).__name__}: {exc}"[:300]
    if "Traceback" in err.getvalue():
        return what, "finding", "a traceback on stderr: " + err.getvalue()[-300:]
    return what, ("accepted" if code == 0 else "refused"), None


# --------------------------------------------------------------------------- the run

def _with_limit(fn: Callable[[], tuple], limit_s: int) -> tuple:
    def _alarm(signum, frame):
        raise _Hang()

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(limit_s)
    try:
        return fn()
    except _Hang:
        return "?", "finding", f"a hang: the case ran past {limit_s} s"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run(cases: int = 200, seed: int = 0, progress: bool = False, cli_main: Callable | None = None) -> FuzzReport:
    """``cases`` fuzz cases from ``seed``: 60 % config mutants, then actions, reset options
    and CLI arguments (20, 10 and 10 %). ``cli_main`` is the command line's ``main`` (the
    harness layer sits below the CLI, so the CLI hands itself in: ``ipp-gym fuzz``); without
    it the CLI cases are skipped and counted as such."""
    import gymnasium as gym

    import ipp_gym  # noqa: F401  (registers the ids)

    rng = np.random.default_rng(seed)
    report = FuzzReport(seed)
    sources = _shipped_configs()
    env = gym.make("ipp_gym/SearchSafeProcedural-v1").unwrapped
    env.reset(seed=0)
    kinds = rng.choice(["config", "action", "reset", "cli"], size=cases, p=[0.6, 0.2, 0.1, 0.1])
    with tempfile.TemporaryDirectory() as tmp:
        for i, kind in enumerate(kinds):
            if kind == "config":
                fn = lambda: _config_case(rng, sources, Path(tmp))  # noqa: E731
            elif kind == "action":
                fn = lambda: _action_case(rng, env)  # noqa: E731
            elif kind == "reset":
                fn = lambda: _reset_case(rng, env)  # noqa: E731
            elif cli_main is not None:
                fn = lambda: _cli_case(rng, cli_main)  # noqa: E731
            else:
                fn = lambda: ("cli", "skipped (no cli_main given)", None)  # noqa: E731
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                what, outcome, detail = _with_limit(fn, CASE_LIMIT_S)
            report.cases[str(kind)] += 1
            report.outcomes[f"{kind}: {outcome}"] += 1
            if outcome == "finding":
                report.findings.append({"case": i, "kind": str(kind), "what": what, "detail": detail})
                if progress:
                    print(f"FINDING case {i} ({kind}): {what}: {detail}", file=sys.stderr, flush=True)
            if progress and (i + 1) % 100 == 0:
                print(f"{i + 1}/{cases} cases, {len(report.findings)} findings", file=sys.stderr, flush=True)
    env.close()
    return report


def main(argv: list[str] | None = None, cli_main: Callable | None = None) -> int:
    """The fuzzer's command line (``ipp-gym fuzz`` hands in its own ``main`` for the CLI cases)."""
    ap = argparse.ArgumentParser(prog="ipp-gym fuzz", description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=5000, help="how many cases (the test suite runs 200)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, help="write the counts and findings here")
    args = ap.parse_args(argv)
    if args.cases < 1:
        ap.error("--cases must be >= 1")
    rep = run(args.cases, args.seed, progress=True, cli_main=cli_main)
    print(json.dumps({k: v for k, v in rep.as_dict().items() if k != "findings"}, indent=1))
    for f in rep.findings[:50]:
        print(f"FINDING case {f['case']} ({f['kind']}): {f['what']}: {f['detail']}")
    if args.json:
        args.json.write_text(json.dumps(rep.as_dict(), indent=1) + "\n")
    return 0 if rep.ok else 1


if __name__ == "__main__":
    sys.exit(main())
