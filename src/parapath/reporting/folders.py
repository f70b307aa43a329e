"""Output folders that never lose a user's file: ownership manifests, staging, interrupts.

Rules (``docs/outputs.md``, "Output folders"):

* Every output folder parapath writes holds a manifest, ``.parapath-manifest.json``, that
  lists each file parapath wrote there with its size and SHA-256, and the parapath version.
* A folder may be replaced only if every entry in it is a file listed in a valid manifest
  and unchanged (same size and SHA-256). Anything else is *foreign*: a file parapath did not
  write, a file changed since, an unlisted folder, a link. A folder with foreign entries is
  refused before any work, naming them, unless ``force`` is given; with ``force`` the
  foreign entries are kept as they are and only parapath's own files are replaced, and a run
  whose output would land on a foreign entry is refused.
* The new folder is assembled under ``.NAME.partial-XXXXXXXX`` beside the destination and
  swapped in only when complete; the previous output goes to ``.NAME.old-XXXXXXXX`` and is
  then deleted. Both carry a marker file (``.parapath-staging.json``); a later run deletes
  stale ones that carry the marker (and only those), putting back a previous output whose
  swap was cut short.
* SIGINT and SIGTERM during the swap and during the clean-up are deferred until the step is
  complete, so the destination is always either the old output or the new one, and the CLI
  can say which (:func:`interrupt_report`).

The manifests themselves (writing, reading, scanning a folder): :mod:`.manifest`.
Standard library only.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.errors import ParapathInputError
from .manifest import (
    _MARKER_FORMAT,
    MANIFEST_NAME,
    STAGING_MARKER,
    FolderScan,
    _read_json,
    add_to_manifest,
    nearest_manifest_folder,
    output_files,
    scan_output_dir,
    write_manifest,
)

__all__ = [
    "MANIFEST_NAME",
    "STAGING_MARKER",
    "Interrupted",
    "add_to_manifest",
    "check_not_interrupted",
    "check_output_dir",
    "clean_stale_staging",
    "deferred_signals",
    "handle_signals",
    "interrupt_report",
    "nearest_manifest_folder",
    "output_files",
    "scan_output_dir",
    "staged_output_dir",
    "swap_after_signal",
    "write_manifest",
]

#: A staging folder of a process that may still run is left alone for this long, s.
_STALE_AGE_S = 24 * 3600.0


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM received (a KeyboardInterrupt, so optimizers stop cleanly)."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


@dataclass
class _State:
    received: int | None = None  # first signal seen by handle_signals()
    written: list[Path] = field(default_factory=list)  # folders completed in this run
    leftover: list[Path] = field(default_factory=list)  # staging folders not removed


_STATE = _State()


# ----------------------------------------------------------------------------- signals


@contextlib.contextmanager
def handle_signals() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into :class:`Interrupted` for the block (the CLI's run).

    The first signal is also remembered: a run that an optimizer stopped early on Ctrl-C
    then never replaces an output (:func:`staged_output_dir` refuses to swap), and
    :func:`interrupt_report` describes what was written.
    """
    global _STATE
    _STATE = _State()
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_signal(signum, frame):
        if _STATE.received is None:
            _STATE.received = signum
        raise Interrupted(signum)

    with _handler(on_signal):
        yield


@contextlib.contextmanager
def _handler(handler: Callable[[int, Any], None]) -> Iterator[None]:
    """Install ``handler`` for SIGINT and SIGTERM for the block, then restore the old ones.

    A signal the parent chose to ignore (nohup, a background job) stays ignored.
    """
    previous = {
        s: signal.signal(s, handler)
        for s in (signal.SIGINT, signal.SIGTERM)
        if signal.getsignal(s) is not signal.SIG_IGN
    }
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block is done, then deliver them.

    Used around the swap and the clean-up so that they are never cut in half. Outside the
    main thread (no signals there) it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []

    def hold(signum, frame):
        pending.append(signum)

    try:
        with _handler(hold):
            yield
    finally:
        if pending:
            signal.raise_signal(pending[0])  # to the restored handler


def interrupt_report(signum: int | None = None) -> str:
    """A true one-line account of an interrupted run (for the CLI)."""
    name = signal.Signals(signum or _STATE.received or signal.SIGINT).name
    if _STATE.written:
        where = ", ".join(f"'{p}'" for p in _STATE.written)
        msg = f"interrupted ({name}) after the output was complete: wrote {where}"
    else:
        msg = f"interrupted ({name}); no output was written or changed"
    if _STATE.leftover:
        left = ", ".join(f"'{p}'" for p in _STATE.leftover)
        msg += f"; left {left} (the next run removes it)"
    return msg


