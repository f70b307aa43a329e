"""The first compile split between ``parapath paper``'s two processes (issue 25).

On a cold numba cache the main process compiles the robot's state loop alone first
(:meth:`parapath.kernels.driver.Drivers.compile_block`), so that the worker
(:func:`parapath.studies.paper.pipeline._compile_ahead`) can compile, besides the kernel's
shared blocks, the chain of the exact derivatives and the robot's stencil (which calls the
state loop, loaded from the cache). These tests run both parts in one fresh process, in that
order, and check what each compiles, that the solve then compiles only the serial driver,
and that the numbers are this process's.
"""

from __future__ import annotations

import numpy as np
import pytest

from _compile_events import run_cold
from parapath.config import PAPER_WEIGHTS, paper_problem
from parapath.kernels import numba_available
from parapath.kernels.fused import BL, ROWS
from parapath.problem import EnergyMeasure

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed")

COLD = """
import numpy as np
from parapath.studies.paper import pipeline
problem = pipeline.paper_problem(pipeline.MAIN_CASE[1], pipeline.MAIN_CASE[0])
kernel = problem.compiled_kernel
before = kernel.drivers.block_cached(kernel.consts)
block = kernel.drivers.compile_block(kernel.consts)
steps = {"block": list(compiled)}
compiled.clear()
cached = kernel.drivers.block_cached(kernel.consts)
ahead = pipeline._compile_ahead()
steps["ahead"] = list(compiled)
compiled.clear()
import numba
numba.set_num_threads(1)
x = problem.x_guess
f = problem.evaluate(np.atleast_2d(x)).f.tolist()
grad = problem.objective_gradient(x)[1].tolist()
jac = problem.constraint_jacobian(x)[1].toarray().tolist()
steps["solve"] = list(compiled)
again = kernel.drivers.compile_block(kernel.consts)
json.dump({"before": before, "block": block, "cached": cached, "ahead": ahead, "steps": steps,
           "again": again, "f": f, "grad": grad, "jac": jac}, sys.stdout)
"""


def _robot(names: list[str]) -> set[str]:
    """The per-robot functions (``capaman_<hash>.<name>``) by their template name."""
    return {n.split(".", 1)[1] for n in names if n.startswith("capaman_")}


def test_cold_cache_state_loop_first_then_the_rest_ahead(tmp_path):
    r = run_cold(COLD, tmp_path / "cache")
    assert (r["before"], r["block"], r["cached"], r["ahead"]) == (False, True, True, True)
    assert _robot(r["steps"]["block"]) == {"_block"}
    ahead = set(r["steps"]["ahead"])
    assert {"_band_gradient", "_band_rows", "candidate_block", "reduce_block"} <= ahead
    assert _robot(r["steps"]["ahead"]) == {"_stencil", "_fill"}  # the state loop is loaded
    # The solve's first evaluation, gradient and Jacobian compile the driver only.
    assert _robot(r["steps"]["solve"]) == {"_serial"}  # the candidate is inlined in it
    assert not {"_band_gradient", "_band_rows", "reduce_block"} & set(r["steps"]["solve"])
    assert r["again"] is False  # cached now: nothing to do
    # The same numbers as this process's kernel (warm or not): the code is the same.
    problem = paper_problem(PAPER_WEIGHTS[0], EnergyMeasure.MEAN_ABSOLUTE_POWER)
    x = problem.x_guess
    np.testing.assert_allclose(r["f"], problem.evaluate(np.atleast_2d(x)).f, rtol=1e-12)
    np.testing.assert_allclose(r["grad"], problem.objective_gradient(x)[1], rtol=1e-12)
    np.testing.assert_allclose(
        r["jac"], problem.constraint_jacobian(x)[1].toarray(), rtol=1e-12, atol=1e-300
    )


def test_warm_cache_compile_block_does_nothing():
    problem = paper_problem(PAPER_WEIGHTS[0], EnergyMeasure.MEAN_ABSOLUTE_POWER)
    kernel = problem.compiled_kernel
    assert kernel is not None
    kernel.drivers.block(kernel.consts, np.zeros(ROWS * BL), 0)  # compiled or loaded
    assert kernel.drivers.block_cached(kernel.consts)
    assert kernel.drivers.compile_block(kernel.consts) is False
