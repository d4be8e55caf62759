"""Config machinery for every kind of config: strict models, YAML loading, errors with
their field paths, names or paths, overrides (public: agents, experiments and third-party
packages build their own config kinds on it).

Errors never escape as tracebacks from :func:`validate_file`; they come back as strings
of the form ``flight.budget_s: must be > 0 (got -5)`` (a dotted path from the field's
location, list indices included, then a short message). :func:`load_config`,
:func:`load_named` and :func:`with_overrides` raise :class:`ConfigError` carrying the same
strings in ``.errors``.

Config kinds: a file's top-level ``kind`` (or its folder's name: ``scenarios/``, ``agents/``,
``experiments/``) picks the pydantic model that validates it. The kinds are entry points of
the group :data:`CONFIG_KIND_GROUP` (ipp-gym declares ``scenario``, ``agent`` and
``experiment`` in its pyproject.toml; another package declares its own the same way), or
registered in-process with :func:`register_config_kind`. Named configs live under
:func:`~ipp_gym.resources.configs_root` (the package data, or ``$IPP_GYM_CONFIGS``).
"""

from __future__ import annotations

import difflib
import os
import typing
from collections.abc import Mapping
from importlib.metadata import entry_points
from pathlib import Path
from functools import lru_cache
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, ValidationInfo, field_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from ipp_gym.resources import configs_root

__all__ = [
    "FovAngle",
    "NonNegativeFloat",
    "PositiveFloat",
    "PositiveVec2",
    "PositiveVec3",
    "Probability",
    "check",
    "CONFIG_KINDS",
    "CONFIG_KIND_GROUP",
    "FOLDER_KINDS",
    "KIND_FOLDERS",
    "ConfigError",
    "StrictModel",
    "config_kinds",
    "configs_root",
    "declared_kind",
    "deep_merge",
    "dump_yaml",
    "expand_dotted",
    "find_config",
    "names_kind",
    "path_exists",
    "fmt",
    "format_validation_error",
    "list_configs",
    "load_config",
    "load_named",
    "raise_errors",
    "register_config_kind",
    "resolve_config_name",
    "validate_file",
    "with_overrides",
]


#: Constrained value types: each range rule written once, used by the config fields and by
#: the runtime constructors (through :func:`check`) alike.
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
PositiveVec2 = tuple[PositiveFloat, PositiveFloat]
PositiveVec3 = tuple[PositiveFloat, PositiveFloat, PositiveFloat]
FovAngle = Annotated[float, Field(gt=0, lt=180)]


def _positive3(v: tuple) -> bool:
    return len(v) == 3 and all(type(x) is float and x > 0 for x in v)


#: the rules :func:`check` reads without pydantic when the value is already a float (tuple)
#: that meets them; gt/ge comparisons are False for NaN, so NaN still gets pydantic's error
_FAST_CHECKS = {PositiveFloat: lambda v: type(v) is float and v > 0,
                NonNegativeFloat: lambda v: type(v) is float and v >= 0,
                PositiveVec3: lambda v: type(v) is tuple and _positive3(v)}


@lru_cache(maxsize=None)
def _adapter(tp: Any) -> TypeAdapter:
    return TypeAdapter(tp)


def check(value: Any, tp: Any, what: str) -> Any:
    """``value`` validated against the constrained type ``tp`` (the one a config field of
    the same parameter uses); a ValueError naming ``what`` and the rule when it breaks it.

    A plain ``float`` already within a positive/non-negative rule (and a tuple of three
    floats within :data:`PositiveVec3`) is returned as is, without pydantic: what it would
    return for them (obstacles and worlds check these on every reset, issue 29); every other
    value goes through pydantic, its errors included."""
    fast = _FAST_CHECKS.get(tp) if type(value) is float or type(value) is tuple else None
    if fast is not None and fast(value):
        return value
    try:
        return _adapter(tp).validate_python(value)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        raise ValueError(f"{what}: {err['msg'][:1].lower() + err['msg'][1:]} (got {value!r})") from None


