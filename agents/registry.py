"""Agents by name: the built-in table, third-party entry points, and import paths.

``make_agent(spec, **params)`` finds the class for ``spec``:

1. a built-in name from :data:`AGENT_TYPES` (``ipp``, ``coverage``, ``random``, ...);
2. an entry point in the group ``ipp_gym.agents`` that a researcher's own package declares
   (``[project.entry-points."ipp_gym.agents"] myplanner = "mypkg.planner:MyPlanner"``);
3. an import path ``"package.module:ClassName"``.

If the class has a nested pydantic model ``Params``, the parameters are validated with it
(unknown keys and bad values rejected, each error naming ``params.<field>``) and the class
is built with the validated model itself, ``YourClass(Params(**params))``; otherwise they
are passed as keyword arguments, ``YourClass(**params)``.
"""

from __future__ import annotations

import inspect

import importlib
from importlib.metadata import entry_points
from typing import Any

__all__ = ["AGENT_TYPES", "ENTRY_POINT_GROUP", "make_agent", "resolve_agent_class", "entry_point_names", "AgentSpecError"]

ENTRY_POINT_GROUP = "ipp_gym.agents"

#: built-in agents, by name -> "module:Class" (imported on first use)
AGENT_TYPES: dict[str, str] = {
    "ipp": "ipp_gym.agents.ipp:IPPPlanner",
    "lookahead": "ipp_gym.agents.lookahead:LookaheadPlanner",
    "greedy": "ipp_gym.baselines.greedy:GreedyNBV",
    "coverage": "ipp_gym.baselines.coverage:CoveragePlanner",
    "random": "ipp_gym.baselines.random_sampling:RandomSampling",
    "ppo": "ipp_gym.agents.rl:PPOAgent",
    "sac": "ipp_gym.agents.rl:SACAgent",
    "a2c": "ipp_gym.agents.rl:A2CAgent",
    "td3": "ipp_gym.agents.rl:TD3Agent",
    "ppo_team": "ipp_gym.agents.rl_team:TeamPPOAgent",
}


class AgentSpecError(ValueError):
    """An agent name, path or parameter set that cannot be used (the message says why)."""


def _load(path: str):
    module, _, attr = path.partition(":")
    if not module or not attr:
        raise AgentSpecError(f"agent import path {path!r} must look like 'package.module:ClassName'")
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise AgentSpecError(f"cannot import module {module!r} for agent {path!r}: {exc}") from exc
    try:
        return getattr(mod, attr)
    except AttributeError as exc:
        raise AgentSpecError(f"module {module!r} has no attribute {attr!r} (agent {path!r})") from exc


def entry_point_names() -> list[str]:
    """The agent names installed packages declare in the ``ipp_gym.agents`` group."""
    return sorted(ep.name for ep in entry_points(group=ENTRY_POINT_GROUP))


def resolve_agent_class(spec: str):
    """The class an agent spec names (see the module docstring), checked to be an agent
    class before anything of it is called: a class with ``reset`` and ``act`` methods.
    Any other callable (``subprocess:call``, a function, a class without the interface) is
    refused here, at ``validate``, instead of being called with the config's params."""
    if spec in AGENT_TYPES:
        return _check_agent_class(spec, _load(AGENT_TYPES[spec]))
    if ":" in spec:
        return _check_agent_class(spec, _load(spec))
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == spec:
            try:
                cls = ep.load()
            except Exception as exc:  # a broken plugin is a clear error, not a deep traceback
                raise AgentSpecError(f"entry point {spec!r} ({ep.value}) failed to load: {exc}") from exc
            return _check_agent_class(spec, cls)
    known = sorted(AGENT_TYPES) + entry_point_names()
    raise AgentSpecError(f"unknown agent {spec!r}; known: {', '.join(known)} (or 'package.module:ClassName')")


def _names_a_config(spec: str) -> bool:
    """Whether ``spec`` is an agent config rather than a type: not a built-in, an import path
    or an entry point, and a YAML path or a shipped agent config's name."""
    if spec in AGENT_TYPES or ":" in spec or spec in entry_point_names():
        return False
    if spec.endswith((".yaml", ".yml")):
        return True
    from ipp_gym import configio

    return spec in configio.list_configs("agent")


def _check_agent_class(spec: str, cls: Any):
    """``cls`` if it is a class with callable ``reset`` and ``act`` (the Agent protocol's
    methods; ``name`` may be set per instance), else AgentSpecError naming what is missing."""
    if not inspect.isclass(cls):
        raise AgentSpecError(f"agent {spec!r} names a {type(cls).__name__}, not a class: an agent type is a class "
                             "with reset(context, seed) and act(observation, context)")
    missing = [m for m in ("reset", "act") if not callable(getattr(cls, m, None))]
    if missing:
        raise AgentSpecError(f"agent {spec!r} ({cls.__module__}.{cls.__qualname__}) has no {' or '.join(missing)}: "
                             "an agent type is a class with reset(context, seed) and act(observation, context)")
    return cls


def make_agent(spec: str, name: str | None = None, **params: Any):
    """Build the agent ``spec`` with ``params``; ``name`` overrides its display name.

    ``spec`` is a built-in type, an entry point, an import path ``module:Class`` — or an
    agent config (a shipped config's name such as ``coverage_20m``, or a YAML path), whose
    params ``params`` override (docs/adding_a_planner.md lists every form)."""
    if isinstance(spec, str) and _names_a_config(spec):
        from ipp_gym import configio

        cfg = configio.load_named("agent", spec)  # the agent config kind (registered by entry point)
        return make_agent(cfg.type, name=name or cfg.name, **{**cfg.params, **params})
    cls = resolve_agent_class(spec)
    model = getattr(cls, "Params", None)
    if model is not None:
        from pydantic import ValidationError

        try:
            validated = model(**params)
        except ValidationError as exc:
            msgs = []
            for err in exc.errors():
                loc = ".".join(str(p) for p in err["loc"])
                msgs.append(f"params.{loc}: {err['msg']}")
            raise AgentSpecError(f"agent {spec!r}: " + "; ".join(msgs)) from None
        agent = cls(validated)
    else:
        try:
            agent = cls(**params)
        except TypeError as exc:
            raise AgentSpecError(f"agent {spec!r} does not take these parameters: {exc}") from exc
    if name:
        agent.name = name
    for attr in ("name", "reset", "act"):
        if not hasattr(agent, attr):
            raise AgentSpecError(f"agent {spec!r} has no {attr!r}: an agent needs name, reset(context, seed) and act(observation, context)")
    return agent
