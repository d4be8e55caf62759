"""One BLAS/OpenMP thread per worker process: what the harness and training set for their workers.

Worker processes read these variables when numpy (and torch) load, so they must be in the
environment *before* the workers start; :func:`single_threaded_workers` puts them there for
the duration of a ``with`` block and restores the parent's environment after.
"""

from __future__ import annotations

import contextlib
import os
from typing import Iterator

__all__ = ["THREAD_ENV", "single_threaded_workers"]

#: environment of every worker: one BLAS/OpenMP thread (set before numpy loads there)
THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                               "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")}


@contextlib.contextmanager
def single_threaded_workers() -> Iterator[None]:
    """:data:`THREAD_ENV` in ``os.environ`` while worker processes start (they inherit it),
    the parent's values restored after."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update(THREAD_ENV)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
