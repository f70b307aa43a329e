"""The report's words for how the front was found (``front_name``): both methods."""

from __future__ import annotations

from parapath.studies.paper.report import front_name


def test_continuation_front_is_named_with_its_travel_times():
    settings = {"method": "epsilon-constraint continuation in T", "n_points": 12}
    assert front_name(settings) == "The epsilon-constraint continuation in T (12 travel times)"


def test_nsga2_front_is_named_with_population_and_generations():
    settings = {"method": "NSGA-II (pymoo)", "pop_size": 60, "generations": 80}
    assert front_name(settings) == "NSGA-II (60 x 80)"
