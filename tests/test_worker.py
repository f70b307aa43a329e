"""Tests of parapath.reporting.worker: jobs in a forked process, or inline, same results."""

from __future__ import annotations

import os

import numpy as np
import pytest

from parapath.reporting.worker import Worker, worker_enabled


def _echo(x):
    return x


def _pid() -> int:
    return os.getpid()


def _fail(message: str) -> None:
    raise ValueError(message)


def _scaled(a: np.ndarray, k: float) -> np.ndarray:
    return a * k


@pytest.fixture(params=[True, False], ids=["forked", "inline"])
def worker(request):
    with Worker(enabled=request.param) as w:
        yield w


def test_results_in_order(worker):
    jobs = [worker.submit(_echo, k) for k in range(5)]
    # Asking for a later job first collects the earlier ones on the way.
    assert jobs[3].result() == 3
    assert [j.result() for j in jobs] == [0, 1, 2, 3, 4]


def test_forked_only_where_possible(worker):
    pid = worker.submit(_pid).result()
    assert (pid != os.getpid()) == worker.forked
    if not worker_enabled():
        assert not worker.forked


def test_exception_comes_back(worker):
    job = worker.submit(_fail, "disk full")
    after = worker.submit(_echo, "next")
    with pytest.raises(ValueError, match="disk full"):
        job.result()
    with pytest.raises(ValueError, match="disk full"):  # asked again: the same error
        job.result()
    assert after.result() == "next"  # a failed job does not stop the others


def test_large_jobs_and_results_both_ways(worker):
    # Several MB each way, with results pending while jobs are sent: the pipe's buffers
    # fill in both directions (this blocked both processes before jobs had a sender).
    rng = np.random.default_rng(0)
    arrays = [rng.normal(size=400_000) for _ in range(4)]
    jobs = [worker.submit(_scaled, a, 2.0) for a in arrays]
    for a, j in zip(arrays, jobs, strict=True):
        np.testing.assert_array_equal(j.result(), a * 2.0)


def _big() -> np.ndarray:
    return np.zeros(1_000_000)  # 8 MB: far more than a pipe holds


def _touch(path: str) -> None:
    with open(path, "w") as f:
        f.write("done")


def test_a_large_result_not_yet_asked_for_does_not_hold_the_next_job(tmp_path):
    """The reply of a job nobody has asked for yet is taken off the pipe at once, so the
    worker goes on with the next job: before the receiver thread, the worker waited in its
    send until result() was called (parapath paper's worker then sat idle during the front)."""
    import time

    marker = tmp_path / "second.txt"
    with Worker() as w:
        if not w.forked:
            pytest.skip("no fork here")
        first = w.submit(_big)
        w.submit(_touch, str(marker))
        deadline = time.monotonic() + 30.0  # generous: the job itself takes milliseconds
        while not marker.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert marker.exists(), "the second job did not run while the first's result waited"
        assert first.result().shape == (1_000_000,)


def test_a_worker_that_dies_fails_every_pending_job():
    with Worker() as w:
        if not w.forked:
            pytest.skip("no fork here")
        a = w.submit(os._exit, 3)
        b = w.submit(_echo, 1)
        with pytest.raises(RuntimeError, match="died"):
            a.result()
        with pytest.raises(RuntimeError, match="died"):
            b.result()


def test_leaving_by_an_exception_stops_the_worker():
    with pytest.raises(KeyError), Worker() as w:
        w.submit(_echo, 1)
        raise KeyError("stop")
    assert not w.forked  # the process is gone


def test_environment_switch(monkeypatch):
    monkeypatch.setenv("PARAPATH_WORKER", "0")
    assert not worker_enabled()
    with Worker() as w:
        assert not w.forked
        assert w.submit(_pid).result() == os.getpid()
