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
    trials: 25
    seed: 0                               # seeds are seed, seed+1, ... (or list them: seeds)
    budget_s: 150                         # flight.budget_s of every scenario (a scenario's own overrides win)
    metrics: [rse]
    claims:
      - {better: ipp, than: [coverage_10m, random], metric: rse, at: final}
      - {lower_std: ipp, than: random, metric: rse, at: auc}
    quick: {trials: 4, budget_s: 150}     # `ipp-gym run fig6_11 --quick`

Teams: ``n_uavs: [1, 2, 4]`` flies every agent as a team of each size (the multi-UAV env,
:class:`ipp_gym.agents.team.TeamAgent`: one agent per UAV with sequential allocation; a team of one
is the single-UAV env itself). The results and the claims then name each agent per team
size, ``<agent>_x<N>`` (``ipp_x4``); with the default ``n_uavs: [1]`` the names stay as they
are. ``faster: ipp_x4, than: ipp_x1, ratio: 0.5`` claims that A reaches B's final value of
the metric in less than ``ratio`` of B's flight time.

The quick variant is the same file run with ``--quick``: :meth:`ExperimentConfig.quick_variant`
applies the block and names the result ``<name>_quick`` (its own results folder).

Validating resolves every scenario (with the overrides and budget merged and re-validated)
and every agent (its ``type`` and ``params``), so a typo anywhere fails with the field's
path, e.g. ``agents.1.params.altitude_m: ...`` or ``scenarios.0.overrides: flight.budget_s:
must be > 0``. Relative paths resolve against the experiment file's folder. The kind is declared as
the entry point ``experiment`` of the group ``ipp_gym.config_kinds`` (pyproject.toml).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, ValidationInfo, field_validator, model_validator

from ipp_gym.agents.config import AgentConfig, load_agent_config
from ipp_gym import configio
from ipp_gym.config import ScenarioConfig, load_scenario
from ipp_gym.configio import ConfigError, StrictModel, raise_errors
from ipp_gym.metrics import curve_metric_names, lower_is_better

