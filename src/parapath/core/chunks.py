"""Chunked, threaded execution of element-wise kernels over many states.

Robot kernels work on joint-first arrays of shape (n, M); :func:`run_chunked` splits M into
cache-sized chunks and runs them on a small thread pool (numpy releases the GIL in large
element-wise operations). The results do not depend on the chunking.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

__all__ = ["CHUNK", "from_leg_first", "run_chunked", "to_leg_first"]

#: States per chunk (about 64 KB per array row: fits the L2 cache).
CHUNK = 8192

_POOL: ThreadPoolExecutor | None = None


def _threads() -> int:
    env = os.environ.get("PARAPATH_THREADS")
    if env is not None and env.strip().isdigit() and int(env) > 0:
        return int(env)
    return max(1, min(2, os.cpu_count() or 1))


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=_threads(), thread_name_prefix="parapath")
    return _POOL


def run_chunked(
    fn: Callable[..., dict[str, np.ndarray]], *arrays: np.ndarray, chunk: int = CHUNK
) -> dict[str, np.ndarray]:
    """Apply ``fn`` to (3, M) arrays in chunks along M and join the results on the last axis.

    Every output of ``fn`` must have M as its last axis. With errors ignored: invalid
    configurations propagate as NaN and are reported through ``valid`` by the callers.
    """
    m = arrays[0].shape[-1]

    def call(sl: slice) -> dict[str, np.ndarray]:
        with np.errstate(all="ignore"):
            return fn(*(x[..., sl] for x in arrays))

    if m <= chunk:
        return call(slice(None))
    slices = [slice(i, min(i + chunk, m)) for i in range(0, m, chunk)]
    parts = list(_pool().map(call, slices)) if _threads() > 1 else [call(s) for s in slices]
    return {k: np.concatenate([p[k] for p in parts], axis=-1) for k in parts[0]}


def to_leg_first(x: np.ndarray) -> np.ndarray:
    """(..., 3) -> contiguous (3, M)."""
    return np.ascontiguousarray(np.reshape(x, (-1, 3)).T)


def from_leg_first(x: np.ndarray, batch: tuple[int, ...]) -> np.ndarray:
    """(3, M) -> (..., 3), or (3, 3, M) -> (..., 3, 3)."""
    if x.ndim == 2:
        return x.T.reshape(*batch, 3)
    return np.moveaxis(x, -1, 0).reshape(*batch, *x.shape[:-1])
