"""The experiment harness: run every (scenario, agent, seed) trial of an experiment.

``ipp-gym run EXPERIMENT`` calls :func:`run_experiment`. A trial builds the scenario's
:class:`~ipp_gym.envs.SearchEnv`, the agent (:func:`ipp_gym.agents.registry.make_agent`) and flies one
episode with :func:`ipp_gym.agents.rollout.run_episode`; its randomness comes from its seed alone,
so a trial gives the same curve in any process, locally or on Ray.

Layout of a results folder (``<results>/<experiment>/``)::

    experiment.json                      the resolved experiment: config, scenarios, agents, seeds
    <scenario>/<agent>/seed_0007.csv     the curve: one row per decision (row 0 = the start)
    <scenario>/<agent>/seed_0007.json    the sidecar: status, wall time, versions, configs, error
    report/                              what ``ipp-gym report`` writes (plots, report.md)

Curve columns (:data:`COLUMNS`): ``step``, ``t_s`` (flight time; run time, planning
included, with the experiment's ``time_axis: run``), ``rse``, ``trace``, ``entropy``,
``targets_found``, ``targets_total``, ``precision``, ``recall``, ``collisions``, ``plan_s``
(the agent's wall time for the decision that led to the row), ``reward``, ``max_height_m``
(the highest point flown so far). Floats
are written with ``repr`` (they read back bit for bit); a metric the map does not have is
empty.

Robustness:

* **Atomic writes.** Each file is written to a temporary file in the same folder and moved
  into place with ``os.replace``; the curve first, then the sidecar. Only the parent process
  writes (workers return their results), so a killed sweep leaves whole files or none.
* **Resume.** A trial is complete when its sidecar says ``ok``, carries the fingerprint of the
  trial's resolved scenario, agent and seed and the *code key* of what flew it, and the
  curve's SHA-256 matches. The code key (:func:`code_record`) covers the agent's class, its
  distribution, version and a hash of its source (:mod:`ipp_gym.agents.provenance`; a
  module file's hash when it is not packaged), the files it loads (a policy's checkpoint)
  and ipp-gym's version and source hash. A re-run skips complete trials and re-runs the
  rest (errored ones, other configs, changed code), saying how many and why
  (:attr:`RunSummary.rerun`); ``force=True`` re-runs every trial. A local worker checks the
  trial's code record against the sources on disk before and after the trial
  (:func:`code_drift`): a source saved during a sweep makes the trials it touches errors
  (not flown, or the curve kept as a partial one), never results under the old key.
* **Errors.** An exception in a trial (the agent's ``act``, a bad config) is caught in the
  worker; the sidecar gets ``status: error``, the message and the traceback; the sweep goes on
  and :func:`run_experiment` reports the failures.

Parallelism: local worker processes (``spawn``), ``workers`` of them, each with one BLAS
thread (``OMP_NUM_THREADS`` and friends set before the worker starts, and ``threadpoolctl``
around the episode); or Ray (``backend="ray"``): a local Ray started here with ``workers``
CPUs, or an existing cluster at ``address`` (ipp-gym must be installed on its nodes).
Workers die with the parent (``PR_SET_PDEATHSIG`` on Linux), so a killed sweep leaves no
orphans writing behind a re-run.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import multiprocessing as mp
from multiprocessing import connection as mp_connection
import numbers
import os
import platform
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from threadpoolctl import threadpool_limits

from ipp_gym.agents.provenance import class_provenance, ipp_gym_provenance, source_digest
from ipp_gym.agents.registry import make_agent, resolve_agent_class
from ipp_gym.agents.rollout import EpisodeFailed, run_episode
from ipp_gym.agents.team import TeamAgent, run_team_episode
from ipp_gym.config import ScenarioConfig
from ipp_gym.envs import SearchEnv
from ipp_gym.envs.audit import SafetyAudit
from ipp_gym.envs.multi import MultiSearchEnv

from ipp_gym.experiments.config import ExperimentConfig
from ipp_gym.metrics import map_metric_names
from ipp_gym.parallel import THREAD_ENV, single_threaded_workers
from ipp_gym.workdir import ENV_VAR as WORKDIR_ENV
from ipp_gym.workdir import install_from_env

__all__ = [
    "COLUMNS",
    "columns",
    "THREAD_ENV",
    "Trial",
    "RunSummary",
    "plan_trials",
    "run_trial",
    "run_experiment",
    "trial_status",
    "trial_state",
    "code_record",
    "code_drift",
    "atomic_write",
    "read_curve",
    "default_workers",
]

def columns() -> tuple[str, ...]:
    """The curve CSV's columns: ``step``, ``t_s``, every map metric registered in
    :data:`ipp_gym.metrics.METRICS`, ``collisions``, ``plan_s``, ``reward``, ``max_height_m``."""
    return ("step", "t_s") + map_metric_names() + ("collisions", "plan_s", "reward", "max_height_m")


#: the columns of the built-in metrics (see :func:`columns`)
COLUMNS = columns()
SCHEMA_VERSION = 1


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


# --------------------------------------------------------------------------- trials


@dataclass(frozen=True)
class Trial:
    """One (scenario, agent, seed) of an experiment, with its resolved configs."""

    experiment: str
    scenario: str
    agent: str
    seed: int
    scenario_config: dict = field(repr=False, compare=False)
    agent_config: dict = field(repr=False, compare=False)
    n_waypoints: int = 2
    n_uavs: int = 1
    start_spacing_m: float = 3.0
    time_axis: str = "flight"
    code: dict = field(default_factory=dict, repr=False, compare=False)
    env_options: dict = field(default_factory=dict, repr=False, compare=False)
    audit: bool = False

    @property
    def code_key(self) -> str:
        """SHA-256 of :attr:`code` (:func:`code_record`): what must not change for a
        recorded trial to stand."""
        code = dict(self.code)
        if isinstance(code.get("planner"), dict):  # where an unpackaged module lies is not what it is
            code["planner"] = {k: v for k, v in code["planner"].items() if k != "file"}
        return hashlib.sha256(json.dumps(code, sort_keys=True).encode()).hexdigest()

    @property
    def stem(self) -> Path:
        return Path(self.scenario) / self.agent / f"seed_{self.seed:04d}"

    @property
    def fingerprint(self) -> str:
        data = {"scenario": self.scenario_config, "agent": self.agent_config, "seed": self.seed,
                "n_waypoints": self.n_waypoints, "schema": SCHEMA_VERSION}
        if self.n_uavs != 1:  # a single UAV's fingerprint is what it was before teams
            data.update(n_uavs=self.n_uavs, start_spacing_m=self.start_spacing_m)
        if self.time_axis != "flight":  # a flight-time trial's fingerprint is what it was before run time
            data.update(time_axis=self.time_axis)
        if self.env_options:  # a thesis-env trial's fingerprint is what it was before env options
            data.update(env=self.env_options)
        if self.audit:  # an audited trial's sidecar holds the audit: an unaudited record does not stand for it
            data.update(audit=True)
        blob = json.dumps(data, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()

    def payload(self) -> dict:
        return {"experiment": self.experiment, "scenario": self.scenario, "agent": self.agent, "seed": self.seed,
                "scenario_config": self.scenario_config, "agent_config": self.agent_config,
                "n_waypoints": self.n_waypoints, "n_uavs": self.n_uavs, "start_spacing_m": self.start_spacing_m,
                "time_axis": self.time_axis, "env_options": dict(self.env_options), "audit": self.audit}

    def __str__(self) -> str:
        return f"{self.scenario}/{self.agent}/seed {self.seed}"


def code_record(agent_type: str, params: dict) -> dict:
    """What produced a trial of an agent, besides its config: the agent's provenance
    (:func:`~ipp_gym.agents.provenance.class_provenance`: class, distribution, version,
    source hash), the SHA-256 of every file the class says it loads (its optional
    ``provenance_files(params)``: a learned policy's checkpoint) and ipp-gym's version and
    source hash. :attr:`Trial.code_key` hashes it."""
    cls = resolve_agent_class(agent_type)
    planner = class_provenance(cls)
    files = {}
    hook = getattr(cls, "provenance_files", None)
    if callable(hook):
        for f in hook(params) or ():
            files[str(f)] = _sha256(Path(f)) if Path(f).is_file() else None
    lib = ipp_gym_provenance()
    return {"planner": planner, "files": files,
            "ipp_gym": {"version": lib.get("version"), "source_sha256": lib.get("source_sha256")}}


def code_drift(code: dict) -> str | None:
    """What of a trial's code record (:func:`code_record`) no longer matches the sources and
    files on disk, in words, or None when all match. Reads ipp-gym's and the planner's
    sources now (:func:`~ipp_gym.agents.provenance.source_digest`, ~10 ms) and the files the
    agent loads; a file that is gone is left to the trial, which fails on it."""
    parts = []
    lib = code.get("ipp_gym") or {}
    if lib.get("source_sha256") and source_digest("ipp_gym") != lib["source_sha256"]:
        parts.append("ipp-gym's source")
    planner = code.get("planner") or {}
    module = str(planner.get("class") or "").partition(":")[0]
    top = module.partition(".")[0]
    if planner.get("source_sha256") and top and module != "__main__" and top != "ipp_gym":
        if source_digest(top, planner.get("file")) != planner["source_sha256"]:
            parts.append(f"the planner's source ({planner.get('file') or planner.get('distribution') or top})")
    for f, sha in sorted((code.get("files") or {}).items()):
        if sha is not None and Path(f).is_file() and _sha256(Path(f)) != sha:
            parts.append(f"the file {f}")
    return ", ".join(parts) or None


def plan_trials(exp: ExperimentConfig) -> list[Trial]:
    """Every trial of ``exp``, seed by seed (so a partial sweep covers all agents evenly)."""
    scen = []
    for i, ref in enumerate(exp.scenarios):
        cfg = exp.scenario_config(i)
        scen.append((ref.key, cfg.model_dump(mode="json"), cfg.flight.control_points - 1))
    agents = []
    codes: dict[str, dict] = {}
    for label, a, n in exp.teams():
        if a.name not in codes:
            codes[a.name] = code_record(a.type, dict(a.params))
        agents.append((label, a.model_dump(mode="json"), n, codes[a.name]))
    return [Trial(exp.name, label, name, int(seed), scfg, acfg, nwp, n, float(exp.start_spacing_m), exp.time_axis,
                  code, dict(exp.env), bool(exp.audit))
            for seed in exp.trial_seeds() for (label, scfg, nwp) in scen for (name, acfg, n, code) in agents]


def _versions() -> dict:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for mod in ("ipp_gym", "numpy", "scipy", "gymnasium", "cma", "pydantic"):
        try:
            out[mod] = getattr(__import__(mod), "__version__", None)
        except Exception:  # pragma: no cover
            out[mod] = None
    return out


def _rows(curve: list[dict]) -> list[dict]:
    return [{"step": i, **{k: r.get(k) for k in columns() if k != "step"}} for i, r in enumerate(curve)]


def run_trial(payload: dict) -> dict:
    """Fly one trial (in a worker); never raises: an exception becomes ``status: error``."""
    t0 = time.perf_counter()
    out: dict[str, Any] = {"status": "error", "host": platform.node(), "pid": os.getpid()}
    audit = None
    install_from_env()  # the command line's working directory, when a finder serves it
    code = payload.get("code")  # the local backend's workers check that what flies is what the trial is keyed on
    if code:
        drift = code_drift(code)
        if drift:
            out.update(error=f"the code changed after the sweep was planned ({drift} differs from what the trial "
                             "is keyed on); not flown: run the experiment again", traceback=None,
                       wall_s=time.perf_counter() - t0, versions=_versions())
            return out
    try:
        cfg = ScenarioConfig.model_validate(payload["scenario_config"], context={"base_dir": Path.cwd()})
        acfg = payload["agent_config"]
        n_uavs = int(payload.get("n_uavs", 1))
        if n_uavs == 1:
            env = SearchEnv(cfg, n_waypoints=payload["n_waypoints"], trace_info=True, **payload.get("env_options", {}))
            if payload.get("audit"):
                env = audit = SafetyAudit(env)
            agent = make_agent(acfg["type"], name=acfg["name"], **acfg.get("params", {}))
            with threadpool_limits(limits=1):
                res = run_episode(env, agent, seed=int(payload["seed"]), time_axis=payload.get("time_axis", "flight"))
            out["shot_heights_m"] = [round(float(z), 4) for z in env.unwrapped.shot_poses[:, 2]]
        else:
            env = MultiSearchEnv(cfg, n_uavs=n_uavs, n_waypoints=payload["n_waypoints"],
                                 start_spacing_m=float(payload.get("start_spacing_m", 3.0)), trace_info=True,
                                 **payload.get("env_options", {}))
            team = TeamAgent(acfg["type"], n_uavs, name=payload["agent"], **acfg.get("params", {}))
            with threadpool_limits(limits=1):
                res = run_team_episode(env, team, seed=int(payload["seed"]))
            out.update(n_uavs=n_uavs, min_separation_m=float(res["min_separation_m"]),
                       shot_heights_m=[round(float(p[2]), 4) for a in env.possible_agents for p in env._shot_poses[a]])
        out.update(status="ok", curve=_rows(res["curve"]), terminated=res["terminated"], truncated=res["truncated"],
                   steps=res["steps"], episode_return=float(res["return"]), plan_s_total=float(res["plan_s_total"]),
                   clipped_actions=int(res.get("clipped_actions", 0)))
    except BaseException as exc:  # noqa: BLE001 - a trial's failure is data, the sweep goes on
        if isinstance(exc, KeyboardInterrupt):
            raise
        if isinstance(exc, EpisodeFailed):  # keep the curve up to the failure and where it failed
            cause = exc.__cause__ or exc
            out.update(error=f"{exc} (at decision {exc.step})", failed_at_step=int(exc.step),
                       partial_curve=_rows(exc.partial.get("curve") or []),
                       clipped_actions=int(exc.partial.get("clipped_actions", 0)),
                       traceback="".join(traceback.format_exception(type(cause), cause, cause.__traceback__)))
        else:
            out.update(error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
    if audit is not None:  # what the audit saw, up to a failure too
        out["audit"] = audit.summary()
    if code and out["status"] == "ok":
        drift = code_drift(code)
        if drift:  # modules imported during the trial may be the new ones: the result is not the key's
            out.update(status="error", partial_curve=out.pop("curve"), traceback=None,
                       error=f"the code changed while the trial ran ({drift}): its curve is kept as a partial "
                             "curve, not as a result; run the experiment again")
    out["wall_s"] = time.perf_counter() - t0
    out["versions"] = _versions()
    return out


# --------------------------------------------------------------------------- files


def _umask() -> int:
    """The process's umask (read by setting it and back: there is no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``, with the
    permissions a plain ``open`` would give (0666 less the umask; ``mkstemp`` makes 0600)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _cell(v: Any) -> str:
    """A CSV cell: integers as integers, floats by repr (exact round trip), None empty."""
    if v is None:
        return ""
    if isinstance(v, (bool, numbers.Integral)):
        return str(int(v))
    return repr(float(v))


def curve_csv(rows: list[dict]) -> bytes:
    cols = columns()
    cols += tuple(k for k in (rows[0] if rows else {}) if k not in cols)  # a worker's plugin metrics
    lines = [",".join(cols)]
    for r in rows:
        lines.append(",".join(_cell(r.get(k)) for k in cols))
    return ("\n".join(lines) + "\n").encode()


def read_curve(path: str | os.PathLike[str]) -> dict[str, list[float]]:
    """A curve CSV as columns of floats (NaN where empty)."""
    text = Path(path).read_text().splitlines()
    header = text[0].split(",")
    cols: dict[str, list[float]] = {h: [] for h in header}
    for line in text[1:]:
        if not line:
            continue
        for h, v in zip(header, line.split(",")):
            cols[h].append(float(v) if v != "" else float("nan"))
    return cols


def remove_stale_temp_files(folder: Path) -> int:
    """Delete temporary files that a killed writer left (their pid is no longer running)."""
    n = 0
    for p in folder.rglob(".*.tmp"):
        try:
            pid = int(p.name.rsplit(".", 3)[-3])
        except (ValueError, IndexError):
            continue
        try:
            os.kill(pid, 0)
            alive = pid != os.getpid()
        except ProcessLookupError:
            alive = False
        except PermissionError:
            alive = True
        if not alive:
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                n += 1
    return n


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def trial_status(folder: Path, trial: Trial) -> str:
    """``complete``, ``error``, ``stale`` (another config), ``code`` (other code flew it),
    ``partial`` or ``missing`` (see :func:`trial_state` for why)."""
    return trial_state(folder, trial)[0]


def _code_change(old: dict | None, new: dict) -> str:
    """In words, what differs between a sidecar's code record and the trial's."""
    if not old:
        return "recorded without a code key (before ipp-gym keyed trials on their code)"
    parts = []
    op, np_ = old.get("planner") or {}, new.get("planner") or {}
    name = np_.get("distribution") or np_.get("file") or np_.get("class")
    if op.get("class") != np_.get("class"):
        parts.append(f"agent class {op.get('class')} -> {np_.get('class')}")
    if (op.get("distribution"), op.get("version")) != (np_.get("distribution"), np_.get("version")):
        parts.append(f"planner version {op.get('distribution')} {op.get('version')} -> "
                     f"{np_.get('distribution')} {np_.get('version')}")
    if op.get("source_sha256") != np_.get("source_sha256"):
        own = np_.get("source_sha256") == (new.get("ipp_gym") or {}).get("source_sha256")
        parts.append(f"planner source changed ({'ipp-gym, its own agent' if own else name})")
    if old.get("files") != new.get("files"):
        parts.append("a file the agent loads changed (" + ", ".join(
            sorted(k for k in set(old.get("files", {})) | set(new.get("files", {}))
                   if old.get("files", {}).get(k) != new.get("files", {}).get(k))) + ")")
    oi, ni = old.get("ipp_gym") or {}, new.get("ipp_gym") or {}
    if oi.get("version") != ni.get("version"):
        parts.append(f"ipp-gym {oi.get('version')} -> {ni.get('version')}")
    elif oi.get("source_sha256") != ni.get("source_sha256") and np_.get("source_sha256") != ni.get("source_sha256"):
        parts.append("ipp-gym's source changed")  # (said above already when the planner is ipp-gym's own)
    return "; ".join(parts) or "code key differs"


def trial_state(folder: Path, trial: Trial) -> tuple[str, str]:
    """``(status, why)``: :func:`trial_status` with the reason a trial is run again
    (empty when complete)."""
    side = folder / trial.stem.with_suffix(".json")
    csv = folder / trial.stem.with_suffix(".csv")
    if not side.is_file():
        return ("partial", "a curve without its sidecar") if csv.exists() else ("missing", "not run yet")
    try:
        meta = json.loads(side.read_text())
    except (OSError, ValueError):
        return "partial", "unreadable sidecar"
    if meta.get("fingerprint") != trial.fingerprint:
        return "stale", "its scenario, agent or seed config changed"
    if meta.get("status") != "ok":
        return "error", "it failed last time"
    if trial.code and meta.get("code_key") != trial.code_key:
        return "code", _code_change(meta.get("code"), trial.code)
    if not csv.is_file() or _sha256(csv) != meta.get("curve_sha256"):
        return "partial", "its curve is missing or does not match the sidecar"
    return "complete", ""


def _write_trial(folder: Path, trial: Trial, result: dict, extra: dict) -> None:
    side = folder / trial.stem.with_suffix(".json")
    csv = folder / trial.stem.with_suffix(".csv")
    meta = {"schema": SCHEMA_VERSION, "experiment": trial.experiment, "scenario": trial.scenario,
            "agent": trial.agent, "seed": trial.seed, "status": result["status"], "fingerprint": trial.fingerprint}
    if trial.code:
        meta.update(code_key=trial.code_key, code=trial.code)
    if result["status"] == "ok":
        data = curve_csv(result["curve"])
        atomic_write(csv, data)
        with contextlib.suppress(FileNotFoundError):
            csv.with_suffix(".partial.csv").unlink()  # an earlier failure's
        meta.update(curve_file=csv.name, curve_sha256=hashlib.sha256(data).hexdigest(), rows=len(result["curve"]),
                    steps=result["steps"], terminated=result["terminated"], truncated=result["truncated"],
                    episode_return=result["episode_return"], plan_s_total=result["plan_s_total"],
                    clipped_actions=result.get("clipped_actions", 0))
        if "shot_heights_m" in result:  # every shot's height, in the order taken (the report's quartiles)
            meta["shot_heights_m"] = result["shot_heights_m"]
        if "n_uavs" in result:
            sep = result.get("min_separation_m")
            meta.update(n_uavs=result["n_uavs"],
                        min_separation_m=None if sep is None or not np.isfinite(sep) else float(sep))
    else:
        with contextlib.suppress(FileNotFoundError):
            csv.unlink()
        partial = csv.with_suffix(".partial.csv")
        if result.get("partial_curve"):  # the curve up to the failure, beside (never as) a result
            data = curve_csv(result["partial_curve"])
            atomic_write(partial, data)
            meta.update(partial_curve_file=partial.name, partial_curve_sha256=hashlib.sha256(data).hexdigest(),
                        failed_at_step=result.get("failed_at_step"), clipped_actions=result.get("clipped_actions", 0))
        else:
            with contextlib.suppress(FileNotFoundError):
                partial.unlink()
        meta.update(error=result.get("error"), traceback=result.get("traceback"))
    if "audit" in result:  # the independent contact and band-exit counts (experiment key audit)
        meta["audit"] = result["audit"]
    meta.update(wall_s=result.get("wall_s"), host=result.get("host"), pid=result.get("pid"),
                finished_at=datetime.now(timezone.utc).isoformat(timespec="seconds"),
                versions={**(result.get("versions") or {}), **extra.get("versions", {})},
                backend=extra.get("backend"),
                config={"scenario": trial.scenario_config, "agent": trial.agent_config,
                        "n_waypoints": trial.n_waypoints, "seed": trial.seed})
    atomic_write(side, (json.dumps(meta, indent=1, sort_keys=True) + "\n").encode())


def _git_commit() -> str | None:
    try:
        root = Path(__file__).resolve().parents[1]
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or None if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def _write_experiment(folder: Path, exp: ExperimentConfig, trials: list[Trial]) -> None:
    scen = {}
    for t in trials:
        scen.setdefault(t.scenario, t.scenario_config)
    data = {"schema": SCHEMA_VERSION, "name": exp.name, "config": exp.model_dump(mode="json"),
            "scenarios": scen, "agents": {a.name: a.model_dump(mode="json") for a in exp.agents},
            "teams": {label: n for label, _, n in exp.teams()},
            "seeds": list(exp.trial_seeds()),
            "written_at": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    atomic_write(folder / "experiment.json", (json.dumps(data, indent=1) + "\n").encode())


# --------------------------------------------------------------------------- backends


def _worker_init(parent_pid: int) -> None:
    """Die with the parent (a killed sweep leaves no orphan workers), one BLAS thread."""
    os.environ.update(THREAD_ENV)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes
            import signal

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    if os.getppid() != parent_pid:  # the parent died before prctl
        os._exit(1)


class _Worker:
    """One spawned worker process and the pipe it takes trials on (one trial at a time)."""

    def __init__(self, ctx, limits: "TrialLimits") -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_loop, args=(child, os.getpid(), limits.memory_gb), daemon=True)
        self.proc.start()
        child.close()
        self.trial: Trial | None = None
        self.started = 0.0

    def give(self, trial: Trial) -> None:
        self.trial, self.started = trial, time.monotonic()
        # with its code record: the worker checks the sources on disk against it before and after
        # the trial (a source edited during a sweep would otherwise fly under the old key). Ray's
        # workers are not sent it: a node's install may lay the same sources out differently.
        self.conn.send(dict(trial.payload(), code=trial.code) if trial.code else trial.payload())

    def stop(self, kill: bool = False) -> None:
        with contextlib.suppress(Exception):
            if kill:
                self.proc.kill()
            else:
                self.conn.send(None)
        with contextlib.suppress(Exception):
            self.proc.join(timeout=None if kill else 5)
            if self.proc.is_alive():
                self.proc.kill()
                self.proc.join()
        with contextlib.suppress(Exception):
            self.conn.close()


def _worker_loop(conn, parent_pid: int, memory_gb: float | None) -> None:
    """A worker: trials in, results out, until told to stop (None) or the parent goes."""
    _worker_init(parent_pid)
    if memory_gb:
        import resource

        limit = int(memory_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    while True:
        try:
            payload = conn.recv()
        except (EOFError, OSError):
            return
        if payload is None:
            return
        conn.send(run_trial(payload))


@dataclass(frozen=True)
class TrialLimits:
    """What one trial may take: wall time [s] (``--trial-timeout``, the experiment's
    ``trial_timeout_s``) and address space [GiB] (``--trial-memory-gb``); None: unbounded."""

    timeout_s: float | None = None
    memory_gb: float | None = None


def _died(proc) -> str:
    code = proc.exitcode
    if code is not None and code < 0:
        import signal as _signal

        with contextlib.suppress(ValueError):
            return f"killed by {_signal.Signals(-code).name}"
    return f"exit code {code}"


def _iter_local(todo: list[Trial], workers: int, limits: TrialLimits | None = None) -> Iterator[tuple[Trial, dict]]:
    """Results as trials finish, on ``workers`` spawned processes, one trial each at a time.

    Isolation: a worker that dies (a signal, ``os._exit``, the OOM killer) takes only the
    trial it held with it — that trial is recorded as failed with how the process ended,
    a fresh worker takes its slot, and every other trial runs on. A trial past
    ``limits.timeout_s`` has its worker killed and is recorded as timed out. A worker whose
    trial failed in any way is replaced too, so nothing a failing planner left in its
    process (memory it holds, threads, module state) reaches the next trial."""
    limits = limits or TrialLimits()
    ctx = mp.get_context("spawn")
    pending = list(reversed(todo))
    with single_threaded_workers():
        pool = [_Worker(ctx, limits) for _ in range(workers)]
        try:
            while pending or any(w.trial is not None for w in pool):
                for w in pool:
                    if w.trial is None and pending:
                        w.give(pending.pop())
                busy = [w for w in pool if w.trial is not None]
                wait_s = 1.0
                if limits.timeout_s:
                    now = time.monotonic()
                    wait_s = max(0.01, min([wait_s] + [w.started + limits.timeout_s - now for w in busy]))
                ready = set(mp_connection.wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=wait_s))
                for i, w in enumerate(pool):
                    if w.trial is None:
                        continue
                    t = w.trial
                    if w.conn in ready:
                        try:
                            result = w.conn.recv()
                        except (EOFError, OSError):
                            result = None
                        if result is not None:
                            w.trial = None
                            if result.get("status") != "ok":  # whatever the trial left behind (memory it
                                w.stop()                        # could not free, threads, state) goes with it
                                pool[i] = _Worker(ctx, limits)
                            yield t, result
                            continue
                    if w.proc.sentinel in ready or not w.proc.is_alive():
                        w.proc.join(timeout=5)
                        why = _died(w.proc)
                        w.stop(kill=True)
                        pool[i] = _Worker(ctx, limits)
                        yield t, {"status": "error", "error": f"worker process died ({why}) while running this trial; "
                                  "the other trials ran on in fresh workers", "traceback": None}
                        continue
                    if limits.timeout_s and time.monotonic() - w.started > limits.timeout_s:
                        w.stop(kill=True)
                        pool[i] = _Worker(ctx, limits)
                        yield t, {"status": "error", "error": f"timed out: the trial ran past the per-trial limit of "
                                  f"{limits.timeout_s:g} s (--trial-timeout / trial_timeout_s) and was killed",
                                  "traceback": None}
        except BaseException:  # interrupted (or the consumer stopped): end the workers now
            for w in pool:
                w.stop(kill=True)
            raise
        for w in pool:
            w.stop()


def _iter_ray(todo: list[Trial], workers: int, address: str | None) -> Iterator[tuple[Trial, dict]]:
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError("--ray needs Ray: pip install 'ipp-gym[distributed]'") from exc
    started = False
    if not ray.is_initialized():
        env_vars = dict(THREAD_ENV)
        for var in ("PYTHONPATH", WORKDIR_ENV):  # the command line's working directory (ipp_gym.workdir)
            if os.environ.get(var):
                env_vars[var] = os.environ[var]
        kwargs: dict[str, Any] = {"runtime_env": {"env_vars": env_vars}, "log_to_driver": False}
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, **kwargs)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_trial)
        refs = {remote.remote(t.payload()): t for t in todo}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                t = refs.pop(ref)
                try:
                    yield t, ray.get(ref)
                except Exception as exc:  # a worker crash (the task itself never raises)
                    yield t, {"status": "error", "error": f"ray task failed: {type(exc).__name__}: {exc}",
                              "traceback": traceback.format_exc()}
    finally:
        if started:
            ray.shutdown()