class ConfigError(ValueError):
    """A config could not be loaded or is invalid.

    ``errors`` is one string per problem (a single string is one problem).

    Attributes:
        errors: one string per problem, ``dotted.path: message``.
        path: the file concerned, if any.
    """

    def __init__(self, errors: list[str] | str, path: str | os.PathLike[str] | None = None):
        self.errors = [errors] if isinstance(errors, str) else list(errors)
        self.path = None if path is None else str(path)
        where = f" {self.path}" if self.path else ""
        lines = "\n".join(f"  {e}" for e in self.errors)
        super().__init__(f"invalid config{where} ({len(self.errors)} error"
                         f"{'s' if len(self.errors) != 1 else ''}):\n{lines}")


class StrictModel(BaseModel):
    """Base of every config model (scenario, agent, experiment, and third-party kinds):
    unknown keys are errors, instances are immutable, NaN and inf are rejected, and a number
    is a number: a boolean or a string where a number (or a vector of numbers) belongs is an
    error (pydantic would read ``budget_s: true`` as 1 s and ``"30"`` as 30)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _numbers_are_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        field = cls.model_fields.get(info.field_name) if info.field_name else None
        if field is None:
            return value
        kind = _numeric_kind(field.annotation)
        if kind == "number" and isinstance(value, (bool, str)):
            raise PydanticCustomError("strict_number", "must be a number, not a boolean or a string", {})
        if kind == "vector" and isinstance(value, (list, tuple)) and any(isinstance(v, (bool, str)) for v in value):
            raise PydanticCustomError("strict_number", "must be numbers, not booleans or strings", {})
        return value


def _numeric_kind(tp: Any) -> str | None:
    """``"number"`` for an int/float annotation (through Annotated and Optional), ``"vector"``
    for a tuple or list of them, else None."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _numeric_kind(typing.get_args(tp)[0])
    if tp in (int, float):
        return "number"
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        kinds = {_numeric_kind(a) for a in typing.get_args(tp) if a is not type(None)}
        return kinds.pop() if len(kinds) == 1 else None
    if origin in (tuple, list):
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if args and all(_numeric_kind(a) == "number" for a in args):
            return "vector"
    return None



#: the longest name that becomes a results path component (an agent's name, a scenario label)
MAX_NAME_LENGTH = 64
_NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-")


def name_problem(text: str) -> str | None:
    """Why ``text`` cannot name a results folder, or None: names become path components
    (``results/<experiment>/<scenario>/<agent>/``), so they are safe slugs — letters, digits,
    ``_ . -``, not starting with ``.`` or ``-``, no ``..``, at most :data:`MAX_NAME_LENGTH`
    characters (a 300-character name made ``run`` fail with ``OSError``; ``../../x``
    wrote outside ``--results``)."""
    if not isinstance(text, str) or not text:
        return "must be a non-empty string"
    if len(text) > MAX_NAME_LENGTH:
        return f"must be at most {MAX_NAME_LENGTH} characters (it names a results folder), got {len(text)}"
    bad = sorted(set(text) - _NAME_CHARS)
    if bad:
        return (f"may hold only letters, digits, '_', '.' and '-' (it names a results folder), "
                f"got {''.join(bad)!r}")
    if text[0] in ".-" or ".." in text:
        return "may not start with '.' or '-' or contain '..' (it names a results folder)"
    return None


def path_exists(path: str | os.PathLike[str], file: bool = False) -> bool:
    """Whether ``path`` exists (is a file, with ``file``); False, not an exception, for a
    name no file system could hold (too long, a NUL byte): a config names things, and a
    5,000-character name is a problem to report, not an OSError."""
    try:
        p = Path(path)
        return p.is_file() if file else p.exists()
    except (OSError, ValueError):
        return False


def raise_errors(errors: list[tuple[tuple[str | int, ...], str, Any]]) -> None:
    """Raise a ValidationError carrying several (loc, message, input) problems.

    Raised from inside a model validator, pydantic prefixes each loc with the model's own
    location, so nested models report full dotted paths.
    """
    if errors:
        raise ValidationError.from_exception_data(
            "config",
            [
                InitErrorDetails(
                    type=PydanticCustomError("config", "{message}", {"message": msg}),
                    loc=loc,
                    input=inp,
                )
                for loc, msg, inp in errors
            ],
        )



