"""Settings of the paper reproduction and the command that reproduces a run."""

from __future__ import annotations

from dataclasses import dataclass

from ...core.errors import ParapathInputError
from ...optimizers.api import METHODS

__all__ = ["QUICK_SETTINGS", "PaperSettings", "settings_command"]


@dataclass(frozen=True)
class PaperSettings:
    """Settings of the reproduction run.

    Attributes
    ----------
    seed : int
    method : str
        Optimizer for the six weighted cases (default ``hybrid``).
    budget : int or None
        Evaluation budget per case.
    pareto_pop, pareto_generations : int
        NSGA-II settings of the energy-time front.
    gaot_generations : int
        Generations of the comparison run of the paper's GAOT (population 80).
    mujoco : bool
        Include the MuJoCo agreement figure in the report.
    """

    seed: int = 0
    method: str = "hybrid"
    budget: int | None = None
    pareto_pop: int = 60
    pareto_generations: int = 80
    gaot_generations: int = 100
    mujoco: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ParapathInputError(
                f"method = {self.method!r} is not known; use one of: {', '.join(METHODS)}"
            )
        from ...core.validation import LIMITS, check_budget, check_int, check_seed

        check_seed(self.seed)
        check_budget(self.budget)
        for name, key in (
            ("pareto_pop", "pop_size"),
            ("pareto_generations", "generations"),
            ("gaot_generations", "generations"),
        ):
            lo, hi, why = LIMITS[key]
            check_int(name, getattr(self, name), int(lo), int(hi), why)


#: Settings ``parapath paper --quick`` changes (for tests and smoke runs).
QUICK_SETTINGS = {
    "pareto_pop": 16,
    "pareto_generations": 5,
    "gaot_generations": 5,
    "mujoco": False,
}


def settings_command(st: PaperSettings) -> str:
    """The command that reproduces a run with these settings."""
    cli = f"parapath paper --seed {st.seed} --method {st.method}"
    if st.budget is not None:
        cli += f" --budget {st.budget}"
    rest = {k: getattr(st, k) for k in QUICK_SETTINGS}
    if rest == {k: getattr(PaperSettings(), k) for k in QUICK_SETTINGS}:
        return cli
    if rest == QUICK_SETTINGS:
        return cli + " --quick"
    return f"python -c 'import parapath.studies.paper as p; p.reproduce_paper(\"OUT\", p.{st!r})'"
