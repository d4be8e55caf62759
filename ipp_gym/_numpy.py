"""numpy's own ufuncs for the env step's hot paths, without numpy's Python wrappers.

``numpy.clip(a, lo, hi)`` goes through three Python frames before it reaches the ``clip``
ufunc (about 2.5 µs of the 3.6 a small call costs here) and runs a dozen times in every
env step. :func:`clip` is that ufunc itself: the same loop, the same bits.
"""

from __future__ import annotations

import numpy as np

try:  # numpy >= 2
    from numpy._core.umath import clip
except ImportError:  # pragma: no cover - numpy 1.x keeps it here; else numpy's wrapper
    try:
        from numpy.core.umath import clip
    except ImportError:
        clip = np.clip

__all__ = ["clip"]