def fmt(x: Any) -> str:
    """A short human rendering of a number or vector."""
    if isinstance(x, (tuple, list, np.ndarray)):
        return "(" + ", ".join(fmt(v) for v in x) + ")"
    if isinstance(x, (float, np.floating)):
        return f"{float(x):.6g}"
    return str(x)


#: Config kinds registered in this process (:func:`register_config_kind`). ipp-gym's own
#: kinds (scenario, agent, experiment) are entry points of the group :data:`CONFIG_KIND_GROUP`
#: in its pyproject.toml (a third-party package declares its kinds the same way);
#: :func:`config_kinds` merges both. Nothing registers by import.
CONFIG_KINDS: dict[str, type[BaseModel]] = {}
CONFIG_KIND_GROUP = "ipp_gym.config_kinds"
#: The kind a file has when it names none, from its parent folder's name.
FOLDER_KINDS: dict[str, str] = {"scenarios": "scenario", "agents": "agent",
                                "experiments": "experiment"}
#: The folder under :func:`configs_root` that holds the named configs of each kind.
KIND_FOLDERS: dict[str, str] = {kind: folder for folder, kind in FOLDER_KINDS.items()}


def register_config_kind(kind: str, model: type[BaseModel]) -> None:
    """Make ``kind: <kind>`` files load as ``model`` in this process (entry points of the
    group :data:`CONFIG_KIND_GROUP` do the same for an installed package)."""
    if not (isinstance(model, type) and issubclass(model, BaseModel)):
        raise TypeError(f"config kind {kind!r}: {model!r} is not a pydantic model class")
    CONFIG_KINDS[kind] = model


def config_kinds() -> dict[str, type[BaseModel]]:
    """Every known config kind: the registered ones and the entry points' (loaded on use)."""
    kinds = dict(CONFIG_KINDS)
    for ep in entry_points(group=CONFIG_KIND_GROUP):
        if ep.name not in kinds:
            kinds[ep.name] = ep.load()
    return kinds


# --------------------------------------------------------------------------- errors


def _annotation_models(tp: Any) -> list[type[BaseModel]]:
    """The model classes inside a type annotation (through Optional, Union, tuples, ...); a
    base class stands for its subclasses too (a registry of models behind one base)."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        out, todo = [tp], list(tp.__subclasses__())
        while todo:
            sub = todo.pop()
            out.append(sub)
            todo.extend(sub.__subclasses__())
        return out
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(tp):
        out.extend(_annotation_models(arg))
    return out


def _is_tag(part: Any, models: list[type[BaseModel]]) -> bool:
    """Whether ``part`` is a discriminated union's tag (the ``type`` literal of a member)."""
    return isinstance(part, str) and any(
        part in typing.get_args(m.model_fields["type"].annotation)
        for m in models if "type" in m.model_fields and part not in m.model_fields)


def _walk(model: type[BaseModel], loc: tuple[str | int, ...]) -> tuple[tuple[str | int, ...], list[type[BaseModel]]]:
    """``loc`` without pydantic's union-branch tags and validator names
    (``obstacles.1.box.size_m`` -> ``obstacles.1.size_m``), and the model(s) it ends at."""
    models: list[type[BaseModel]] = [model]
    out: list[str | int] = []
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out.append(part)
            continue
        after_index = i > 0 and isinstance(loc[i - 1], int)
        if after_index and (str(part).startswith("function-") or _is_tag(part, models)):
            tagged = [m for m in models if "type" in m.model_fields
                      and part in typing.get_args(m.model_fields["type"].annotation)]
            models = tagged or models
            continue
        nxt: list[type[BaseModel]] = []
        for m in models:
            if part in m.model_fields:
                nxt.extend(_annotation_models(m.model_fields[part].annotation))
        models = nxt
        out.append(part)
    return tuple(out), models