@contextlib.contextmanager
def swap_after_signal() -> Iterator[None]:
    """Let :func:`staged_output_dir` swap an output in place although a signal was received.

    Only for an output that is complete by construction whatever stopped the run, such as
    a sweep's table of the runs that finished; the signal is remembered again afterwards.
    """
    received = _STATE.received
    _STATE.received = None
    try:
        yield
    finally:
        _STATE.received = received


def check_not_interrupted() -> None:
    """Raise :class:`Interrupted` with the signal received, if any (a run an optimizer
    stopped early on SIGINT/SIGTERM is an interrupted run)."""
    if _STATE.received is not None:
        raise Interrupted(_STATE.received)


def _names(items: list[str], n: int = 5) -> str:
    more = f" and {len(items) - n} more" if len(items) > n else ""
    return ", ".join(items[:n]) + more


# ------------------------------------------------------------------------------ checks


def check_output_dir(
    out_dir: str | os.PathLike[str],
    *,
    force: bool = False,
    keep: Iterable[str | os.PathLike[str]] = (),
    writes: Iterable[str] = (),
) -> Path:
    """Validate an output folder before a run; returns it resolved.

    Parameters
    ----------
    out_dir : path
    force : bool
        Allow a folder with foreign entries: they are kept, only parapath's files replaced.
    keep : paths
        Files that must survive (the config being run, its robot file).
    writes : names
        Top-level names the run will write (refused early if foreign with ``force``).

    Raises
    ------
    ParapathInputError
        The current folder or one of its parents; an existing file; a folder holding
        entries parapath did not write (without ``force``), or one whose foreign entry is
        in the way of the output, or that holds a file in ``keep`` that would be replaced.
    """
    out = Path(out_dir).resolve()
    cwd = Path.cwd().resolve()
    if out == cwd or out in cwd.parents:
        raise ParapathInputError(
            f"output folder '{out_dir}' is the current folder or one of its parents: give a "
            "new folder with --out"
        )
    if out.exists() and not out.is_dir():
        raise ParapathInputError(f"output path '{out_dir}' exists and is not a folder")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ParapathInputError(f"output path '{out_dir}': '{parent}' is not a folder")
            break
    if not out.is_dir():
        return out
    scan = scan_output_dir(out)
    for k in keep:
        kp = Path(k).resolve()
        if out in kp.parents and kp.relative_to(out).as_posix() in scan.ours:
            raise ParapathInputError(
                f"'{k}' is inside the output folder '{out_dir}', which this run would "
                "replace: move it out of the folder, or give another --out"
            )
    if scan.foreign and not force:
        raise ParapathInputError(
            f"output folder '{out_dir}' holds files parapath did not write (or that changed "
            f"since): {_names(scan.foreign)}; give a new folder with --out, or --force to "
            "keep them and replace only parapath's own files"
        )
    clash = sorted({f.split("/")[0].rstrip("/") for f in scan.foreign} & set(writes))
    if clash and force:
        raise ParapathInputError(
            f"output folder '{out_dir}' holds {_names(clash)}, which parapath did not write "
            "(or which changed since) and would have to replace: give a new folder with --out"
        )
    return out


# ---------------------------------------------------------------------------- staging


def _mark(folder: Path, kind: str) -> None:
    data = {
        "format": _MARKER_FORMAT,
        "kind": kind,
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "created": time.time(),
    }
    (folder / STAGING_MARKER).write_text(json.dumps(data) + "\n", encoding="utf-8")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. EPERM: it exists
        return True
    return True


def _is_stale(folder: Path) -> bool:
    data = _read_json(folder / STAGING_MARKER)
    if data is None or data.get("format") != _MARKER_FORMAT:
        return False  # not ours: never touched
    if data.get("pid") == os.getpid() and data.get("host") == socket.gethostname():
        return False  # this very process
    if time.time() - float(data.get("created", 0.0)) > _STALE_AGE_S:
        return True
    same_host = data.get("host") == socket.gethostname()
    return same_host and isinstance(data.get("pid"), int) and not _pid_alive(data["pid"])


