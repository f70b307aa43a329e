"""One worker process beside a study's main computation: figures, animation, checks.

A study's figures need only its first results, and the physics checks need only the robot;
drawing them takes as long as the optimisations that follow. :class:`Worker` runs such jobs
in one forked process while the main process goes on optimising, so that a 2-core machine
does both at once (``parapath paper``: issue 25).

* Linux: the worker is forked when the :class:`Worker` is created (before the main process
  starts numba's threads), so it shares the imported modules and needs no start-up; it
  ignores SIGINT (Ctrl-C reaches the whole process group: the main process decides) and
  dies on SIGTERM. Jobs run one at a time in the order submitted.
* Elsewhere (no ``fork``), or with ``enabled=False`` or ``PARAPATH_WORKER=0`` in the
  environment: every job runs inline when its result is asked for, in the same order.

A job is a module-level function and picklable arguments; its result (or its exception,
with the worker's traceback as a note) comes back by :meth:`Job.result`. Leaving the
``with`` block by an exception (or Ctrl-C) kills the worker at once; leaving it normally
waits for the jobs submitted. Standard library only.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import sys
import threading
import traceback
from collections.abc import Callable
from typing import Any

__all__ = ["Job", "Worker", "worker_enabled"]

_PENDING = object()
_DIED = object()  # the receiver's last word: the worker process has gone


def worker_enabled() -> bool:
    """Whether a :class:`Worker` forks a process here: Linux, and ``PARAPATH_WORKER`` is
    not ``0``."""
    return sys.platform == "linux" and os.environ.get("PARAPATH_WORKER", "1").strip() != "0"


class Job:
    """The result of a submitted job (:meth:`Worker.submit`)."""

    def __init__(self, worker: Worker, call: tuple[Callable[..., Any], tuple, dict]) -> None:
        self._worker = worker
        self._call: tuple[Callable[..., Any], tuple, dict] | None = call
        self._value: Any = _PENDING
        self._error: BaseException | None = None

    def result(self) -> Any:
        """Wait for the job (and those submitted before it); its value, or its exception."""
        if self._value is _PENDING and self._error is None:
            self._worker._collect(self)
        if self._error is not None:
            raise self._error
        return self._value


def _serve(conn: Any) -> None:  # pragma: no cover - runs in the forked worker
    """The worker's loop: run each (fn, args, kwargs) received, send back (ok, value)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    while True:
        try:
            call = conn.recv()
        except EOFError:  # the main process has gone
            return
        if call is None:
            return
        fn, args, kwargs = call
        try:
            reply: tuple[bool, Any] = (True, fn(*args, **kwargs))
        except BaseException as exc:  # sent back to the main process, which raises it
            exc.add_note("in parapath's worker process:\n" + traceback.format_exc())
            reply = (False, exc)
        try:
            conn.send(reply)
        except Exception as exc:  # an unpicklable value or exception
            conn.send((False, RuntimeError(f"{fn.__qualname__}: {exc!r}\n{reply[1]!r}")))


class Worker:
    """One forked worker process for jobs (or inline jobs where it cannot fork).

    Parameters
    ----------
    enabled : bool
        False: run every job inline (also where :func:`worker_enabled` is False).
    """

    def __init__(self, enabled: bool = True) -> None:
        self._queue: list[Job] = []  # submitted to the process, not yet collected
        self._process: Any = None
        self._conn: Any = None
        if enabled and worker_enabled():
            ctx = multiprocessing.get_context("fork")
            self._conn, child = ctx.Pipe()
            self._process = ctx.Process(
                target=_serve, args=(child,), name="parapath-worker", daemon=True
            )
            self._process.start()
            child.close()
            # Jobs are sent by a thread: a large job sent while the worker sends back a
            # large result would otherwise fill both directions of the pipe and block both
            # processes for good.
            self._outbox: queue.SimpleQueue[Any] = queue.SimpleQueue()
            self._sender = threading.Thread(
                target=self._send_all, name="parapath-worker-sender", daemon=True
            )
            self._sender.start()
            # Replies are received by a thread as soon as they come: a large result (a
            # solve's) waiting in the pipe would otherwise hold the worker until this
            # process asks for it, with the jobs behind it not started.
            self._inbox: queue.SimpleQueue[Any] = queue.SimpleQueue()
            self._receiver = threading.Thread(
                target=self._receive_all, name="parapath-worker-receiver", daemon=True
            )
            self._receiver.start()

    def _receive_all(self) -> None:
        """The receiver thread: every reply of the worker, :data:`_DIED` when it has gone."""
        while True:
            try:
                reply = self._conn.recv()
            except (EOFError, OSError):  # the worker ended, or was stopped
                self._inbox.put(_DIED)
                return
            self._inbox.put(reply)

    def _send_all(self) -> None:
        """The sender thread: every queued call to the worker, None last."""
        while True:
            call = self._outbox.get()
            try:
                self._conn.send(call)
            except (OSError, ValueError):  # the worker was stopped
                return
            if call is None:
                return

    @property
    def forked(self) -> bool:
        """Whether the jobs run in a separate process."""
        return self._process is not None

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Job:
        """Queue ``fn(*args, **kwargs)``; ``fn`` must be a module-level function."""
        job = Job(self, (fn, args, kwargs))
        if self._process is not None:
            self._outbox.put(job._call)
            job._call = None
        self._queue.append(job)
        return job

    def _collect(self, job: Job) -> None:
        """Results up to ``job``, in order."""
        while self._queue:
            head = self._queue.pop(0)
            if head._call is not None:  # inline
                fn, args, kwargs = head._call
                head._call = None
                try:
                    head._value = fn(*args, **kwargs)
                except Exception as exc:
                    head._error = exc
            else:
                reply = self._inbox.get()
                if reply is _DIED:
                    self._inbox.put(_DIED)  # for the jobs after this one
                    ok, value = False, RuntimeError("parapath's worker process died")
                else:
                    ok, value = reply
                if ok:
                    head._value = value
                else:
                    head._error = value
            if head is job:
                return

    def close(self, *, kill: bool = False) -> None:
        """Wait for the jobs and stop the process; ``kill``: stop it at once."""
        if self._process is None:
            self._queue.clear()
            return
        try:
            if not kill:
                if self._queue:
                    self._collect(self._queue[-1])
                self._outbox.put(None)
                self._process.join()
        finally:
            if self._process.is_alive():
                self._process.kill()
                self._process.join()
            self._outbox.put(None)
            self._conn.close()
            self._sender.join(timeout=1.0)
            self._receiver.join(timeout=1.0)
            self._process = None
            self._queue.clear()

    def __enter__(self) -> Worker:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        self.close(kill=exc_type is not None)
