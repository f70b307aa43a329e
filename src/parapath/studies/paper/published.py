"""The paper's published results (Oliveira et al., Table 2), for comparison only."""

from __future__ import annotations

__all__ = ["PAPER_E0", "PAPER_T0", "PAPER_TABLE2"]

#: The paper's printed Table 2: (w1, w2) -> (f, E, T) at the optimum; E0 = 36.50, T0 = 2.
PAPER_TABLE2 = {
    (0.8, 0.2): (0.81, 23.50, 3.0),
    (0.5, 0.5): (0.98, 35.77, 2.0),
    (0.2, 0.8): (0.81, 71.30, 1.0),
}
PAPER_E0 = 36.50
PAPER_T0 = 2.0
