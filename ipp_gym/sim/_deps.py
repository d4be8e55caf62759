"""The optional dependencies of ``ipp_gym.sim``, imported on first use.

Nothing outside ``ipp_gym.sim`` imports pybullet or OpenCV, and nothing inside imports them
at module load, so ``import ipp_gym.sim`` (and building a scenario with a camera sensor)
works without the ``sim`` extra; the first render or ray test then says what is missing.
"""

from __future__ import annotations

from types import ModuleType

_HINT = "install the simulation extra: pip install 'ipp-gym[sim]' (pybullet and opencv-python-headless)"


def pybullet() -> ModuleType:
    try:
        import pybullet as p
    except ImportError as exc:  # pragma: no cover - CI installs the extra
        raise ImportError(f"ipp_gym.sim needs pybullet: {_HINT}") from exc
    return p


def cv2() -> ModuleType:
    try:
        import cv2 as cv
    except ImportError as exc:  # pragma: no cover - CI installs the extra
        raise ImportError(f"ipp_gym.sim needs OpenCV (cv2): {_HINT}") from exc
    return cv
