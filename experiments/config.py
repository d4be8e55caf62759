"""Experiment configs: ``configs/experiments/*.yaml`` (``kind: experiment``).

An experiment is scenario(s) × agents × seeds, with the metrics to plot and the thesis's
claims to test::

    kind: experiment
    name: fig6_11
    description: "IPP vs coverage at 10 m vs random sampling, GP map"
    thesis: "Fig. 6.11"
    scenarios: [people_one_side]          # names or YAML paths, or {name, label, overrides}
    overrides: {}                         # merged onto every scenario (with_overrides)
    agents:
      - ipp                               # configs/agents/ipp.yaml (or a YAML path)
      - {config: coverage, name: coverage_15m, params: {altitude_m: 15}}   # a config, changed
      - {name: mine, type: "pkg.mod:Planner", params: {}}                  # inline
      - varfrontier                       # an agent type: entry point, built-in or "pkg.mod:Class"
    trials: 25
    seed: 0                               # seeds are seed, seed+1, ... (or list them: seeds, alone)
    budget_s: 150                         # flight.budget_s of every scenario (a scenario's own overrides win)
    metrics: [rse]
    claims:
      - {better: ipp, than: [coverage_10m, random], metric: rse, at: final}
      - {lower_std: ipp, than: random, metric: rse, at: auc}
      - {lower_band_std: ipp, than: random, metric: rse, at: final_half}   # the thesis's "average std"
      - {equivalent: ipp, to: coverage_10m, margin: 0.05, metric: rse, at: {window: [0, 30]}}
      - {equals: ipp, value: 0, metric: collisions}
    quick: {trials: 4, budget_s: 150}     # `ipp-gym run fig6_11 --quick`

Teams: ``n_uavs: [1, 2, 4]`` flies every agent as a team of each size (the multi-UAV env,
:class:`ipp_gym.agents.team.TeamAgent`: one agent per UAV with sequential allocation; a team of one
is the single-UAV env itself). The results and the claims then name each agent per team
size, ``<agent>_x<N>`` (``ipp_x4``); with the default ``n_uavs: [1]`` the names stay as they
are. ``faster: ipp_x4, than: ipp_x1, ratio: 0.5`` claims that A reaches B's final value of
the metric in less than ``ratio`` of B's flight time.

Claim kinds (:class:`Claim`; docs/claims.md gives each with its statistic and the thesis
sentence it serves): ``better``, ``lower_std``, ``faster``, ``equivalent``, ``lower_band_std``
(A against ``than``) and ``equals``, ``below``, ``above``, ``decreasing``, ``increasing`` (A alone).

The quick variant is the same file run with ``--quick``: :meth:`ExperimentConfig.quick_variant`
applies the block and names the result ``<name>_quick`` (its own results folder).

Validating resolves every scenario (with the overrides and budget merged and re-validated)
and every agent (its ``type`` and ``params``), so a typo anywhere fails with the field's
path, e.g. ``agents.1.params.altitude_m: ...`` or ``scenarios.0.overrides: flight.budget_s:
must be > 0``. Relative paths resolve against the experiment file's folder. The kind is declared as
the entry point ``experiment`` of the group ``ipp_gym.config_kinds`` (pyproject.toml).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, ValidationError, ValidationInfo, field_validator, model_validator

from ipp_gym.agents.config import AgentConfig, load_agent_config, resolve_agent_ref
from ipp_gym.agents.registry import resolve_agent_class
from ipp_gym import configio
from ipp_gym.config import ScenarioConfig, load_scenario
from ipp_gym.configio import ConfigError, StrictModel, raise_errors
from ipp_gym.envs.common import EnvOptions
from ipp_gym.metrics import curve_metric_names, lower_is_better

__all__ = [
    "ExperimentConfig",
    "ScenarioRef",
    "Claim",
    "Window",
    "CLAIM_KINDS",
    "PAIRED_KINDS",
    "SINGLE_KINDS",
    "QuickConfig",
    "METRICS",
    "LOWER_IS_BETTER",
    "load_experiment",
    "list_experiments",
]

#: curve columns an experiment may plot or make claims about (built-in registry; a
#: metric registered later is accepted too, see :func:`_metric_name`)
METRICS = curve_metric_names()
#: the direction of "better" per metric (built-in registry)
LOWER_IS_BETTER = {name: lower_is_better(name) for name in METRICS}


def _metric_name(value: Any) -> str:
    names = curve_metric_names()
    if value not in names:
        raise ValueError(f"unknown metric {value!r}; registered: {', '.join(names)}")
    return value


MetricName = Annotated[str, AfterValidator(_metric_name)]


def _looks_like_path(text: str) -> bool:
    return text.endswith((".yaml", ".yml")) or "/" in text or os.sep in text


def _resolve_path(text: str, base_dir: Path | None) -> str:
    """A relative YAML path made absolute against the experiment file's folder (if it exists there)."""
    if not _looks_like_path(text) or base_dir is None:
        return text
    p = Path(text)
    if not p.is_absolute() and configio.path_exists(base_dir / p):
        return str((base_dir / p).resolve())
    return text


