"""The reproduction of the paper: Table 2, Figures 5-10, the Pareto front and a report.

``parapath paper`` runs :func:`reproduce_paper`. Modules: :mod:`.published` (the paper's own
numbers), :mod:`.settings` (:class:`PaperSettings`), :mod:`.pipeline` (the pipeline and
Table 2), :mod:`.report` (figures and ``report.html``). Output formats: ``docs/outputs.md``.
"""

from .pipeline import TABLE2_COLUMNS, PaperRun, case_folder, reproduce_paper
from .published import PAPER_E0, PAPER_T0, PAPER_TABLE2
from .settings import QUICK_SETTINGS, PaperSettings, settings_command

__all__ = [
    "PAPER_E0",
    "PAPER_T0",
    "PAPER_TABLE2",
    "QUICK_SETTINGS",
    "TABLE2_COLUMNS",
    "PaperRun",
    "PaperSettings",
    "case_folder",
    "reproduce_paper",
    "settings_command",
]
