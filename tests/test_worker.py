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