def clean_stale_staging(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Remove stale ``.NAME.partial-*`` / ``.NAME.old-*`` folders that carry the marker.

    A stale ``.old-`` folder whose destination is missing (a swap cut short, e.g. by
    SIGKILL) is put back as the destination instead. Returns the folders handled.
    """
    out = Path(out_dir).resolve()
    parent = out.parent
    if not parent.is_dir():
        return []
    done = []
    for kind in ("old", "partial"):
        for cand in sorted(parent.glob(f".{out.name}.{kind}-*")):
            if cand.is_symlink() or not cand.is_dir() or not _is_stale(cand):
                continue
            with deferred_signals():
                previous = cand / "previous"
                if kind == "old" and previous.is_dir() and not out.exists():
                    os.replace(previous, out)
                shutil.rmtree(cand, ignore_errors=True)
            done.append(cand)
    return done


def _rmtree_reported(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)
    if path.exists():
        _STATE.leftover.append(path)


@contextlib.contextmanager
def staged_output_dir(
    out_dir: str | os.PathLike[str],
    *,
    force: bool = False,
    keep: Iterable[str | os.PathLike[str]] = (),
) -> Iterator[Path]:
    """Build an output folder under a temporary name; swap it into place on success.

    ``.NAME.partial-*`` is created beside ``out_dir`` (stale staging folders of earlier
    runs are removed first); on any error, Ctrl-C or SIGTERM it is removed and an existing
    ``out_dir`` is left untouched. On success the manifest is written, the folder gets the
    usual mode (0777 less the umask), and it replaces a previous output (all of it
    parapath's, see :func:`check_output_dir`); with ``force`` foreign entries are kept and
    only parapath's files are replaced. Signals during the swap and the clean-up are held
    until they are done.
    """
    keep = tuple(keep)
    out = check_output_dir(out_dir, force=force, keep=keep)
    check_not_interrupted()
    parent = out.parent
    parent.mkdir(parents=True, exist_ok=True)
    clean_stale_staging(out)
    with deferred_signals():
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
        _mark(tmp, "partial")
    try:
        yield tmp
        with deferred_signals():
            check_not_interrupted()  # an optimizer swallowed a Ctrl-C: do not replace
            (tmp / STAGING_MARKER).unlink()
            write_manifest(tmp)
            _mark(tmp, "partial")
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes 0700
            _swap(tmp, out, out_dir, force=force, keep=keep)
            _STATE.written.append(Path(out_dir))
    except BaseException:
        with deferred_signals():
            _rmtree_reported(tmp)
        raise


def _swap(tmp: Path, out: Path, out_dir, *, force: bool, keep: tuple) -> None:
    """Put the complete folder ``tmp`` in place of ``out`` (signals are deferred)."""
    # The destination may have changed during the run: check it again.
    check_output_dir(out_dir, force=force, keep=keep)
    scan = scan_output_dir(out) if out.is_dir() else FolderScan([], [])
    parent = out.parent
    if not scan.foreign:
        old: Path | None = None
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=parent))
            _mark(old, "old")
            os.replace(out, old / "previous")
        try:
            os.replace(tmp, out)
        except BaseException:
            if old is not None and not out.exists():
                os.replace(old / "previous", out)  # put the previous output back
            raise
        (out / STAGING_MARKER).unlink(missing_ok=True)
        if old is not None:
            _rmtree_reported(old)
        return
    _merge(tmp, out, scan)


def _merge(tmp: Path, out: Path, scan: FolderScan) -> None:
    """``force``: move parapath's old files aside and the new ones in; keep the rest."""
    new_files = sorted(
        p.relative_to(tmp).as_posix()
        for p in tmp.rglob("*")
        if p.is_file() and p.name != STAGING_MARKER
    )
    foreign = set(scan.foreign)
    foreign_dirs = {f.rstrip("/") for f in foreign}
    for rel in new_files:
        parts = rel.split("/")
        prefixes = {"/".join(parts[:i]) for i in range(1, len(parts))}
        if (
            rel in foreign
            or rel in foreign_dirs
            or any(q in foreign and q not in foreign_dirs for q in prefixes)
        ):
            raise ParapathInputError(
                f"output folder '{out}' holds '{rel}', which parapath did not write (or which "
                "changed since) and would have to replace: give a new folder with --out"
            )
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    _mark(old, "old")
    moves: list[tuple[Path, Path]] = []
    try:
        for rel in sorted(r for r in scan.ours if r != STAGING_MARKER):
            src, dst = out / rel, old / "files" / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
            moves.append((src, dst))
        for rel in [r for r in new_files if r != MANIFEST_NAME] + [MANIFEST_NAME]:
            src, dst = tmp / rel, out / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
            moves.append((src, dst))
    except BaseException:
        for src, dst in reversed(moves):
            with contextlib.suppress(OSError):
                os.replace(dst, src)
        raise
    # Folders that held only parapath's old files and are now empty.
    for d in sorted({(out / r).parent for r in scan.ours}, key=lambda p: -len(p.parts)):
        if d != out:
            with contextlib.suppress(OSError):
                d.rmdir()
    (out / STAGING_MARKER).unlink(missing_ok=True)
    _rmtree_reported(old)
    _rmtree_reported(tmp)
