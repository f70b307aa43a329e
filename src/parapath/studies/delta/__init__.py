"""The Delta pick-and-place cycle study: ``parapath delta``.

The Adept cycle of ``examples/delta_pick_place.toml`` (out and back over a keep-out box)
solved for a range of weightings, with the energy-versus-cycle-time front, written as one
folder like ``parapath paper``. Modules: :mod:`.settings` (:class:`DeltaStudySettings`, the
cycle's config, the weightings), :mod:`.cases` (one weighting's case, the time-reversal
symmetry, the tables), :mod:`.pipeline` (the solves, the folder), :mod:`.report` (figures and
``report.html``). Output formats: ``docs/outputs.md``; the study: ``docs/delta.md``.
"""

from .cases import (
    CYCLE_COLUMNS,
    DeltaCase,
    DeltaStudyRun,
    case_folder,
    reverse_design,
    reversed_result,
)
from .pipeline import run_delta_study
from .settings import (
    DELTA_CYCLE_CONFIG,
    QUICK_SETTINGS,
    STUDY_WEIGHTS,
    DeltaStudySettings,
    settings_command,
    study_problem,
)

__all__ = [
    "CYCLE_COLUMNS",
    "DELTA_CYCLE_CONFIG",
    "QUICK_SETTINGS",
    "STUDY_WEIGHTS",
    "DeltaCase",
    "DeltaStudyRun",
    "DeltaStudySettings",
    "case_folder",
    "reverse_design",
    "reversed_result",
    "run_delta_study",
    "settings_command",
    "study_problem",
]
