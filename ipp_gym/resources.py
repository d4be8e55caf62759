"""Where the shipped configs and models are: package data, found with ``importlib.resources``.

The repository keeps them in the top-level ``configs/`` and ``models/`` folders; the build maps
them to the packages ``ipp_gym.configs`` and ``ipp_gym.models``, so the same lookup works in
a checkout (editable install) and in an installed wheel. ``$IPP_GYM_CONFIGS`` points the
config lookup at another folder (with the same ``scenarios/``, ``agents/``, ``experiments/``
layout). Packages are read from the file system (ipp-gym is not zip-safe): the functions
return real paths.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path

__all__ = ["configs_root", "models_root", "shipped_model"]


def _package_dir(package: str) -> Path:
    return Path(str(files(package)))


def configs_root() -> Path:
    """The configs folder: ``$IPP_GYM_CONFIGS``, else the package data ``ipp_gym.configs``."""
    env = os.environ.get("IPP_GYM_CONFIGS")
    return Path(env) if env else _package_dir("ipp_gym.configs")


def models_root() -> Path:
    """The folder of the shipped policies (package data ``ipp_gym.models``)."""
    return _package_dir("ipp_gym.models")


def shipped_model(path: str | os.PathLike[str]) -> Path | None:
    """``models/<file>`` (as the shipped agent configs name a checkpoint) as the package-data
    file, or None when ``path`` does not name one."""
    p = Path(path)
    if p.is_absolute() or len(p.parts) < 2 or p.parts[0] != "models":
        return None
    out = models_root().joinpath(*p.parts[1:])
    return out if out.exists() else None