#: the env options an experiment's ``env`` may set (the rest are the harness's own: it records
#: paths, keeps the observation a dict and the scenario as the experiment gives it)
ENV_OPTION_KEYS = ("contact", "contact_hover_s", "contact_penalty", "reward", "reward_weights", "budget_end",
                   "min_leg_m", "gp_dtype", "action_frame")
#: the ones a team's env (MultiSearchEnv) does not take
SINGLE_UAV_ENV_KEYS = ("reward_weights", "budget_end", "min_leg_m", "action_frame")


def scenario_refs(scen: Any, base_dir: Path | None) -> list | None:
    """A config's ``scenarios`` as a list of ref dicts: a string is one name, a name is
    ``{name}``, a relative YAML path is resolved against ``base_dir`` (the config file's
    folder); anything else is left for validation to reject. None when ``scen`` is not a
    string or a list."""
    if isinstance(scen, str):
        scen = [scen]
    if not isinstance(scen, (list, tuple)):
        return None
    out = []
    for s in scen:
        if isinstance(s, str):
            s = {"name": s}
        if isinstance(s, dict) and isinstance(s.get("name"), str):
            s = {**s, "name": _resolve_path(s["name"], base_dir)}
        out.append(s)
    return out


class ScenarioRef(StrictModel):
    """One scenario of an experiment: a name or YAML path, a label, overrides."""

    name: str = Field(min_length=1, description="scenario name (configs/scenarios) or YAML path")
    label: str | None = Field(None, description="name in results and tables (default: the name, or the file's stem)")
    overrides: dict[str, Any] = Field(default_factory=dict, description="merged onto the scenario (with_overrides)")

    @property
    def key(self) -> str:
        if self.label:
            return self.label
        return Path(self.name).stem if _looks_like_path(self.name) else self.name

    @model_validator(mode="after")
    def _key_is_a_safe_name(self) -> "ScenarioRef":
        problem = configio.name_problem(self.key)
        if problem:
            raise ValueError(f"the scenario's results name {self.key!r} {problem}; give it a label")
        return self


#: every claim kind: the ones that compare an agent with others (``than``) first
PAIRED_KINDS = ("better", "lower_std", "faster", "equivalent", "lower_band_std")
#: the kinds about one agent alone (no ``than``)
SINGLE_KINDS = ("equals", "below", "above", "decreasing", "increasing")
CLAIM_KINDS = PAIRED_KINDS + SINGLE_KINDS
#: the string forms of a claim's ``at``
AT_NAMES = ("final", "auc", "final_half", "max", "min", "mean")
#: the ``at`` forms that are windows of flight time (what ``lower_band_std`` averages over)
WINDOW_ATS = ("auc", "final_half")


def _a(kind: str) -> str:
    """``a 'better'`` / ``an 'equals'``."""
    return f"{'an' if kind[0] in 'aeiou' else 'a'} '{kind}'"


class Window(StrictModel):
    """``at: {window: [t0, t1]}``: the time average of the step curve over [t0, t1] s."""

    window: tuple[float, float]

    @property
    def t0(self) -> float:
        return float(self.window[0])

    @property
    def t1(self) -> float:
        return float(self.window[1])