# --------------------------------------------------------------------------- the sweep


@dataclass
class RunSummary:
    experiment: str
    folder: Path
    total: int = 0
    skipped: int = 0
    ran: int = 0
    failed: list[tuple[str, str, Path]] = field(default_factory=list)  # (trial, error, sidecar)
    #: trials that had a result and were run again, by reason (``force``, a changed
    #: config, changed code, an error, a damaged curve)
    rerun: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    interrupted: bool = False

    @property
    def ok(self) -> bool:
        return not self.failed and not self.interrupted


def run_experiment(exp: ExperimentConfig, results: str | os.PathLike[str] = "results", *, workers: int | None = None,
                   backend: str = "local", address: str | None = None, progress: bool = True,
                   log=None, force: bool = False, trial_timeout_s: float | None = None,
                   trial_memory_gb: float | None = None) -> RunSummary:
    """Run every trial of ``exp`` not already complete under ``results/<exp.name>/``.

    Args:
        exp: the experiment (apply ``quick_variant()`` first for the quick run).
        results: the results root.
        workers: parallel trials (default: the CPUs available).
        backend: ``"local"`` (processes) or ``"ray"``.
        address: a Ray cluster's address (``backend="ray"``); None starts a local Ray.
        progress: show a progress bar (tqdm, on stderr).
        log: where to print one-line notes (default: stderr).
        force: run every trial again, complete or not.
        trial_timeout_s: the wall time one trial may take [s] before its worker is killed and
            the trial recorded as timed out (default: the experiment's ``trial_timeout_s``;
            None: no limit). Local backend only.
        trial_memory_gb: the address space one worker may take [GiB] (RLIMIT_AS; a trial
            past it fails with MemoryError, or its worker dies: its own failure). Local only.
    """
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    folder = Path(results) / exp.name
    trials = plan_trials(exp)
    summary = RunSummary(exp.name, folder, total=len(trials))
    folder.mkdir(parents=True, exist_ok=True)
    remove_stale_temp_files(folder)
    _write_experiment(folder, exp, trials)
    todo = []
    for t in trials:
        status, why = trial_state(folder, t)
        if status == "complete" and not force:
            continue
        todo.append(t)
        if status != "missing":
            reason = "--force" if force else why
            summary.rerun[reason] = summary.rerun.get(reason, 0) + 1
    summary.skipped = len(trials) - len(todo)
    if summary.skipped:
        say(f"{exp.name}: {summary.skipped} of {len(trials)} trials already complete, skipped")
    for reason, n in sorted(summary.rerun.items(), key=lambda kv: -kv[1]):
        say(f"{exp.name}: {n} trial(s) re-run: {reason}")
    workers = max(1, min(workers or default_workers(), max(1, len(todo))))
    extra = {"backend": backend if backend == "local" else f"ray{'@' + address if address else ' (local)'}",
             "versions": {"git_commit": _git_commit()}}
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(trials), initial=summary.skipped, desc=exp.name, unit="trial", file=sys.stderr,
                   dynamic_ncols=True, smoothing=0.1)
    try:
        if todo:
            limits = TrialLimits(trial_timeout_s if trial_timeout_s is not None else exp.trial_timeout_s,
                                 trial_memory_gb)
            it = _iter_local(todo, workers, limits) if backend == "local" else _iter_ray(todo, workers, address)
            for trial, result in it:
                _write_trial(folder, trial, result, extra)
                summary.ran += 1
                if result["status"] != "ok":
                    summary.failed.append((str(trial), result.get("error") or "?",
                                           folder / trial.stem.with_suffix(".json")))
                if bar is not None:
                    bar.update(1)
                    if summary.failed:
                        bar.set_postfix(failed=len(summary.failed))
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        if bar is not None:
            bar.close()
    summary.wall_s = time.perf_counter() - t0
    return summary
