"""The jit decorator of the compiled kernels, its fallbacks and the folder of its cache.

:func:`jit` is ``numba.njit(cache=True, ...)`` with the options every kernel function shares.
numba keeps the compiled code in a folder named by a hash of every kernel source
(:func:`kernel_cache_dir`); a cache entry that cannot be read (a truncated or garbled
``.nbi`` / ``.nbc`` file) is reported once, with the folder it came from, and the code is
compiled again into a fresh folder (:class:`_GuardedCache`), so the run goes on.
Without numba (not installed, or no wheel for the Python version) :func:`jit` returns the
plain Python function and :func:`numba_available` is False.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

_nb: Any
try:  # numba is a dependency, but a missing wheel must not break parapath
    import numba as _nb
except ImportError:  # pragma: no cover - exercised by a subprocess test
    _nb = None

__all__ = [
    "KERNEL_SOURCES",
    "KernelCacheWarning",
    "jit",
    "kernel_cache_dir",
    "kernel_digest",
    "numba_available",
    "prange",
    "to_fixed_tuple",
]

_HERE = Path(__file__).resolve().parent
#: The files whose jitted functions make up the kernels (this package and the robots'
#: state functions): their hash names the cache folder.
KERNEL_SOURCES: tuple[Path, ...] = (
    *sorted(_HERE.glob("*.py")),
    *sorted(_HERE.parent.glob("robots/*/_compiled*.py")),
)


def kernel_digest() -> str:
    """SHA-256 (hex) of every kernel source (KERNEL_SOURCES), in order."""
    digest = hashlib.sha256()
    for path in KERNEL_SOURCES:
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _own_cache_dir() -> Path | None:
    """``$XDG_CACHE_HOME/parapath/numba-<hash of KERNEL_SOURCES>``, created, or None when
    it cannot be written."""
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = root / "parapath" / f"numba-{kernel_digest()[:16]}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return None
    return folder


def kernel_cache_dir() -> Path | None:
    """The numba cache folder of this version of the kernels, or None (numba's own).

    numba checks a cached function against the modification stamp of its own file only,
    but the robots' drivers compile this package's blocks into their own cache entries: an
    edit of a block alone would leave them loading the old machine code. So, unless the
    user sets ``NUMBA_CACHE_DIR``, the cache lives in a folder named by a hash of every
    kernel source, ``$XDG_CACHE_HOME/parapath/numba-<hash>`` (default ``~/.cache``): a
    changed source gets a fresh folder. None when that folder cannot be written (numba then
    uses ``__pycache__`` beside the sources, or compiles in every process).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    return _own_cache_dir()


def numba_available() -> bool:
    """numba imported (the compiled path is possible)."""
    return _nb is not None


if _nb is not None:
    _cache = kernel_cache_dir()
    if _cache is not None:  # read by numba when a function is decorated (cache=True)
        _nb.config.CACHE_DIR = str(_cache)


def _cache_root() -> str:
    """The folder numba caches in now ("" for numba's own ``__pycache__``)."""
    return str(_nb.config.CACHE_DIR or "") if _nb is not None else ""


def _fresh_cache(bad: str) -> str:
    """A usable cache folder in place of ``bad`` (whose entries cannot be read), made
    numba's folder; returns a sentence saying where the code goes now.

    parapath's own folder is moved aside (``<name>.corrupt-<time>``, for the user to look
    at or delete) and made again empty, so that the next run loads cleanly; a folder of the
    user's (``NUMBA_CACHE_DIR``, numba's ``__pycache__``) is left as it is and the code goes
    to parapath's own folder. A temporary folder of this process when neither works.
    """
    own = _own_cache_dir()
    fresh: Path | None = None
    moved = ""
    if own is not None and bad == str(own):
        aside = own.with_name(f"{own.name}.corrupt-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}")
        try:
            own.rename(aside)
            fresh = _own_cache_dir()
            moved = f"moved it to {aside} (delete it when you like); "
        except OSError:
            fresh = None
    elif own is not None:
        fresh = own
    if fresh is None:
        fresh = Path(tempfile.mkdtemp(prefix="parapath-numba-"))
    _nb.config.CACHE_DIR = str(fresh)
    return f"{moved}compiling again into a fresh {fresh}"


class KernelCacheWarning(UserWarning):
    """A numba cache folder could not be read (the code is compiled again elsewhere).

    A UserWarning, not a RuntimeWarning: the command line hides numpy's RuntimeWarnings.
    """


class _GuardedCache:
    """numba's per-function cache, but an entry that cannot be read is a cache miss.

    numba unpickles the index (``.nbi``) and data (``.nbc``) files of a function when it
    is first called; a truncated or garbled file raised there (``UnpicklingError``,
    ``EOFError``, ...) on every run. Here the first such failure warns once, naming the
    folder and the error, moves numba to a fresh folder (:func:`_fresh_cache`) and
    compiles; every guarded function follows numba to the new folder.
    """

    #: Bumped at every move to a fresh folder (the folder's name may stay the same).
    generation = 0

    def __init__(self, py_func: Callable[..., Any]) -> None:
        from numba.core.caching import FunctionCache

        self._make = lambda: FunctionCache(py_func)
        self._generation = _GuardedCache.generation
        self._inner = self._make()

    def _follow(self) -> None:
        if self._generation != _GuardedCache.generation:
            self._generation = _GuardedCache.generation
            self._inner = self._make()

    def _failed(self, exc: Exception) -> None:
        if self._generation == _GuardedCache.generation:  # the first to find it: move
            bad = _cache_root()
            where = _fresh_cache(bad)
            _GuardedCache.generation += 1
            folder = bad or "__pycache__ beside the kernel sources"
            # One line (no source line under it), also from the command line.
            warnings.warn_explicit(
                f"the numba cache in {folder} cannot be read ({type(exc).__name__}: "
                f"{exc}); {where} (this run pays the compile time once)",
                KernelCacheWarning,
                filename="parapath",
                lineno=0,
                module="parapath.kernels",
            )
        self._follow()

    def holds(self, sig: Any, target_context: Any) -> bool:
        """Whether the cache's index lists ``sig`` (nothing is loaded or compiled).

        True also when that cannot be told (the index API is numba's own), so that a caller
        skips work worth doing only on a cold cache (:meth:`.driver.Drivers.compile_shared`).
        """
        self._follow()
        try:
            key = self._inner._index_key(sig, target_context.codegen())
            return key in self._inner._cache_file._load_index()
        except Exception:
            return True

    def ready(self, sig: Any, target_context: Any) -> bool:
        """Whether ``sig`` can be loaded now: the index lists it and its data file is
        written (numba writes the index first). False when that cannot be told."""
        self._follow()
        try:
            key = self._inner._index_key(sig, target_context.codegen())
            files = self._inner._cache_file
            name = files._load_index().get(key)
            return name is not None and os.path.exists(files._data_path(name))
        except Exception:
            return False

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        self._follow()
        try:
            return self._inner.load_overload(sig, target_context)
        except Exception as exc:  # any unreadable entry: compile instead
            self._failed(exc)
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        self._follow()
        try:
            self._inner.save_overload(sig, data)
        except Exception as exc:  # the index being rewritten cannot be read
            self._failed(exc)
            with contextlib.suppress(Exception):  # warned above; the code runs uncached
                self._inner.save_overload(sig, data)

    def __getattr__(self, name: str) -> Any:  # flush, cache_path, ...: numba's own
        return getattr(self._inner, name)


def jit(
    parallel: bool = False, inline: bool = False, nogil: bool = False
) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(cache=True, fastmath=False, error_model="numpy")``, with fallbacks.

    * ``error_model="numpy"``: 1 / 0 and sqrt(-1) give inf and NaN as in the numpy kernels
      (unassembled states), never an exception;
    * no ``fastmath``: the sums keep the reference's order of operations (the 1e-12 test);
    * ``inline=True``: inlined into the callers in numba's IR (the per-state bodies);
    * ``nogil=True``: the GIL is released while the function runs (callers on threads);
    * when no cache location is writable (the package folder read-only and
      ``NUMBA_CACHE_DIR`` unusable), numba refuses ``cache=True``: the function is then
      compiled in every process (a few seconds) instead of loaded;
    * a cache entry that cannot be read is compiled again (:class:`_GuardedCache`);
    * without numba the plain Python function is returned (never called on a hot path:
      :meth:`compiled_kernel` of the robots returns None then).
    """

    def deco(fn: Callable[..., Any]) -> Any:
        if _nb is None:
            return fn
        opts: dict[str, Any] = {"fastmath": False, "error_model": "numpy", "parallel": parallel}
        if inline:  # inlined in numba's IR: the state loops see one body, and vectorise
            opts["inline"] = "always"
        if nogil:
            opts["nogil"] = True
        try:
            out = _nb.njit(cache=True, **opts)(fn)
        except RuntimeError as exc:  # "cannot cache function ...: no locator available"
            warnings.warn(
                f"numba cannot cache {fn.__qualname__} ({exc}); compiling it in every process "
                "(set NUMBA_CACHE_DIR to a writable folder to keep the compiled code)",
                stacklevel=2,
            )
            return _nb.njit(cache=False, **opts)(fn)
        if hasattr(out, "_cache"):
            out._cache = _GuardedCache(out.py_func)
        return out

    return deco


prange: Any = _nb.prange if _nb is not None else range
to_fixed_tuple: Any = None  # an array's first entries as a tuple (constants into registers)
if _nb is not None:
    from numba.np.unsafe.ndarray import to_fixed_tuple
