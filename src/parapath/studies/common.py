"""What the studies share: their settings, one solve, one result folder, the run record.

Each study (:mod:`.paper`, :mod:`.delta`, :mod:`.sweeps`) has the same shape: ``settings``
(what to run, validated up front), ``pipeline`` (solve, then write one folder, assembled
under a temporary name and swapped into place: ``docs/outputs.md``) and ``report`` (figures
and ``report.html``). This module holds the parts that are the same in each.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

from ..core.errors import ParapathInputError
from ..optimizers import Result, minimize
from ..optimizers.api import METHODS, Method
from ..optimizers.base import package_versions
from ..optimizers.pareto_front import PARETO_METHODS
from ..problem import TrajectoryProblem

if TYPE_CHECKING:
    from ..reporting.html import ReportSection

__all__ = [
    "StudySettings",
    "front_name",
    "kernel_threads",
    "run_record",
    "solve",
    "write_guess_folder",
    "write_result_folder",
]


@dataclass(frozen=True)
class StudySettings:
    """Settings every study has; a study's own settings class adds its fields.

    Attributes
    ----------
    seed : int
        Seed of every optimiser run (same seed, same result).
    method : str
        Optimiser of every weighted case (default ``hybrid``).
    budget : int or None
        Evaluation budget per case (None: the method's own).
    pareto_method : {"continuation", "nsga2"}
        How the energy-time front is computed (``parapath.optimizers.pareto``).
    pareto_points : int
        Travel times of the continuation front.
    pareto_pop, pareto_generations : int
        NSGA-II settings of the energy-time front (``pareto_method = "nsga2"``).
    """

    #: (field, key of :data:`parapath.core.validation.LIMITS`) of the integer settings.
    INT_FIELDS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("pareto_pop", "pop_size"),
        ("pareto_generations", "generations"),
    )

    seed: int = 0
    method: str = "hybrid"
    budget: int | None = None
    pareto_pop: int = 60
    pareto_generations: int = 80
    pareto_method: str = "continuation"
    pareto_points: int = 12

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ParapathInputError(
                f"method = {self.method!r} is not known; use one of: {', '.join(METHODS)}"
            )
        if self.pareto_method not in PARETO_METHODS:
            raise ParapathInputError(
                f"pareto_method = {self.pareto_method!r} is not known; use one of: "
                f"{', '.join(PARETO_METHODS)}"
            )
        from ..core.validation import LIMITS, check_budget, check_int, check_seed

        check_seed(self.seed)
        check_budget(self.budget)
        for name, key in self.INT_FIELDS:
            lo, hi, why = LIMITS[key]
            check_int(name, getattr(self, name), int(lo), int(hi), why)
        check_int("pareto_points", self.pareto_points, 2, 200, "each point is one local solve")


def solve(problem: TrajectoryProblem, st: StudySettings, *, progress: bool = False) -> Result:
    """One weighted case with the study's method, seed and budget.

    A Ctrl-C inside the optimisation stops the whole study (KeyboardInterrupt), so that no
    folder is written from a partial run.
    """
    res = minimize(
        problem, cast(Method, st.method), seed=st.seed, budget=st.budget, progress=progress
    )
    if res.interrupted:
        raise KeyboardInterrupt
    return res


def write_result_folder(folder: Path, result: Result) -> None:
    """``trajectory.csv`` and ``result.json`` of one result, in a new folder."""
    from ..reporting.outputs import result_to_dict, write_json, write_trajectory_csv

    folder.mkdir(parents=True)
    write_trajectory_csv(folder / "trajectory.csv", result.problem, result.x)
    write_json(folder / "result.json", result_to_dict(result))


def write_guess_folder(folder: Path, problem: TrajectoryProblem) -> None:
    """``trajectory.csv`` of the problem's initial guess, in a new folder."""
    from ..reporting.outputs import write_trajectory_csv

    folder.mkdir(parents=True)
    write_trajectory_csv(folder / "trajectory.csv", problem, problem.x_guess)


def run_record(command: str, st: StudySettings, **extra: Any) -> dict[str, Any]:
    """The head of a study's ``run.json``: the command, the settings, the package versions."""
    return {
        "command": command,
        "settings": dataclasses.asdict(st),
        "versions": package_versions(),
        **extra,
    }


@contextlib.contextmanager
def kernel_threads(n: int) -> Iterator[None]:
    """numba's thread count set to ``n`` for the block (the compiled kernels' parallel
    driver is used only with more than one thread: ``docs/kernels.md``).

    A study whose worker process draws the figures meanwhile runs its kernels on one
    thread: the second core is the worker's, and a single-threaded study never compiles
    the parallel driver (6-9 s of a first run).
    """
    try:
        import numba
    except ImportError:  # the numpy kernels: nothing to set
        yield
        return
    old = numba.get_num_threads()
    numba.set_num_threads(min(n, int(numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        yield
    finally:
        numba.set_num_threads(old)


def reproduce_section(command: str, wall_time: float) -> ReportSection:
    """The "How to reproduce" section of a study's report: the command, the package
    versions and the run time."""
    import json

    from ..reporting.html import ReportSection

    return ReportSection(
        heading="How to reproduce",
        code=(command, json.dumps(package_versions(), indent=2)),
        paragraphs=(f"This run took {wall_time:.1f} s.",),
    )


def front_name(settings: dict[str, Any]) -> str:
    """How the front was found, for the report: ``ParetoResult.settings`` in words."""
    method = str(settings.get("method", "the front"))
    if method.startswith("NSGA-II"):
        return f"NSGA-II ({settings.get('pop_size')} x {settings.get('generations')})"
    n = settings.get("n_points")
    return f"The {method}" + ("" if n is None else f" ({n} travel times)")
