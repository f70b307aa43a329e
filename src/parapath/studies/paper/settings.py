"""Settings of the paper reproduction and the command that reproduces a run."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..common import StudySettings

__all__ = ["QUICK_SETTINGS", "PaperSettings", "settings_command"]


@dataclass(frozen=True)
class PaperSettings(StudySettings):
    """Settings of the reproduction run: :class:`~parapath.studies.common.StudySettings`
    (seed, method, budget per case, NSGA-II front) and

    Attributes
    ----------
    gaot_generations : int
        Generations of the comparison run of the paper's GAOT (population 80).
    mujoco : bool
        Include the MuJoCo agreement figure in the report.
    """

    INT_FIELDS: ClassVar[tuple[tuple[str, str], ...]] = (
        *StudySettings.INT_FIELDS,
        ("gaot_generations", "generations"),
    )

    gaot_generations: int = 100
    mujoco: bool = True


#: Settings ``parapath paper --quick`` changes (for tests and smoke runs).
QUICK_SETTINGS = {
    "pareto_pop": 16,
    "pareto_generations": 5,
    "pareto_points": 4,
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
