"""Moved to :mod:`edmd.demo.cooling`; this name stays for the code that uses it.

Only re-exports: the cooling gas figures live in the demo layer (issue 13)."""

from .demo.cooling import (
    DSMC_A2_UNCERTAINTY,
    HAFF_EPS,
    HAFF_ETA,
    HAFF_N,
    a2_figure,
    clustering_figures,
    cooling_figures,
    haff_figures,
    n_for,
)

__all__ = ["DSMC_A2_UNCERTAINTY", "HAFF_EPS", "HAFF_ETA", "HAFF_N", "a2_figure",
           "clustering_figures", "cooling_figures", "haff_figures", "n_for"]
