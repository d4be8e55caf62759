"""Optional simulation: pybullet scenes and a rendering camera with OpenCV detection.

Thesis 3.4.1, 4.1 and 6.5.4 (Figs. 6.16–6.17). Needs the ``sim`` extra
(``pip install 'ipp-gym[sim]'``: pybullet, opencv-python-headless); the package imports
without it and says what is missing at the first render or ray test. Nothing outside this
package imports pybullet or OpenCV.

* :mod:`ipp_gym.sim.scene` — :class:`Scene`: a world in a pybullet DIRECT client (opaque
  obstacles as bodies, the ground textured from the ground truth), TinyRenderer images,
  chunked ray tests (:func:`ray_test`) and ray-test line of sight.
* :mod:`ipp_gym.sim.camera` — :class:`CameraSensor`: a :class:`~ipp_gym.sensors.Sensor`
  that renders, detects (HSV thresholding for green blobs, marker colour + morphology for
  people), projects pixels to cells and applies the pixel consensus of 4.1.

A scenario chooses it with ``sensor.type: camera`` (see ``configs/scenarios/*_camera.yaml``).
"""

from __future__ import annotations

import importlib

__all__ = ["CameraSensor", "Detector", "Frame", "PinholeCamera", "Scene", "ground_texture", "ray_test",
           "MAX_RAYS_PER_BATCH"]

_WHERE = {
    "CameraSensor": "camera", "Detector": "camera", "Frame": "camera", "PinholeCamera": "camera",
    "Scene": "scene", "ground_texture": "scene", "ray_test": "scene", "MAX_RAYS_PER_BATCH": "scene",
}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"ipp_gym.sim.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'ipp_gym.sim' has no attribute {name!r}")
