"""Figures for the demo without pyplot.

A :class:`matplotlib.figure.Figure` made directly is not registered with pyplot: the demo
imports without a display or a GUI backend, draws the same in any thread, and leaves no open
figures behind to close (``savefig`` renders through Agg for PNG files)."""

from __future__ import annotations

from matplotlib.figure import Figure


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], **kwargs):
    """``(figure, axes)`` like ``pyplot.subplots(..., constrained_layout=True)``: one Axes for
    a 1 × 1 grid, else an array of them; ``figsize`` in inches, ``kwargs`` (``sharex``, ...)
    go to :meth:`Figure.subplots`."""
    fig = Figure(figsize=figsize, constrained_layout=True)
    return fig, fig.subplots(nrows, ncols, **kwargs)
