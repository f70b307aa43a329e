"""The shared blocks of the compiled kernel compiled ahead (``parapath paper``'s worker).

:meth:`parapath.kernels.CompiledKernel.compile_shared` compiles, on a cold numba cache, the
robot-independent blocks the serial driver calls, so that the process compiling the driver
loads them from the cache after the robot's state loop (issue 25). It never evaluates and
never changes a result: these tests check that it compiles exactly the blocks, that the
driver then loads them instead of compiling them, and that it does nothing on a warm cache.
"""

from __future__ import annotations

import numpy as np
import pytest

from _compile_events import run_cold
from parapath.config import PAPER_WEIGHTS, paper_problem
from parapath.kernels import numba_available
from parapath.problem import EnergyMeasure
from parapath.problem.compiled_eval import choose_kernel, run_compiled

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed")

# On an empty cache: the blocks ahead, then the driver's first call; the names numba
# compiled in each step.
COLD = """
from parapath.studies.paper import pipeline
ahead = pipeline._compile_shared_blocks()
first = list(compiled)
compiled.clear()
problem = pipeline.paper_problem(pipeline.MAIN_CASE[1], pipeline.MAIN_CASE[0])
import numba
numba.set_num_threads(1)
f = problem.evaluate(problem.x_starts).f.tolist()
again = pipeline._compile_shared_blocks()
json.dump({"ahead": ahead, "first": first, "driver": compiled, "again": again, "f": f},
          sys.stdout)
"""


def test_cold_cache_blocks_ahead_then_the_driver_loads_them(tmp_path):
    r = run_cold(COLD, tmp_path / "cache")
    assert r["ahead"] is True
    blocks = {"candidate_block", "reduce_block", "drive_block", "finish_candidate"}
    assert blocks <= set(r["first"])
    assert not any(name.endswith(("._block", "._serial")) for name in r["first"])
    # The driver compiles the robot's state loop, the candidate and itself, and loads the
    # blocks from the cache.
    assert not blocks & set(r["driver"])
    assert any(name.endswith("._block") for name in r["driver"])
    assert r["again"] is False  # the driver is cached now: nothing to do ahead
    # The same numbers as this process's kernel (warm or not): the code is the same.
    problem = paper_problem(PAPER_WEIGHTS[0], EnergyMeasure.MEAN_ABSOLUTE_POWER)
    np.testing.assert_allclose(r["f"], problem.evaluate(problem.x_starts).f, rtol=1e-12)


def test_warm_cache_compiles_nothing_and_evaluates_nothing():
    problem = paper_problem(PAPER_WEIGHTS[0], EnergyMeasure.MEAN_ABSOLUTE_POWER)
    kernel = choose_kernel(problem)[1]
    assert kernel is not None
    x = np.atleast_2d(problem.x_guess)
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        problem.evaluate(x)  # the serial driver, compiled or loaded
        r, _ = run_compiled(problem, kernel.shared_blocks(), x, problem.n_grid, False, 0.0)
    finally:
        numba.set_num_threads(old)
    assert r == {"compiled": False}
