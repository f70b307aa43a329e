"""The Dask side of a sweep: scheduler addresses and time-outs, the client, the workers.

:func:`check_scheduler_address` refuses an address that cannot be valid before any work;
:func:`check_scheduler_timeout` the handshake time-out (``--scheduler-timeout``,
``PARAPATH_SCHEDULER_TIMEOUT``); the client connects to a scheduler (probed first, so a port
that accepts but never answers is a one-line error, not a hang) or starts a local cluster
whose workers ignore Ctrl-C (:func:`dask_setup`, a worker preload): ``docs/sweeps.md``.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping
from typing import Any

from ...core.errors import ParapathInputError

__all__ = [
    "SCHEDULER_TIMEOUT_S",
    "check_scheduler_address",
    "check_scheduler_timeout",
    "client_for",
    "dashboard_link",
    "dask_setup",
    "one_line",
]

#: Longest wait for a Dask scheduler to answer, s: the connection, Dask's handshake and its
#: reply to an identity request, together. ``sweep(scheduler_timeout=...)``, ``parapath
#: sweep --scheduler-timeout S`` or the environment variable ``PARAPATH_SCHEDULER_TIMEOUT``
#: override it (docs/sweeps.md). Dask's own connect timeout does not cover the handshake: a
#: port that accepts and never answers would be waited on for ever.
SCHEDULER_TIMEOUT_S = 20.0
_SCHEDULER_TIMEOUT_ENV = "PARAPATH_SCHEDULER_TIMEOUT"
_SCHEDULER_SCHEMES = ("tcp", "tls")


def check_scheduler_timeout(value: float | None = None) -> float:
    """The scheduler timeout, s: ``value``, else ``$PARAPATH_SCHEDULER_TIMEOUT``, else
    :data:`SCHEDULER_TIMEOUT_S`; in (0, 3600] (ParapathInputError otherwise)."""
    from ...core.validation import check_real

    name = "scheduler_timeout"
    if value is None:
        env = os.environ.get(_SCHEDULER_TIMEOUT_ENV)
        if env is None:
            return SCHEDULER_TIMEOUT_S
        name = _SCHEDULER_TIMEOUT_ENV
        try:
            value = float(env)
        except ValueError:
            raise ParapathInputError(
                f"{_SCHEDULER_TIMEOUT_ENV} = {env!r} must be a number of seconds in (0, 3600]"
            ) from None
    return check_real(name, value, 0.0, 3600.0, lo_open=True, unit="s", reason="an hour")


def check_scheduler_address(address: Any) -> str:
    """A Dask scheduler address ``tcp://HOST:PORT`` (or ``tls://``, or ``HOST:PORT``),
    checked without a network access: the scheme, a port in [1, 65535], a host that is an
    IPv4 or IPv6 address or a valid host name. Returns the address with its scheme.

    Raises
    ------
    ParapathInputError
        One line naming the address and what is wrong with it.
    """
    import ipaddress
    import re

    def bad(why: str) -> ParapathInputError:
        return ParapathInputError(
            f"--scheduler {address!r}: {why}; give a Dask scheduler's address as "
            "tcp://HOST:PORT, or 'sequential'"
        )

    if not isinstance(address, str) or not address:
        raise bad("not an address")
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in _SCHEDULER_SCHEMES:
        raise bad(f"the scheme {scheme!r} is not one of {', '.join(_SCHEDULER_SCHEMES)}")
    if rest.startswith("["):  # [IPv6]:PORT
        host, close, port_text = rest[1:].partition("]")
        if not close or not port_text.startswith(":"):
            raise bad("an IPv6 host is written [ADDRESS]:PORT")
        port_text = port_text[1:]
    else:
        host, colon, port_text = rest.rpartition(":")
        if not colon:
            raise bad("no port (HOST:PORT)")
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise bad(f"the port {port_text!r} is not an integer in [1, 65535]")
    if rest.startswith("["):
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise bad(f"{host!r} is not an IPv6 address") from None
    elif re.fullmatch(r"[0-9.]+", host):
        try:
            ipaddress.IPv4Address(host)
        except ValueError:
            raise bad(f"the host {host!r} is not an IPv4 address (4 numbers 0-255)") from None
    else:
        label = r"(?!-)[A-Za-z0-9-]{1,63}(?<!-)"
        if len(host) > 253 or not re.fullmatch(rf"{label}(\.{label})*\.?", host):
            raise bad(f"the host {host!r} is not a valid host name")
    return f"{scheme}://{rest}"


def _probe_scheduler(address: str, timeout: float) -> None:
    """Connect, handshake and ask the scheduler who it is, all within ``timeout`` s (in a
    thread of its own: the caller may run an event loop, as Jupyter does)."""
    import asyncio
    import concurrent.futures

    from distributed.comm import connect

    async def ask() -> Any:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity"})
            return await comm.read()
        finally:
            comm.abort()

    def run() -> Any:
        return asyncio.run(asyncio.wait_for(ask(), timeout))

    hint = (
        f"(waited {timeout:g} s; wait longer with --scheduler-timeout S or "
        f"{_SCHEDULER_TIMEOUT_ENV})"
    )
    with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="parapath-probe") as ex:
        try:
            reply = ex.submit(run).result()
        except TimeoutError:
            raise ParapathInputError(
                f"--scheduler {address}: the port accepts connections but no Dask scheduler "
                f"answers there {hint}; nothing was written"
            ) from None
        except (OSError, ValueError, EOFError) as exc:
            raise ParapathInputError(
                f"--scheduler {address}: no Dask scheduler answers there ({one_line(exc)}) "
                f"{hint}; start one (`dask scheduler`); nothing was written"
            ) from None
    if not isinstance(reply, Mapping) or reply.get("type") != "Scheduler":
        what = reply.get("type") if isinstance(reply, Mapping) else type(reply).__name__
        raise ParapathInputError(
            f"--scheduler {address}: this is not a Dask scheduler (it says it is a {what!r}); "
            "give the scheduler's address, not a worker's; nothing was written"
        )


def _has_dashboard() -> bool:
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


@contextlib.contextmanager
def client_for(scheduler: str | None, workers: int | None, timeout: float) -> Iterator[Any]:
    """A dask.distributed Client: a LocalCluster (processes, one thread each) or a
    scheduler's address (which must answer within ``timeout`` s)."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler is not None:
        _probe_scheduler(scheduler, timeout)
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ParapathInputError(
                f"--scheduler {scheduler}: no Dask scheduler answers there ({one_line(exc)}); "
                "start one (`dask scheduler`) or give its address as tcp://HOST:PORT"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    # One compiled-kernel thread per worker process (the workers already fill the cores;
    # numba's threads would oversubscribe them). The worker processes are spawned and
    # inherit this environment; the parallel driver gives the same bits on any thread count.
    # A user's own NUMBA_NUM_THREADS is kept.
    saved = os.environ.get("NUMBA_NUM_THREADS")
    if saved is None:
        os.environ["NUMBA_NUM_THREADS"] = "1"
    try:
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # a free port: never clashes with another cluster
            silence_logs=logging.ERROR,
            preload=[__name__],  # dask_setup below: the workers ignore Ctrl-C
        )
    finally:
        if saved is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def dask_setup(worker: Any) -> None:
    """Preload of the local cluster's worker processes: they ignore SIGINT.

    Ctrl-C at a terminal reaches every process of its group; this process then cancels the
    runs and closes the cluster (exit 130), and a worker that took the signal itself would
    print a 35-line KeyboardInterrupt traceback as it stops.
    """
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def dashboard_link(client: Any) -> str | None:
    try:
        link = client.dashboard_link
    except (KeyError, AttributeError, ValueError):
        return None
    return str(link) if link and _has_dashboard() else None


def one_line(exc: BaseException) -> str:
    msg = " ".join(str(exc).split())[:300]
    if isinstance(exc, ParapathInputError):
        return msg
    return f"{type(exc).__name__}: {msg}"
