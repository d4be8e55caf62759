"""SHA-256 digests of what the benchmark computes, to prove a refactor changed no number.

    python scripts/digests.py record PATH [--parts episodes,policies,runs]
    python scripts/digests.py check PATH  [--parts ...]

Parts:

* ``episodes`` — one seeded episode per registered Gymnasium id and per multi-UAV variant
  of its scenario (2 UAVs), twice each: with fixed actions (drawn once from
  ``np.random.default_rng(1234)``, the same for every version of the code) and with the
  random-sampling baseline flying. Digested: every observation, reward, termination flag and
  the info values that existed when the digests were first taken (:data:`INFO_KEYS`).
* ``policies`` — the shipped policies' evaluations: ``ppo`` on people_one_side seeds 0, 1
  and ``ppo_team`` (2 UAVs) on seed 0, their metric curves.
* ``runs`` — ``ipp-gym run fig6_11 --quick`` and ``ipp-gym run multi_uav --quick``: every
  result curve, all columns but ``plan_s`` (the planner's wall time, which is not a result).

Digests are of float bit patterns, so they hold on one platform (CPU kind, BLAS build,
numpy); ``record`` stores the platform beside them. The file's top level is the platform
they were first taken on; ``other_platforms`` holds further platforms' digests, each with
the commit they were recorded at (``record --at COMMIT`` notes it: record them from a
checkout of an old commit, then ``check`` the head against them). ``check`` compares
against the entry of this platform and says when there is none. Exit code 1 when a digest
differs, with the names of those that do.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: info values digested per step (those SearchEnv and MultiSearchEnv reported when the
#: digests were first taken; keys added later are not part of the pinned numbers)
INFO_KEYS = ("rse", "trace", "entropy", "targets_found", "targets_total", "precision", "recall", "collisions",
             "elapsed_s", "remaining_s", "path", "shot_poses", "action_clipped", "waypoints", "reward_terms",
             "min_separation_m")
CURVE_KEYS = ("t_s", "rse", "trace", "entropy", "targets_found", "targets_total", "precision", "recall",
              "collisions", "reward")
#: curve columns added after the runs' digests were recorded (not part of the pinned numbers)
ADDED_COLUMNS = ("false_alarms",)
N_FIXED_STEPS = 6
PARTS = ("episodes", "policies", "runs")


def _feed(h, x) -> None:
    """Feed ``x`` into the hash canonically (floats by bit pattern, dicts by sorted key)."""
    if isinstance(x, dict):
        h.update(b"{")
        for k in sorted(x, key=str):
            h.update(str(k).encode() + b":")
            _feed(h, x[k])
        h.update(b"}")
    elif isinstance(x, (list, tuple)):
        h.update(b"[")
        for v in x:
            _feed(h, v)
        h.update(b"]")
    elif isinstance(x, (bool, np.bool_)):
        h.update(b"T" if x else b"F")
    elif isinstance(x, (int, np.integer)):
        h.update(b"i" + str(int(x)).encode())
    elif isinstance(x, (float, np.floating)):
        h.update(b"f" + np.float64(x).tobytes())
    elif isinstance(x, np.ndarray):
        h.update(b"a" + str(x.dtype).encode() + str(x.shape).encode() + np.ascontiguousarray(x).tobytes())
    elif x is None:
        h.update(b"N")
    else:
        h.update(b"s" + str(x).encode())


def digest(x) -> str:
    h = hashlib.sha256()
    _feed(h, x)
    return h.hexdigest()


def platform_key() -> dict:
    import scipy.linalg  # noqa: F401  (SciPy's BLAS is part of the key: load it first, whatever ran before)
    from threadpoolctl import threadpool_info

    # numpy's and scipy's BLAS only (what the maps compute with): torch or pybullet, loaded or
    # not by whatever ran before, bring their own, and the key must not depend on import order
    blas = sorted({f"{i.get('internal_api')}:{i.get('architecture')}" for i in threadpool_info()
                   if i.get("user_api") == "blas" and any(f"{lib}.libs" in str(i.get("filepath", ""))
                                                           for lib in ("numpy", "scipy"))})
    return {"machine": platform.machine(), "numpy": np.__version__, "blas": blas}


# --------------------------------------------------------------------------- episodes


def _fixed_actions(shape: tuple) -> list[np.ndarray]:
    rng = np.random.default_rng(1234)
    return [rng.uniform(-1.0, 1.0, size=shape).astype(np.float32) for _ in range(N_FIXED_STEPS)]


def _info_record(info: dict, reset: bool = False) -> dict:
    """The info keys the digests were taken on. A reset's ``waypoints`` were an empty (0, 3)
    array when the digests were recorded; since the vector-env change (issue 13) they are
    the start repeated, of the steps' fixed shape: both say "no plan yet", so a reset's
    waypoints are recorded as empty."""
    out = {k: info[k] for k in INFO_KEYS if k in info}
    if reset and "waypoints" in out:
        out["waypoints"] = np.zeros((0, 3))
    return out


def _step_record(obs, reward, term, trunc, info) -> list:
    return [obs, float(reward), bool(term), bool(trunc), _info_record(info)]


def search_episode(env_id: str, how: str, seed: int = 0) -> str:
    import gymnasium as gym

    from ipp_gym.agents.registry import make_agent

    env = gym.make(env_id, trace_info=True).unwrapped
    obs, info = env.reset(seed=seed)
    records = [[obs, 0.0, False, False, _info_record(info, reset=True)]]
    if how == "fixed":
        for a in _fixed_actions(env.action_space.shape):
            obs, r, term, trunc, info = env.step(a)
            records.append(_step_record(obs, r, term, trunc, info))
            if term or trunc:
                break
    else:
        agent = make_agent("random")
        agent.reset(env.planning_context(), seed)
        term = trunc = False
        while not (term or trunc):
            obs, r, term, trunc, info = env.step(agent.act(obs, env.planning_context()))
            records.append(_step_record(obs, r, term, trunc, info))
    return digest(records)


def multi_episode(env_id: str, how: str, seed: int = 0, n_uavs: int = 2) -> str:
    from ipp_gym import ENV_IDS
    from ipp_gym.agents.team import TeamAgent
    from ipp_gym.envs.multi import MultiSearchEnv

    kw = ENV_IDS[env_id]
    env = MultiSearchEnv(kw["scenario"], n_uavs=n_uavs, n_waypoints=kw["n_waypoints"], trace_info=True,
                         scenario_pin=kw.get("scenario_pin"))
    obs, infos = env.reset(seed=seed)
    records = [[obs, {a: _info_record(i, reset=True) for a, i in infos.items()}]]
    team = None
    if how == "random":
        team = TeamAgent("random", n_uavs)
        team.reset(env, seed)
    fixed = _fixed_actions((n_uavs,) + env.action_space(env.possible_agents[0]).shape)
    step = 0
    while env.agents and step < 200:
        if team is None:
            if step >= N_FIXED_STEPS:
                break
            actions = {a: fixed[step][i] for i, a in enumerate(env.possible_agents) if a in env.agents}
        else:
            actions = team.act(obs, env)
        obs, rew, terms, truncs, infos = env.step(actions)
        records.append([obs, rew, terms, truncs, {a: _info_record(i) for a, i in infos.items()}])
        step += 1
    return digest(records)


def episodes() -> dict:
    from ipp_gym import THESIS_ENV_IDS

    out = {}
    for env_id in THESIS_ENV_IDS:  # the thesis's env, pinned; the learnable ids came later
        for how in ("fixed", "random"):
            out[f"search/{env_id}/{how}"] = search_episode(env_id, how)
            out[f"multi/{env_id}/{how}"] = multi_episode(env_id, how)
    return out


# --------------------------------------------------------------------------- policies


def _curve_digest(curve: list[dict]) -> str:
    return digest([{k: row.get(k) for k in CURVE_KEYS} for row in curve])


def policies() -> dict:
    from ipp_gym.agents.config import agent_from_config, load_agent_config
    from ipp_gym.agents.rollout import run_episode
    from ipp_gym.agents.team import TeamAgent, run_team_episode
    from ipp_gym.envs import SearchEnv
    from ipp_gym.envs.multi import MultiSearchEnv

    out = {}
    for seed in (0, 1):
        agent = agent_from_config(load_agent_config("ppo"))
        res = run_episode(SearchEnv("people_one_side", trace_info=True), agent, seed=seed)
        out[f"ppo/people_one_side/seed_{seed}"] = _curve_digest(res["curve"])
    cfg = load_agent_config("ppo_team")
    team = TeamAgent(cfg.type, 2, **cfg.params)
    res = run_team_episode(MultiSearchEnv("people_one_side", n_uavs=2, trace_info=True), team, seed=0)
    out["ppo_team_x2/people_one_side/seed_0"] = _curve_digest(res["curve"])
    return out


# --------------------------------------------------------------------------- runs


def _csv_digest(path: Path) -> str:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, h in enumerate(header) if h not in ("plan_s", *ADDED_COLUMNS)]
    return digest([[line.split(",")[i] for i in keep] for line in lines])


def runs(workers: int = 2) -> dict:
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for exp in ("fig6_11", "multi_uav"):
            cmd = [sys.executable, "-m", "ipp_gym.cli", "run", exp, "--quick", "--workers", str(workers),
                   "--results", tmp, "--no-report", "--no-progress"]
            subprocess.run(cmd, check=True, env={**os.environ, "MPLBACKEND": "Agg"})
            folder = Path(tmp) / f"{exp}_quick"
            for csv in sorted(folder.rglob("seed_*.csv")):
                out[f"{exp}_quick/{csv.relative_to(folder).as_posix()}"] = _csv_digest(csv)
    return out


# --------------------------------------------------------------------------- main


def compute(parts: list[str]) -> dict:
    """The digests of ``parts``, with one BLAS thread in every BLAS library the code uses.

    Multi-threaded BLAS sums in another order, so the bits of a GP update depend on the
    thread count; ``threadpool_limits`` only reaches the libraries loaded when it starts, so
    SciPy's (the maps' hot path) is loaded first, whatever was imported before this call.
    """
    import scipy.linalg  # noqa: F401  (SciPy's own OpenBLAS, loaded before the limit)
    from threadpoolctl import threadpool_limits

    funcs = {"episodes": episodes, "policies": policies, "runs": runs}
    out = {}
    with threadpool_limits(limits=1):
        for p in parts:
            out[p] = funcs[p]()
    return out


def platform_entry(data: dict, key: dict | None = None) -> dict | None:
    """The digests in ``data`` (a digests file's content) taken on platform ``key`` (this
    one by default): the top level or one of ``other_platforms``; None if neither."""
    key = platform_key() if key is None else key
    if data.get("platform") == key:
        return data
    return next((e for e in data.get("other_platforms", []) if e.get("platform") == key), None)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=["record", "check"])
    ap.add_argument("path", type=Path)
    ap.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated subset of {','.join(PARTS)}")
    ap.add_argument("--at", default=None, help="record: the commit the digests are taken at (noted beside them)")
    args = ap.parse_args(argv)
    parts = [p for p in args.parts.split(",") if p]
    bad = sorted(set(parts) - set(PARTS))
    if bad:
        ap.error(f"unknown part(s) {bad}; choose from {list(PARTS)}")
    if args.mode == "check" and not args.path.is_file():
        ap.error(f"no digests file at {args.path}")
    got = compute(parts)
    key = platform_key()
    if args.mode == "record":
        data = json.loads(args.path.read_text()) if args.path.is_file() else {}
        entry = platform_entry(data, key)
        if entry is None:
            if data:  # another platform's digests are there: add this one's beside them
                entry = {"platform": key}
                data.setdefault("other_platforms", []).append(entry)
            else:
                entry = data
                entry["platform"] = key
        entry.update(got)
        if args.at:
            entry["recorded_at"] = args.at
        args.path.parent.mkdir(parents=True, exist_ok=True)
        args.path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        print(f"recorded {sum(len(v) for v in got.values())} digests in {args.path} for {key}")
        return 0
    data = json.loads(args.path.read_text())
    want = platform_entry(data, key)
    if want is None:
        known = [data.get("platform")] + [e.get("platform") for e in data.get("other_platforms", [])]
        print(f"note: no digests for this platform {key} in {args.path} (it has {known}); "
              f"comparing with the first")
        want = data
    diff = []
    for p in parts:
        if p not in want:
            diff.append(f"{p}: not recorded for this platform")
            continue
        for k in sorted(set(want[p]) | set(got[p])):
            if want[p].get(k) != got[p].get(k):
                diff.append(f"{p}: {k}")
    n = sum(len(v) for v in got.values())
    if diff:
        print(f"{len(diff)} of {n} digests differ:\n  " + "\n  ".join(diff))
        return 1
    print(f"all {n} digests match")
    return 0


if __name__ == "__main__":
    sys.exit(main())
