"""What produced an agent's results: its class, distribution, version and source hash.

The harness keys a trial on this (:mod:`ipp_gym.experiments.harness`): a trial whose
planner's source changed since it ran is re-run, not skipped. :func:`agent_provenance`
answers, for an agent spec (a built-in name, an entry point, ``"package.module:Class"``):

* ``class``: ``"module:QualName"`` of the class the spec resolves to;
* ``distribution``, ``version``: the installed distribution that provides the class's
  top-level package (``importlib.metadata.packages_distributions``), or None for code that
  no distribution provides (a module in the working directory, say);
* ``source``: ``"distribution"`` or ``"unpackaged"``, and ``source_sha256``: a SHA-256 over
  the ``.py`` files of the class's top-level package (every one, relative path and
  contents, so a change anywhere in the planner's package counts; an editable install's
  files are read where they are), or of the module file alone when it is a bare module;
  ``file``: that module file (unpackaged only).

ipp-gym's own agents are a distribution like any other: their source is ipp-gym's
(``ipp_gym`` and the folders the build maps under it). :func:`ipp_gym_provenance` is that
record for the library itself, which flies every trial.

The source hashes are read from disk at every call (~10 ms a package), so a long-lived process
(a notebook that edits its planner between sweeps) keys each sweep on the code as it is then.
Only the distribution lookup (``packages_distributions``, ~0.4 s) is cached per process;
:func:`clear_cache` forgets it (a distribution installed or removed since).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.metadata as md
import importlib.util
import inspect
import os
import sys
from pathlib import Path
from typing import Any

from ipp_gym.agents.registry import resolve_agent_class

__all__ = ["agent_provenance", "class_provenance", "ipp_gym_provenance", "source_record", "source_digest",
           "clear_cache"]

#: the subpackages the ipp-gym build maps under ipp_gym from other folders (pyproject.toml)
_IPP_GYM_MAPPED = ("ipp_gym.agents", "ipp_gym.baselines", "ipp_gym.experiments")


def _package_dirs(top: str) -> list[Path]:
    """The folders holding ``top``'s sources (for ipp_gym also the mapped ones)."""
    names = [top] + (list(_IPP_GYM_MAPPED) if top == "ipp_gym" else [])
    dirs: list[Path] = []
    for name in names:
        spec = importlib.util.find_spec(name)
        for loc in (spec.submodule_search_locations or []) if spec else []:
            p = Path(loc).resolve()
            if p.is_dir() and not any(p == d or d in p.parents for d in dirs):
                dirs.append(p)
    return dirs


def _hash_files(files: list[tuple[str, Path]]) -> str:
    h = hashlib.sha256()
    for rel, path in sorted(files):
        h.update(rel.encode() + b"\0")
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def source_digest(top: str, module_file: str | None = None) -> str | None:
    """The ``source_sha256`` of a top-level package (every ``.py`` file of it, for ipp_gym its
    mapped folders too) or, when ``top`` is a bare module, of ``module_file``; read from disk
    now (not cached, and without the distribution lookup that :func:`source_record` does)."""
    dirs = _package_dirs(top)
    if dirs:  # a package: every .py file of it
        files = [(f"{i}/{p.relative_to(d).as_posix()}", p) for i, d in enumerate(dirs)
                 for p in d.rglob("*.py") if "__pycache__" not in p.parts]
        return _hash_files(files)
    path = Path(module_file) if module_file else None  # a bare module: its file
    return hashlib.sha256(path.read_bytes()).hexdigest() if path and path.is_file() else None


@functools.lru_cache(maxsize=None)
def _distributions() -> dict[str, list[str]]:
    return md.packages_distributions()


@functools.lru_cache(maxsize=None)
def _distribution(top: str) -> tuple[str | None, str | None]:
    """(distribution, version) that provides the top-level package ``top``, or (None, None)."""
    dists = _distributions().get(top) or []
    dist = sorted(set(dists))[0] if dists else None
    if dist is None:
        return None, None
    try:
        return dist, md.version(dist)
    except md.PackageNotFoundError:  # pragma: no cover - listed but gone
        return None, None


def _top_record(top: str, module_file: str | None) -> dict[str, Any]:
    """The source record of a top-level package (or of a bare module's file); its hash read now."""
    dist, version = _distribution(top)
    dirs = _package_dirs(top)
    digest = source_digest(top, module_file)
    where = str(dirs[0]) if dirs else module_file
    record = {"distribution": dist, "version": version, "source": "distribution" if dist else "unpackaged",
              "source_sha256": digest}
    if not dist:
        record["file"] = where
    return record


def source_record(module_name: str) -> dict[str, Any]:
    """The record (see the module docstring, without ``class``) of an imported module."""
    mod = sys.modules.get(module_name) or importlib.import_module(module_name)
    top = module_name.partition(".")[0]
    try:
        file = inspect.getsourcefile(mod)
    except TypeError:  # a built-in or a module without a file
        file = None
    return dict(_top_record(top, os.path.realpath(file) if file else None))


def agent_provenance(spec: str) -> dict[str, Any]:
    """The record of the class agent ``spec`` resolves to (raises AgentSpecError)."""
    return class_provenance(resolve_agent_class(spec))


def class_provenance(cls) -> dict[str, Any]:
    """The record (see the module docstring) of an agent class."""
    module = getattr(cls, "__module__", None) or "__main__"
    record = {"class": f"{module}:{getattr(cls, '__qualname__', getattr(cls, '__name__', '?'))}"}
    if module == "__main__":  # a class defined in a script: no stable source to key on
        record.update(distribution=None, version=None, source="unpackaged", source_sha256=None, file=None)
        return record
    record.update(source_record(module))
    return record


def ipp_gym_provenance() -> dict[str, Any]:
    """The record of ipp-gym itself (its version and the hash of its sources)."""
    import ipp_gym

    record = source_record("ipp_gym")
    record["version"] = record.get("version") or getattr(ipp_gym, "__version__", None)
    return record


def clear_cache() -> None:
    """Forget the cached distribution lookup (the source hashes are never cached)."""
    _distributions.cache_clear()
    _distribution.cache_clear()