def _known_keys(model: type[BaseModel], loc: tuple[str | int, ...]) -> list[str]:
    """Field names of the model(s) found by walking ``loc`` from ``model``."""
    _, models = _walk(model, loc)
    return sorted({name for m in models for name in m.model_fields})


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value) if isinstance(value, str) else fmt(value) if isinstance(
        value, (int, float, tuple)) else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_validation_error(exc: ValidationError, model: type[BaseModel]) -> list[str]:
    """One ``dotted.path: message`` string per pydantic error."""
    lines = []
    errors = exc.errors(include_url=False)
    # a list whose bad items fail their own validation is then "too short" as well (pydantic
    # drops failed items before the length check): only the items' errors are the news
    parents = {tuple(e["loc"])[:k] for e in errors for k in range(len(e["loc"]))}
    errors = [e for e in errors if not (e["type"] == "too_short" and tuple(e["loc"]) in parents)]
    for err in errors:
        raw_loc = tuple(err["loc"])
        loc, _ = _walk(model, raw_loc)
        path = ".".join(str(p) for p in loc) or "<top level>"
        typ, ctx, inp = err["type"], err.get("ctx") or {}, err.get("input")
        got = f" (got {_short(inp)})"
        if typ == "config":
            msg = ctx.get("message", err["msg"])
        elif typ in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
                  "less_than_equal": "<="}[typ]
            bound = next(iter(ctx.values()))
            msg = f"must be {op} {fmt(bound)}{got}"
        elif typ == "extra_forbidden":
            known = _known_keys(model, raw_loc[:-1])
            close = difflib.get_close_matches(str(raw_loc[-1]), known, n=1, cutoff=0.5)
            msg = "unknown key" + (f" (did you mean {close[0]!r}?)" if close else
                                   f" (known: {', '.join(known)})" if known else "")
        elif typ == "missing":
            msg = "required field is missing"
        elif typ == "literal_error":
            msg = f"must be one of {ctx.get('expected')}{got}"
        elif typ == "union_tag_invalid":
            msg = (f"unknown {ctx.get('discriminator', 'type')} {ctx.get('tag')!r}; "
                   f"expected one of {ctx.get('expected_tags')}")
        elif typ == "union_tag_not_found":
            msg = f"missing {ctx.get('discriminator', 'type')!s} key (box, sphere or cylinder)"
        elif typ in ("model_type", "model_attributes_type", "dict_type"):
            msg = f"must be a mapping (got {type(inp).__name__})"
        elif typ in ("value_error", "assertion_error"):
            msg = err["msg"].split(", ", 1)[-1]
        elif typ in ("too_long", "too_short"):
            n = ctx.get("max_length") if typ == "too_long" else ctx.get("min_length")
            msg = f"must have {'at most' if typ == 'too_long' else 'at least'} {n} items{got}"
        elif typ in ("finite_number",):
            msg = f"must be a finite number{got}"
        else:
            m = err["msg"]
            msg = (m[:1].lower() + m[1:]) + got
        lines.append(f"{path}: {msg}")
    return lines


# --------------------------------------------------------------------------- loading


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe loader that rejects duplicate keys instead of keeping the last one."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode,
                       deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping", node.start_mark,
                f"found duplicate key {key!r}", key_node.start_mark)
        seen[key] = True
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


#: the most values a config's YAML may expand to, aliases followed: shipped configs hold a few
#: hundred; a 395-byte alias bomb ("billion laughs") expands to billions and took 71 s and
#: 3.5 GB to validate before this bound (issue 27)
MAX_YAML_VALUES = 100_000


class _YamlTooLarge(ValueError):
    pass


