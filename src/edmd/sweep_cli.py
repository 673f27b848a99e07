"""Moved to :mod:`edmd.sweep.cli`; this name stays for the code that imports it.

Only re-exports: the sweep's commands live in the sweep package (issue 13)."""

from .sweep.cli import EXIT_SIGNAL, sweep_cmd, sweep_report_cmd

__all__ = ["EXIT_SIGNAL", "sweep_cmd", "sweep_report_cmd"]
