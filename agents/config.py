"""Agent configs: ``configs/agents/*.yaml`` (``kind: agent``).

```yaml
kind: agent
name: ipp_ucb            # display name in results and tables
type: ipp                # a built-in name, an entry point of group ipp_gym.agents, or "pkg.module:Class"
params: {optimizer: cmaes, max_evals: 15}
```

Validating a config resolves ``type`` and checks ``params`` against the agent class's
``Params`` model, so a typo in a parameter fails with ``params.<field>`` in the message.
The kind is declared as the entry point ``agent`` of the group ``ipp_gym.config_kinds``
(pyproject.toml), so ``ipp_gym.config`` finds it without importing this module first.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ipp_gym import configio
from ipp_gym.agents.registry import (AGENT_TYPES, ENTRY_POINT_GROUP, AgentSpecError, entry_point_names, make_agent,
                                     resolve_agent_class)

__all__ = ["AgentConfig", "load_agent_config", "list_agent_configs", "agent_from_config", "resolve_agent_ref"]


class AgentConfig(BaseModel):
    """One agent with its settings."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["agent"] = "agent"
    name: str = Field(min_length=1, description="display name in results and tables")
    type: str = Field(min_length=1, description="built-in name, entry point, or 'package.module:Class'")
    description: str = ""
    params: dict[str, Any] = Field(default_factory=dict, description="the agent class's parameters")

    @model_validator(mode="after")
    def _check_params(self) -> "AgentConfig":
        """Every problem at once: the name, the type, the params (a file's whole list, not its first)."""
        errors: list = []
        problem = configio.name_problem(self.name)
        if problem:
            errors.append((("name",), problem, self.name))
        try:
            cls = resolve_agent_class(self.type)
        except AgentSpecError as exc:
            errors.append((("type",), str(exc), self.type))
            cls = None
        model = getattr(cls, "Params", None) if cls is not None else None
        if model is not None:
            try:
                model(**self.params)
            except ValidationError as exc:
                errors += [(("params", *err["loc"]), err["msg"], err.get("input")) for err in exc.errors()]
            except ValueError as exc:
                errors.append((("params",), str(exc), None))
        if errors:
            configio.raise_errors(errors)
        return self

    def __hash__(self) -> int:  # params is a dict; hash its repr so configs can key caches
        return hash((self.name, self.type, repr(sorted(self.params.items()))))


def list_agent_configs() -> list[str]:
    """Names of the shipped agent configs."""
    return configio.list_configs("agent")


def load_agent_config(name_or_path: str | os.PathLike[str]) -> AgentConfig:
    """An agent config by name (``configs/agents/<name>.yaml``) or path; raises ConfigError."""
    return configio.load_named("agent", name_or_path)  # type: ignore[return-value]


def agent_from_config(cfg: AgentConfig):
    return make_agent(cfg.type, name=cfg.name, **cfg.params)


def resolve_agent_ref(ref: str) -> AgentConfig:
    """An agent named the way an experiment's ``agents:`` list names one, in this order:

    1. an agent config file: a shipped name (``configs/agents/<ref>.yaml``) or a YAML path;
    2. an agent type: a built-in (``ipp``, ``ppo_team``, ...), an entry point of the group
       ``ipp_gym.agents`` (a package's bare name, ``varfrontier``) or an import path
       ``"package.module:Class"`` (a module in the working directory included), with its
       default parameters and the name ``ref`` (for an import path: the class's name).

    Raises ConfigError naming every form when ``ref`` is none of them, or saying why a
    planner that exists could not be imported.
    """
    text = str(ref)
    if configio._looks_like_path(text):
        return load_agent_config(text)
    try:
        path = configio.find_config("agent", text)
    except configio.ConfigError as not_a_config:
        try:
            resolve_agent_class(text)
        except AgentSpecError as exc:
            if ":" in text or text in AGENT_TYPES or text in entry_point_names():
                raise configio.ConfigError([str(exc)]) from None  # it exists but does not import
            configs = ", ".join(list_agent_configs()) or "(none)"
            eps = ", ".join(entry_point_names()) or "(none installed)"
            raise configio.ConfigError([
                f"unknown agent {text!r}: it is not an agent config (shipped: {configs}; or a YAML path), "
                f"a built-in type ({', '.join(sorted(AGENT_TYPES))}), an entry point of the group "
                f"{ENTRY_POINT_GROUP!r} ({eps}) or an import path 'package.module:Class'; "
                "a mapping {name: ..., type: ..., params: ...} also works"]) from not_a_config
        name = text.rsplit(":", 1)[1].rsplit(".", 1)[-1] if ":" in text else text
        return AgentConfig(name=name, type=text)
    return configio.load_config(path, kind="agent")  # type: ignore[return-value]