def _load_bounded(text: str) -> Any:
    """``text`` as YAML (duplicate keys refused), after checking on the composed node graph,
    without expanding it, that its aliases expand to at most :data:`MAX_YAML_VALUES` values."""
    loader = _UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        sizes: dict[int, int] = {}

        def size(n) -> int:  # values under n with aliases followed, memoised per node (no expansion)
            key = id(n)
            if key not in sizes:
                sizes[key] = 0  # a cycle counts once
                if isinstance(n, yaml.SequenceNode):
                    total = 1 + sum(size(c) for c in n.value)
                elif isinstance(n, yaml.MappingNode):
                    total = 1 + sum(size(k) + size(v) for k, v in n.value)
                else:
                    total = 1
                sizes[key] = total
            return sizes[key]

        n_values = size(node)
        if n_values > MAX_YAML_VALUES:
            raise _YamlTooLarge(f"the YAML expands to {n_values:,} values with its aliases followed, more than "
                                f"{MAX_YAML_VALUES:,}: a config holds a few hundred (an alias bomb?)")
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _read_yaml(path: Path) -> tuple[Any, list[str]]:
    if not path_exists(path):
        return None, [f"file not found: {str(path)[:300]}"]
    if not path_exists(path, file=True):
        return None, [f"not a file: {path}"]
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        return None, [f"cannot read {path}: {exc}"]
    try:
        data = _load_bounded(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        return None, [f"YAML parse error{where}: {problem}"]
    except _YamlTooLarge as exc:
        return None, [str(exc)]
    except RecursionError:
        return None, ["the YAML is nested too deeply (a config is a few levels of mappings and lists)"]
    if data is None:
        return None, ["the file is empty: expected a mapping at the top level"]
    if not isinstance(data, dict):
        return None, [f"the top level must be a mapping (got {type(data).__name__})"]
    return data, []


def _validate_mapping(data: dict, path: Path,
                      expected_kind: str | None) -> tuple[BaseModel | None, list[str]]:
    data = dict(data)
    kind = data.pop("kind", None)
    if kind is None:
        kind = FOLDER_KINDS.get(path.parent.name) or expected_kind
        if kind is None:
            return None, [
                "cannot tell the config kind: add a top-level 'kind' key "
                f"({', '.join(sorted(config_kinds()))}) or put the file in a folder named "
                f"{', '.join(sorted(FOLDER_KINDS))}"
            ]
    if not isinstance(kind, str):
        return None, [f"kind: must be a string (got {_short(kind)})"]
    if expected_kind is not None and kind != expected_kind:
        return None, [f"kind: expected a {expected_kind} config (got {kind!r})"]
    kinds = config_kinds()
    model = kinds.get(kind)
    if model is None:
        return None, [f"kind: unknown config kind {kind!r} (known: "
                      f"{', '.join(sorted(kinds))})"]
    try:
        cfg = model.model_validate(data, context={"base_dir": path.parent.resolve()})
    except ValidationError as exc:
        return None, format_validation_error(exc, model)
    return cfg, []


def names_kind(folder_kind: str, name_or_path: str | os.PathLike[str], kind: str) -> bool:
    """Whether ``name_or_path`` (a config name looked up in ``folder_kind``'s folder, or a
    YAML path) declares ``kind`` (:func:`declared_kind`), without validating it: what picks
    the loader for a name in a folder that holds several kinds."""
    try:
        path = find_config(folder_kind, name_or_path)
    except ConfigError:
        return False
    return declared_kind(path) == kind


def declared_kind(path: str | os.PathLike[str]) -> str | None:
    """The kind a config file declares without validating it: its top-level ``kind`` key,
    else its folder's kind (:data:`FOLDER_KINDS`); None when the file cannot be read as a
    mapping or names no kind. What picks the loader when one folder holds several kinds
    (``configs/experiments/`` holds ``experiment`` and ``calibration`` files)."""
    p = Path(path)
    data, errors = _read_yaml(p)
    if errors:
        return None
    kind = data.get("kind")
    if kind is None:
        return FOLDER_KINDS.get(p.parent.name)
    return kind if isinstance(kind, str) else None


def resolve_config_name(name_or_path: str | os.PathLike[str]) -> Path:
    """A config file from a path, or from a bare name of a shipped config of any kind
    (scenario, agent, experiment: ``people_one_side``, ``ppo``, ``fig6_11``). A path that
    does not exist, or a name no kind has, comes back as the path it names (the caller
    reports it missing); a name two kinds share is a ConfigError naming both."""
    p = Path(name_or_path)
    if path_exists(p) or _looks_like_path(name_or_path):
        return p
    hits = []
    for kind in KIND_FOLDERS:
        try:
            hits.append(find_config(kind, name_or_path))
        except ConfigError:
            pass
    if len(hits) > 1:
        raise ConfigError([f"{str(name_or_path)!r} names several configs: "
                           f"{', '.join(str(h) for h in hits)}; give the path"])
    return hits[0] if hits else p


def validate_file(path: str | os.PathLike[str]) -> list[str]:
    """Check one config file (or a shipped config by name, see :func:`resolve_config_name`);
    return its problems (empty list = valid). Never raises."""
    try:
        p = resolve_config_name(path)
    except ConfigError as exc:
        return list(exc.errors)
    try:
        data, errors = _read_yaml(p)
        if errors:
            return errors
        _, errors = _validate_mapping(data, p, None)
        return errors
    except Exception as exc:  # pragma: no cover - a bug here must still not traceback
        return [f"unexpected error while validating: {type(exc).__name__}: {exc}"]


def load_config(path: str | os.PathLike[str], kind: str | None = None) -> BaseModel:
    """Load and validate a config file of any registered kind; raise ConfigError."""
    p = Path(path)
    data, errors = _read_yaml(p)
    cfg = None
    if not errors:
        cfg, errors = _validate_mapping(data, p, kind)
    if errors:
        raise ConfigError(errors, p)
    assert cfg is not None
    return cfg


def _looks_like_path(name_or_path: str | os.PathLike[str]) -> bool:
    text = str(name_or_path)
    return (isinstance(name_or_path, os.PathLike) or text.endswith((".yaml", ".yml"))
            or os.sep in text or "/" in text)


def list_configs(kind: str) -> list[str]:
    """Names of the shipped (or ``$IPP_GYM_CONFIGS``) configs of ``kind``."""
    folder = configs_root() / KIND_FOLDERS[kind]
    if not folder.is_dir():
        return []
    return sorted(p.stem for p in folder.iterdir() if p.suffix in (".yaml", ".yml"))


def find_config(kind: str, name_or_path: str | os.PathLike[str]) -> Path:
    """The file of a config: a path as given, or a name looked up in
    ``configs_root()/<kind folder>``; ConfigError listing the names when there is none."""
    if _looks_like_path(name_or_path):
        return Path(name_or_path)
    text = str(name_or_path)
    folder = configs_root() / KIND_FOLDERS[kind]
    for ext in (".yaml", ".yml"):
        if path_exists(folder / f"{text}{ext}", file=True):
            return folder / f"{text}{ext}"
    names = list_configs(kind)
    label = {"agent": "agent config"}.get(kind, kind)
    raise ConfigError([f"unknown {label} {text!r}; available: "
                       f"{', '.join(names) if names else '(none in ' + str(folder) + ')'}"])


def load_named(kind: str, name_or_path: str | os.PathLike[str]) -> BaseModel:
    """Load and validate a config of ``kind`` by name or path (see :func:`find_config`)."""
    return load_config(find_config(kind, name_or_path), kind=kind)


def expand_dotted(d: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in d.items():
        if isinstance(value, Mapping):
            value = expand_dotted(value)
        if isinstance(key, str) and "." in key:
            head, rest = key.split(".", 1)
            value, key = {rest: value}, head
            value = expand_dotted(value)
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def deep_merge(base: Any, over: Any) -> Any:
    if isinstance(base, Mapping) and isinstance(over, Mapping):
        merged = dict(base)
        for k, v in over.items():
            merged[k] = deep_merge(base[k], v) if k in base else v
        return merged
    return over


def with_overrides(cfg: BaseModel, overrides: Mapping[str, Any]) -> BaseModel:
    """A copy of ``cfg`` with ``overrides`` deep-merged in, re-validated.

    Nested mappings merge; lists and scalars replace. Keys may also be dotted
    (``{"flight.budget_s": 250}``). Relative paths (a scenario's ``truth_file``) resolve
    against the current directory. Raises ConfigError naming each bad field.
    """
    if not isinstance(overrides, Mapping):
        raise ConfigError([f"overrides must be a mapping (got {type(overrides).__name__})"])
    model = type(cfg)
    merged = deep_merge(cfg.model_dump(), expand_dotted(overrides))
    try:
        return model.model_validate(merged, context={"base_dir": Path.cwd()})
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, model)) from None


def dump_yaml(cfg: BaseModel) -> str:
    """The config as YAML (with its ``kind``) that loads back to an equal config."""
    kind = next((k for k, m in config_kinds().items() if isinstance(cfg, m)), None)
    data = cfg.model_dump(mode="json")
    if kind is not None:
        data = {"kind": kind, **data}
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)

