"""Watch a simulation while it runs: in the browser (``edmd view``) or in a Jupyter notebook.

* ``edmd view CONFIG_OR_RUNDIR [--port P]`` (:func:`edmd.view.launch.view_path`) runs a
  config, or resumes a run directory, and serves a page on 127.0.0.1 that draws the particles
  to scale, coloured by speed, local density or species, with live plots (T against c with
  Haff's law for inelastic runs, the |v|² histogram with its Maxwell–Boltzmann fit, a2) and
  controls (pause/resume, collisions per frame, ε for a new run from the current state,
  snapshot to PNG, stop).
* In a notebook, ``edmd.view(sim)`` (this module is callable; also :func:`show`) returns a
  widget with the same drawing and controls; ``sim.run(...)`` in a later cell updates it.

Needs the optional dependencies ``pip install 'edmd[view]'`` (aiohttp for the server,
anywidget for the widget). Parts: :mod:`~edmd.view.frames` (what is sent),
:mod:`~edmd.view.session` (the simulation driven for viewers), :mod:`~edmd.view.server`
(HTTP and websocket), :mod:`~edmd.view.widget` (the notebook widget),
:mod:`~edmd.view.launch` (the ``edmd view`` command).
"""

from __future__ import annotations

import sys
import types

__all__ = ["ViewSession", "show"]


def show(sim, **options):
    """A notebook widget showing ``sim`` (an :class:`edmd.Simulation`); ``options`` go to
    :class:`edmd.view.widget.SimulationWidget` (``color``, ``collisions_per_frame``,
    ``max_fps``). Display it as the last expression of a cell."""
    from .widget import SimulationWidget

    return SimulationWidget(sim, **options)


def __getattr__(name):
    if name == "ViewSession":
        from .session import ViewSession

        return ViewSession
    raise AttributeError(f"module 'edmd.view' has no attribute {name!r}")


class _CallableModule(types.ModuleType):
    """Lets ``edmd.view(sim)`` mean :func:`show` while ``edmd.view`` stays the package."""

    def __call__(self, sim, **options):
        return show(sim, **options)


sys.modules[__name__].__class__ = _CallableModule