__all__ = [
    "ExperimentConfig",
    "ScenarioRef",
    "Claim",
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
    if not p.is_absolute() and (base_dir / p).exists():
        return str((base_dir / p).resolve())
    return text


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


class Claim(StrictModel):
    """A thesis claim to test on the results.

    ``better: A, than: [B, C]`` — A's metric is better (lower for rse/trace/entropy/collisions,
    higher for targets_found/precision/recall/reward) than each of B, C: one-sided
    Mann–Whitney U. ``lower_std: A, than: B`` — A's metric spreads less than B's: one-sided
    Brown–Forsythe (Levene's test about the median). ``at``: ``final`` (the value at the end of
    the flight), ``auc`` (the time average of the curve over the budget), or a flight time in
    seconds. A name is an agent (compared within each scenario, or only ``scenario``) or
    ``scenario/agent`` to compare across scenarios. ``faster: A, than: B, ratio: r`` — A's
    curve reaches B's final value in less than ``r`` × B's flight time: per seed (A and B
    paired by seed) the ratio t_A / T_B, where t_A is the first flight time at which A's
    metric is at least as good as B's final value (infinite if never) and T_B is B's flight
    time; a one-sided Wilcoxon signed-rank test of the ratios against ``r``. ``at`` does not
    apply.
    """

    better: str | None = None
    lower_std: str | None = None
    faster: str | None = None
    ratio: float = Field(0.5, gt=0, le=1, description="(faster) the fraction of the other's flight time")
    than: tuple[str, ...] = Field(min_length=1)
    metric: MetricName | None = Field(None, description="default: the experiment's first metric")
    at: Literal["final", "auc"] | float = "final"
    scenario: str | None = Field(None, description="a scenario label; default: every scenario")
    alpha: float = Field(0.05, gt=0, lt=1, description="significance level")
    direction: Literal["lower", "higher"] | None = Field(None, description="default: from the metric")
    text: str = Field("", description="the claim in the thesis's words")

    @field_validator("than", mode="before")
    @classmethod
    def _listify(cls, v: Any) -> Any:
        return [v] if isinstance(v, str) else v

    @field_validator("at")
    @classmethod
    def _at(cls, v: Any) -> Any:
        if isinstance(v, float) and v < 0:
            raise ValueError(f"a flight time must be >= 0 (got {v:g})")
        return v

    @model_validator(mode="after")
    def _one_kind(self) -> "Claim":
        given = [k for k in ("better", "lower_std", "faster") if getattr(self, k) is not None]
        if len(given) != 1:
            raise_errors([((), "a claim needs exactly one of 'better', 'lower_std' or 'faster'"
                     + (f" (got {', '.join(given)})" if given else ""), None)])
        return self

    @property
    def kind(self) -> str:
        return "better" if self.better is not None else "lower_std" if self.lower_std is not None else "faster"

    @property
    def subject(self) -> str:
        return getattr(self, self.kind)


class QuickConfig(StrictModel):
    """What ``--quick`` changes."""

    trials: int | None = Field(None, ge=1)
    budget_s: float | None = Field(None, gt=0)
    seeds: tuple[int, ...] | None = None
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
    trials: int = Field(ge=1, description="trials per scenario and agent")
    seed: int = Field(0, ge=0, description="base seed: the seeds are seed, seed+1, ..., seed+trials-1")
    seeds: tuple[int, ...] | None = Field(None, description="explicit seeds (as many as trials)")
    budget_s: float | None = Field(None, gt=0, description="flight-time budget of every scenario")
    metrics: tuple[MetricName, ...] = Field(("rse",), min_length=1)
    claims: tuple[Claim, ...] = ()
    quick: QuickConfig | None = None
    n_uavs: tuple[int, ...] = Field((1,), min_length=1, description="team sizes: every agent flies as a team of each")
    start_spacing_m: float = Field(3.0, gt=0, le=50, description="(teams) distance between the UAVs' starts [m]")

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
        scen = data.get("scenarios")
        if isinstance(scen, str):
            scen = [scen]
        if isinstance(scen, (list, tuple)):
            out = []
            for s in scen:
                if isinstance(s, str):
                    s = {"name": s}
                if isinstance(s, dict) and isinstance(s.get("name"), str):
                    s = {**s, "name": _resolve_path(s["name"], base)}
                out.append(s)
            data["scenarios"] = out
        ags = data.get("agents")
        if isinstance(ags, (list, tuple)):
            out = []
            for i, a in enumerate(ags):
                if isinstance(a, str) or (isinstance(a, dict) and "config" in a):
                    ref = a if isinstance(a, str) else a["config"]
                    if not isinstance(ref, str):
                        errors.append((("agents", i, "config"), "must be an agent config name or YAML path", ref))
                        continue
                    extra = {} if isinstance(a, str) else {k: v for k, v in a.items() if k != "config"}
                    bad = sorted(set(extra) - {"name", "params", "description"})
                    if bad:
                        errors.append((("agents", i, bad[0]), "unknown key (a {config: ...} entry takes name, params, description)", extra[bad[0]]))
                        continue
                    try:
                        cfg = load_agent_config(_resolve_path(ref, base))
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
        for i, c in enumerate(self.claims):
            for field, ref in [(c.kind, c.subject)] + [("than", t) for t in c.than]:
                problem = self._ref_problem(ref)
                if problem:
                    errors.append((("claims", i, field), problem, ref))
            if c.scenario is not None and c.scenario not in labels:
                errors.append((("claims", i, "scenario"), f"unknown scenario {c.scenario!r} (known: {', '.join(labels)})", c.scenario))
        raise_errors(errors)
        return self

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
    """Names of the shipped experiments."""
    return configio.list_configs("experiment")


def load_experiment(name_or_path: str | os.PathLike[str]) -> ExperimentConfig:
    """An experiment by name (``configs/experiments/<name>.yaml``) or path; raises ConfigError."""
    return configio.load_named("experiment", name_or_path)  # type: ignore[return-value]