def _parse_at(v: Any) -> Any:
    """A claim's ``at`` checked and normalised (one clean message instead of a union's three)."""
    if v is None or isinstance(v, Window):
        return v
    if isinstance(v, str):
        if v in AT_NAMES:
            return v
        raise ValueError(f"unknown 'at' {v!r}: one of {', '.join(AT_NAMES)}, a flight time in seconds "
                         "or {window: [t0, t1]}")
    if isinstance(v, bool):
        raise ValueError("must be a name, a flight time in seconds or {window: [t0, t1]}")
    if isinstance(v, (int, float)):
        v = float(v)
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"a flight time must be >= 0 (got {v:g})")
        return v
    if isinstance(v, dict):
        if set(v) != {"window"}:
            raise ValueError(f"a window is {{window: [t0, t1]}} (got keys {', '.join(map(str, v))})")
        w = v["window"]
        if (not isinstance(w, (list, tuple)) or len(w) != 2
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in w)):
            raise ValueError(f"window: must be two flight times [t0, t1] in seconds (got {w!r})")
        t0, t1 = float(w[0]), float(w[1])
        if not (math.isfinite(t0) and math.isfinite(t1)):
            raise ValueError(f"window: the times must be finite (got [{t0:g}, {t1:g}])")
        if t0 < 0:
            raise ValueError(f"window: t0 must be >= 0 (got [{t0:g}, {t1:g}])")
        if t0 >= t1:
            raise ValueError(f"window: t0 must be < t1 (got [{t0:g}, {t1:g}])")
        return Window(window=(t0, t1))
    raise ValueError(f"must be a name, a flight time in seconds or {{window: [t0, t1]}} (got {v!r})")


