"""Modules in the working directory, importable from the command line as ``python -m``
has them — without letting a source checkout shadow the installed ipp-gym.

A console script's ``sys.path[0]`` is its ``bin`` folder, so ``ipp-gym run`` would not find
``best_of_n.py`` beside the experiment YAML. :func:`use_working_directory` (called by
``ipp-gym``'s ``main``) puts the working directory first on ``sys.path`` and exports it on
``PYTHONPATH`` for worker processes, as ``python -m`` does.

One exception: a working directory that holds an ``ipp_gym/`` folder which is *not* the
installed package (a source checkout of ipp-gym, with ipp-gym installed from a wheel or an
editable install elsewhere). On ``sys.path`` that folder would replace the installed
package — whose ``ipp_gym.experiments``, ``ipp_gym.agents`` … the build maps from other
folders — in this process or in a spawned worker. Then the working directory is served by a
finder at the end of ``sys.meta_path`` that imports top-level modules from it except
``ipp_gym``, and ``IPP_GYM_WORKDIR`` names it so that workers install the same finder
(:func:`install_from_env`, called by the harness's ``run_trial``).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import os
import sys
from pathlib import Path

__all__ = ["ENV_VAR", "WorkdirFinder", "install_from_env", "use_working_directory"]

#: names the working directory for worker processes when it is served by :class:`WorkdirFinder`
ENV_VAR = "IPP_GYM_WORKDIR"


class WorkdirFinder(importlib.abc.MetaPathFinder):
    """Top-level modules and packages from one folder, never ``ipp_gym``; consulted after
    every other finder, so nothing installed is shadowed."""

    def __init__(self, folder: str) -> None:
        self.folder = str(folder)

    def find_spec(self, fullname, path=None, target=None):
        if path is not None or fullname.partition(".")[0] == "ipp_gym":
            return None  # submodules are found through their package's __path__
        return importlib.machinery.PathFinder.find_spec(fullname, [self.folder])


def _install_finder(folder: str) -> None:
    if not any(isinstance(f, WorkdirFinder) and f.folder == folder for f in sys.meta_path):
        sys.meta_path.append(WorkdirFinder(folder))


def _shadows_ipp_gym(folder: Path) -> bool:
    import ipp_gym

    here = folder / "ipp_gym"
    return here.is_dir() and here.resolve() != Path(ipp_gym.__file__).resolve().parent


def use_working_directory(cwd: str | None = None) -> None:
    """Make the working directory's modules importable here and in worker processes."""
    cwd = cwd or os.getcwd()
    if cwd in sys.path or "" in sys.path:
        return
    if _shadows_ipp_gym(Path(cwd)):
        _install_finder(cwd)
        os.environ[ENV_VAR] = cwd
        return
    sys.path.insert(0, cwd)
    parts = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if cwd not in parts:
        os.environ["PYTHONPATH"] = os.pathsep.join([cwd] + parts)


def install_from_env() -> None:
    """In a worker: serve the folder :func:`use_working_directory` named, if it did."""
    folder = os.environ.get(ENV_VAR)
    if folder:
        _install_finder(folder)
