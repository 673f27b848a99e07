"""Moved to :mod:`edmd.demo.study`; this name stays for the code and docs that use it.

Only re-exports: the demo's study figures live in the demo layer (issue 13)."""

from .demo.study import (
    BASE_SEED,
    FIGURE3_CHECKPOINTS,
    GAS_BOX,
    MAX_FRACTION,
    MIN_FIT_SIDE,
    N_SEEDS,
    SIGMA,
    START,
    START_LABEL,
    T0,
    derived_seeds,
    figure1,
    figure5,
    figures2to4,
    study_figures,
)

__all__ = ["BASE_SEED", "FIGURE3_CHECKPOINTS", "GAS_BOX", "MAX_FRACTION", "MIN_FIT_SIDE",
           "N_SEEDS", "SIGMA", "START", "START_LABEL", "T0", "derived_seeds", "figure1",
           "figure5", "figures2to4", "study_figures"]