class Claim(StrictModel):
    """A thesis claim to test on the results (docs/claims.md has every kind with the thesis
    sentence it serves).

    A name is an agent (compared within each scenario, or only ``scenario``) or
    ``scenario/agent`` to compare across scenarios. Exactly one kind key is given; its value
    is the claim's subject A.

    Comparisons of A with each agent of ``than`` (``to`` is an alias of ``than``):

    - ``better: A, than: [B, C]`` — A's metric is better (lower for rse/trace/entropy/collisions,
      higher for targets_found/precision/recall/reward, or ``direction``) than each of B, C:
      one-sided Mann–Whitney U on the per-trial values.
    - ``lower_std: A, than: B`` — A's *per-trial values* (at ``at``) spread less than B's:
      one-sided Brown–Forsythe (Levene's test about the median). With ``at: auc`` that is the
      spread of the trials' time averages, which is **not** the thesis's "average standard
      deviation" (the across-seed std of the curves at each time, averaged over time): that
      is ``lower_band_std``.
    - ``lower_band_std: A, than: B`` — the thesis's average standard deviation: per agent the
      across-seed std (ddof 1) of the metric at each time of a common grid, averaged over the
      window ``at`` (omitted or ``auc``: the whole flight [0, budget]; ``final_half``; or
      ``{window: [t0, t1]}``; a single time, ``final``, ``max``, ``min`` or ``mean`` is an
      error). Statistic band_std(A) − band_std(B); a one-sided permutation test over seeds
      (``permutations`` relabellings drawn with ``numpy.random.default_rng(seed)``).
    - ``equivalent: A, than: B, margin: m`` — A and B are the same within ±m (the metric's
      units; required, > 0): two one-sided Welch t-tests (TOST), p the larger of the two.
    - ``faster: A, than: B, ratio: r`` — A's curve reaches B's final value in less than ``r`` ×
      B's flight time: per seed (A and B paired by seed) the ratio t_A / T_B, where t_A is the
      first flight time at which A's metric is at least as good as B's final value (infinite
      if never) and T_B is B's flight time; a one-sided Wilcoxon signed-rank test of the
      ratios against ``r``. ``at`` does not apply.

    Claims about A alone (no ``than``), checked on every trial, no p-value except the trend's:

    - ``equals: A, value: v`` (optional ``tolerance``) — every trial's value is v (within the
      tolerance; exactly when none is given).
    - ``below: A, threshold: x`` / ``above: A, threshold: x`` — every trial's value is strictly
      below / above x.
    - ``decreasing: A`` / ``increasing: A`` — in every trial the final value is lower / higher
      than the value at t = 0, with a one-sided Wilcoxon signed-rank test of final − initial
      (``at`` does not apply).

    ``at`` (default ``final``): ``final`` (the value at the end of the flight), ``auc`` (the time
    average of the step curve over [0, budget]), ``final_half`` (its time average over
    [budget/2, budget]), ``{window: [t0, t1]}`` (over [t0, t1] s), ``max`` / ``min`` (the curve's
    largest / smallest value over the flight), ``mean`` (the mean over the decisions' rows, e.g.
    per-decision planning time), or a flight time in seconds (the value then). A claim is
    supported when its test's p < ``alpha``; ``text`` holds the thesis's words.
    """

    better: str | None = None
    lower_std: str | None = None
    faster: str | None = None
    equivalent: str | None = None
    lower_band_std: str | None = None
    equals: str | None = None
    below: str | None = None
    above: str | None = None
    decreasing: str | None = None
    increasing: str | None = None
    ratio: float = Field(0.5, gt=0, le=1, description="(faster) the fraction of the other's flight time")
    than: tuple[str, ...] = Field((), description="the agents A is compared with (alias: to)")
    margin: float | None = Field(None, gt=0, description="(equivalent) the equivalence margin, in the metric's units")
    value: float | None = Field(None, description="(equals) the value every trial must have")
    tolerance: float | None = Field(None, ge=0, description="(equals) allowed |value - v| (default: exact)")
    threshold: float | None = Field(None, description="(below, above) the bound every trial must be strictly beyond")
    seed: int = Field(0, ge=0, description="(lower_band_std) seed of the permutation test's generator")
    permutations: int = Field(9999, ge=99, le=1_000_000, description="(lower_band_std) relabellings drawn")
    metric: MetricName | None = Field(None, description="default: the experiment's first metric")
    at: Literal["final", "auc", "final_half", "max", "min", "mean"] | float | Window | None = Field(
        None, description="where the per-trial value is taken; default: final (lower_band_std: the whole flight)")
    scenario: str | None = Field(None, description="a scenario label; default: every scenario")
    alpha: float = Field(0.05, gt=0, lt=1, description="significance level")
    direction: Literal["lower", "higher"] | None = Field(None, description="default: from the metric")
    text: str = Field("", description="the claim in the thesis's words")

    @model_validator(mode="before")
    @classmethod
    def _to_alias(cls, data: Any) -> Any:
        if isinstance(data, dict) and "to" in data:
            data = dict(data)
            if "than" in data:
                raise_errors([(("to",), "give 'than' or its alias 'to', not both", data["to"])])
            data["than"] = data.pop("to")
        return data

    @field_validator("than", mode="before")
    @classmethod
    def _listify(cls, v: Any) -> Any:
        return [v] if isinstance(v, str) else v

    @field_validator("at", mode="before")
    @classmethod
    def _at(cls, v: Any) -> Any:
        return _parse_at(v)

    @model_validator(mode="after")
    def _one_kind(self) -> "Claim":
        given = [k for k in CLAIM_KINDS if getattr(self, k) is not None]
        if len(given) != 1:
            raise_errors([((), "a claim needs exactly one of 'better', 'lower_std' or 'faster' (A against 'than'), "
                           "of 'equivalent' or 'lower_band_std' (also against 'than'), or of 'equals', 'below', "
                           "'above', 'decreasing' or 'increasing' (A alone)"
                           + (f" (got {', '.join(given)})" if given else ""), None)])
        kind = given[0]
        errors: list[tuple[tuple, str, Any]] = []
        if kind in PAIRED_KINDS and not self.than:
            errors.append((("than",), f"{_a(kind)} claim needs 'than' (the agents {self.subject!r} is compared with)",
                           None))
        if kind in SINGLE_KINDS and self.than:
            errors.append((("than",), f"{_a(kind)} claim is about {self.subject!r} alone: 'than' does not apply",
                           list(self.than)))
        only = {"margin": ("equivalent",), "value": ("equals",), "tolerance": ("equals",),
                "threshold": ("below", "above")}
        for name, kinds in only.items():
            if getattr(self, name) is not None and kind not in kinds:
                errors.append(((name,), f"applies to {' and '.join(repr(k) for k in kinds)} claims only "
                               f"(this is {_a(kind)} claim)", getattr(self, name)))
        if kind == "equivalent" and self.margin is None:
            errors.append((("margin",), "an 'equivalent' claim needs 'margin' (> 0, in the metric's units): "
                           "how far apart the means may be and still count as the same", None))
        if kind == "equals" and self.value is None:
            errors.append((("value",), "an 'equals' claim needs 'value'", None))
        if kind in ("below", "above") and self.threshold is None:
            errors.append((("threshold",), f"{_a(kind)} claim needs 'threshold'", None))
        if kind in ("decreasing", "increasing") and self.at is not None:
            errors.append((("at",), f"{_a(kind)} claim compares the final value with the value at t = 0: "
                           "'at' does not apply", self.at))
        if kind == "lower_band_std" and self.at is not None and not self.is_window(self.at):
            errors.append((("at",), "a 'lower_band_std' claim averages the band over a window: leave 'at' out "
                           "or give auc (the whole flight), final_half or {window: [t0, t1]}", self.at))
        raise_errors(errors)
        return self

    @staticmethod
    def is_window(at: Any) -> bool:
        """Whether ``at`` is a window of flight time (``auc``, ``final_half``, ``{window: ...}``)."""
        return isinstance(at, Window) or (isinstance(at, str) and at in WINDOW_ATS)

    @property
    def kind(self) -> str:
        """The claim's kind: one of :data:`CLAIM_KINDS`."""
        return next(k for k in CLAIM_KINDS if getattr(self, k) is not None)

    @property
    def subject(self) -> str:
        """A: the agent (or ``scenario/agent``) the claim is about."""
        return getattr(self, self.kind)

    @property
    def at_or_default(self) -> str | float | Window:
        """``at``, or its default for the kind: ``final`` (``auc``, the whole flight, for
        ``lower_band_std``)."""
        if self.at is not None:
            return self.at
        return "auc" if self.kind == "lower_band_std" else "final"


class QuickConfig(StrictModel):
    """What ``--quick`` changes."""

    trials: int | None = Field(None, ge=1, le=100_000)
    budget_s: float | None = Field(None, gt=0, le=86_400)
    seeds: tuple[Annotated[int, Field(ge=0)], ...] | None = None
    n_uavs: tuple[int, ...] | None = None


class ExperimentConfig(StrictModel):
    """Scenario(s) × agents × seeds, the metrics to plot and the claims to test."""

    kind: Literal["experiment"] = "experiment"
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$", description="names the results folder")
    description: str = ""
    thesis: str | None = Field(None, description="the thesis figure it reproduces")
    scenarios: tuple[ScenarioRef, ...] = Field(min_length=1)
    overrides: dict[str, Any] = Field(default_factory=dict, description="merged onto every scenario")
    agents: tuple[AgentConfig, ...] = Field(min_length=1)
    trials: int = Field(ge=1, le=100_000, description="trials per scenario and agent (default with seeds: as many "
                                                       "as they are; at most 100,000: every trial is planned up front)")
    seed: int = Field(0, ge=0, description="base seed: the seeds are seed, seed+1, ..., seed+trials-1")
    seeds: tuple[Annotated[int, Field(ge=0)], ...] | None = Field(
        None, description="explicit seeds, each >= 0 (numpy's seeding; trials, if given, must count them)")
    budget_s: float | None = Field(None, gt=0, le=86_400,
                                   description="flight-time budget of every scenario (at most a day, as flight.budget_s)")
    metrics: tuple[MetricName, ...] = Field(("rse",), min_length=1)
    claims: tuple[Claim, ...] = ()
    quick: QuickConfig | None = None
    trial_timeout_s: float | None = Field(None, gt=0, le=7 * 24 * 3600,
                                          description="wall time one trial may take [s] before it is killed and "
                                                      "recorded as timed out (None: no limit; --trial-timeout)")
    n_uavs: tuple[int, ...] = Field((1,), min_length=1, description="team sizes: every agent flies as a team of each")
    start_spacing_m: float = Field(3.0, gt=0, le=50, description="(teams) distance between the UAVs' starts [m]")
    time_axis: Literal["flight", "run"] = Field(
        "flight", description="flight: curves and budget count flight time; run: run time, the UAV hovering (camera "
                              "on) while it plans, as the released code logs its curves (machine-dependent)")
    audit: bool = Field(False, description="audit every leg for contacts and band exits independently of the env "
                                           "(ipp_gym.envs.audit.SafetyAudit) and record the counts in each trial's "
                                           "sidecar (single UAVs)")
    env: dict[str, Any] = Field(
        default_factory=dict,
        description="env options every trial's env takes (ipp_gym.envs.common.EnvOptions: contact, contact_hover_s, "
                    "contact_penalty, reward, reward_weights, budget_end, min_leg_m); default: the thesis's env")

    @model_validator(mode="before")
    @classmethod
    def _resolve_refs(cls, data: Any, info: ValidationInfo) -> Any:
        """Scenario strings → refs, agent names/paths → agent configs (errors at their index)."""
        if not isinstance(data, dict):
            return data
        base = (info.context or {}).get("base_dir")
        base = Path(base) if base is not None else None
        data = dict(data)
        errors: list[tuple[tuple, str, Any]] = []
        scen = scenario_refs(data.get("scenarios"), base)
        if scen is not None:
            data["scenarios"] = scen
        if data.get("trials") is None and isinstance(data.get("seeds"), (list, tuple)):
            data["trials"] = len(data["seeds"]) or None  # seeds alone say how many trials
        elif data.get("trials") is None and data.get("seeds") is None:
            errors.append((("trials",), "give trials (with seed) or seeds", None))
        ags = data.get("agents")
        if isinstance(ags, (list, tuple)):
            out = []
            for i, a in enumerate(ags):
                if isinstance(a, str) or (isinstance(a, dict) and "config" in a):
                    ref = a if isinstance(a, str) else a["config"]
                    if not isinstance(ref, str):
                        errors.append((("agents", i, "config"), "must be an agent config name, a YAML path or an "
                                       "agent type (entry point, built-in, 'package.module:Class')", ref))
                        continue
                    extra = {} if isinstance(a, str) else {k: v for k, v in a.items() if k != "config"}
                    bad = sorted(set(extra) - {"name", "params", "description"})
                    if bad:
                        errors.append((("agents", i, bad[0]), "unknown key (a {config: ...} entry takes name, params, description)", extra[bad[0]]))
                        continue
                    try:
                        cfg = resolve_agent_ref(_resolve_path(ref, base))
                    except ConfigError as exc:
                        loc = ("agents", i) if isinstance(a, str) else ("agents", i, "config")
                        errors.append((loc, "; ".join(exc.errors), ref))
                        continue
                    merged = cfg.model_dump()
                    merged.pop("kind", None)
                    if "name" in extra:
                        merged["name"] = extra["name"]
                    if "description" in extra:
                        merged["description"] = extra["description"]
                    if "params" in extra:
                        if not isinstance(extra["params"], dict):
                            errors.append((("agents", i, "params"), "must be a mapping", extra["params"]))
                            continue
                        merged["params"] = configio.deep_merge(merged["params"], extra["params"])
                    out.append(merged)
                else:
                    out.append(a)
            data["agents"] = out
        raise_errors(errors)
        return data

    @model_validator(mode="after")
    def _check(self) -> "ExperimentConfig":
        errors: list[tuple[tuple, str, Any]] = []
        if self.seeds is not None and len(self.seeds) != self.trials:
            errors.append((("seeds",), f"lists {len(self.seeds)} seeds for {self.trials} trials", list(self.seeds)))
        if self.seeds is not None and len(set(self.seeds)) != len(self.seeds):
            errors.append((("seeds",), "repeats a seed", list(self.seeds)))
        for i, n in enumerate(self.n_uavs):
            if int(n) < 1 or int(n) > 16:
                errors.append((("n_uavs", i), "a team has 1 to 16 UAVs", n))
            elif n in self.n_uavs[:i]:
                errors.append((("n_uavs", i), "repeats a team size", n))
        bad_env = sorted(set(self.env) - set(ENV_OPTION_KEYS))
        if bad_env:
            errors.append((("env", bad_env[0]), f"not an env option a trial takes (one of {list(ENV_OPTION_KEYS)})",
                           self.env[bad_env[0]]))
        else:
            try:
                EnvOptions(**self.env)
            except ValueError as exc:
                errors.append((("env",), str(exc), dict(self.env)))
            single = sorted(set(self.env) & set(SINGLE_UAV_ENV_KEYS))
            if single and any(int(n) != 1 for n in self.n_uavs):
                errors.append((("env", single[0]), "a team's env does not take this option (n_uavs: [1] only)",
                               self.env[single[0]]))
        if self.audit and any(int(n) != 1 for n in self.n_uavs):
            errors.append((("audit",), "the safety audit flies single UAVs only (n_uavs: [1])", self.audit))
        if self.time_axis == "run" and any(int(n) != 1 for n in self.n_uavs):
            errors.append((("time_axis",), "run time is supported for single UAVs only (n_uavs: [1])", self.time_axis))
        names = [a.name for a in self.agents]
        for i, n in enumerate(names):
            if n in names[:i]:
                errors.append((("agents", i, "name"), f"agent name {n!r} is used twice: give each variant its own name", n))
        labels = [s.key for s in self.scenarios]
        for i, lab in enumerate(labels):
            if lab in labels[:i]:
                errors.append((("scenarios", i, "label"), f"scenario {lab!r} appears twice: give each its own label", lab))
        for i, ref in enumerate(self.scenarios):
            try:
                base = load_scenario(ref.name)
            except ConfigError as exc:
                errors.append((("scenarios", i, "name"), "; ".join(exc.errors), ref.name))
                continue
            try:
                self._apply_overrides(i, base)
            except ConfigError as exc:
                errors.append((("scenarios", i, "overrides"), "; ".join(exc.errors), None))
        errors += self._agent_scenario_problems()
        for i, c in enumerate(self.claims):
            for field, ref in [(c.kind, c.subject)] + [("than", t) for t in c.than]:
                problem = self._ref_problem(ref)
                if problem:
                    errors.append((("claims", i, field), problem, ref))
            if c.scenario is not None and c.scenario not in labels:
                errors.append((("claims", i, "scenario"), f"unknown scenario {c.scenario!r} (known: {', '.join(labels)})", c.scenario))
        if not errors and self.quick is not None:
            # what --quick runs is checked now, not at run time (``quick: {n_uavs: [2, 2]}`` passed)
            try:
                self.quick_variant()
            except (ValidationError, ConfigError, ValueError) as exc:
                if isinstance(exc, ConfigError):
                    lines = list(exc.errors)
                elif isinstance(exc, ValidationError):
                    lines = [".".join(str(p) for p in e["loc"]) + (": " if e["loc"] else "") + e["msg"]
                             for e in exc.errors()]
                else:
                    lines = [str(exc)]
                for line in lines:
                    errors.append((("quick",), f"the quick variant is invalid: {line.strip()}", self.quick.model_dump()))
        raise_errors(errors)
        return self

    def _agent_scenario_problems(self) -> list[tuple[tuple, str, Any]]:
        """Agent by scenario: a parameter that cannot hold in a scenario (its class's
        optional ``check_scenario(params, scenario) -> [(param, problem)]``), naming both."""
        errors: list[tuple[tuple, str, Any]] = []
        scenarios = []
        for i, ref in enumerate(self.scenarios):
            try:
                scenarios.append((ref.key, self.scenario_config(i)))
            except ConfigError:
                continue  # reported as the scenario's own error
        for j, a in enumerate(self.agents):
            cls = resolve_agent_class(a.type)
            hook = getattr(cls, "check_scenario", None)
            model = getattr(cls, "Params", None)
            if not callable(hook):
                continue
            params = model(**a.params) if model is not None else dict(a.params)
            for key, cfg in scenarios:
                for param, problem in hook(params, cfg) or ():
                    errors.append((("agents", j, "params", param),
                                   f"agent {a.name!r} in scenario {key!r}: {problem}", a.params.get(param)))
        return errors

    def _ref_problem(self, ref: str, agents: list[str] | None = None) -> str | None:
        """What is wrong with a claim's agent reference (None: nothing), against ``agents``
        (default: this experiment's labels)."""
        agents = self.agent_labels() if agents is None else agents
        labels = [s.key for s in self.scenarios]
        if "/" in ref:
            scen, _, agent = ref.partition("/")
            if scen not in labels:
                return f"unknown scenario {scen!r} in {ref!r} (known: {', '.join(labels)})"
            ref = agent
        if ref not in agents:
            return f"unknown agent {ref!r} (the experiment's agents: {', '.join(agents)})"
        return None

    # ------------------------------------------------------------------ derived
    def teams(self) -> list[tuple[str, AgentConfig, int]]:
        """(label, agent, team size) of every agent and team size, in results order: the
        agent's name alone when the experiment flies single UAVs only, else ``<name>_x<N>``."""
        return _teams(self.agents, self.n_uavs)

    def agent_labels(self) -> list[str]:
        """The agents' names in results, tables and claims (see :meth:`teams`)."""
        return [label for label, _, _ in self.teams()]

    def scenario_config(self, i: int) -> ScenarioConfig:
        """Scenario ``i`` with the experiment's and its own overrides and the budget merged in."""
        return self._apply_overrides(i, load_scenario(self.scenarios[i].name))

    def _apply_overrides(self, i: int, cfg: ScenarioConfig) -> ScenarioConfig:
        ref = self.scenarios[i]
        over: dict[str, Any] = {}
        if self.overrides:
            over = configio.deep_merge(over, configio.expand_dotted(self.overrides))
        if self.budget_s is not None:
            over = configio.deep_merge(over, {"flight": {"budget_s": self.budget_s}})
        if ref.overrides:  # the most specific wins
            over = configio.deep_merge(over, configio.expand_dotted(ref.overrides))
        return configio.with_overrides(cfg, over) if over else cfg

    def trial_seeds(self) -> tuple[int, ...]:
        return self.seeds if self.seeds is not None else tuple(range(self.seed, self.seed + self.trials))

    def quick_variant(self) -> "ExperimentConfig":
        """The experiment with its ``quick`` block applied, named ``<name>_quick``."""
        data = self.model_dump()
        data.pop("kind", None)
        q = self.quick or QuickConfig()
        data["name"] = f"{self.name}_quick"
        data["quick"] = None
        if q.seeds is not None:
            data["seeds"], data["trials"] = list(q.seeds), len(q.seeds)
        elif q.trials is not None:
            data["trials"], data["seeds"] = q.trials, None
        if q.budget_s is not None:
            data["budget_s"] = q.budget_s
        if q.n_uavs is not None:
            data["n_uavs"] = list(q.n_uavs)
            # claims about team sizes the quick run does not fly drop out
            labels = [label for label, _, _ in _teams(self.agents, q.n_uavs)]
            data["claims"] = [c for c, cl in zip(data["claims"], self.claims)
                              if all(self._ref_problem(r, labels) is None for r in (cl.subject, *cl.than))]
        return ExperimentConfig.model_validate(data)

    def metric_for(self, claim: Claim) -> str:
        return claim.metric or self.metrics[0]


def _teams(agents, n_uavs) -> list[tuple[str, AgentConfig, int]]:
    """See :meth:`ExperimentConfig.teams`."""
    if tuple(n_uavs) == (1,):
        return [(a.name, a, 1) for a in agents]
    return [(f"{a.name}_x{n}", a, int(n)) for n in n_uavs for a in agents]


def list_experiments() -> list[str]:
    """Names of the shipped experiments (``kind: experiment``; the folder also holds other
    kinds, e.g. the ``calibration`` of Fig. 3.13, which :func:`load_experiment` refuses)."""
    return [name for name in configio.list_configs("experiment")
            if configio.declared_kind(configio.find_config("experiment", name)) == "experiment"]


def load_experiment(name_or_path: str | os.PathLike[str]) -> ExperimentConfig:
    """An experiment by name (``configs/experiments/<name>.yaml``) or path; raises ConfigError."""
    return configio.load_named("experiment", name_or_path)  # type: ignore[return-value]
