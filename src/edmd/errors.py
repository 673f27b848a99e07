"""The edmd error hierarchy.

Every error raised for bad input subclasses :class:`ValueError`; every error raised while a run
is under way subclasses :class:`RuntimeError`. Messages say what is wrong and how to fix it.
"""


class EdmdError(Exception):
    """Base class of all edmd errors."""


class InvalidStateError(EdmdError, ValueError):
    """A State could not be built: bad shapes, NaN, overlaps, impossible packing fraction..."""


class InvalidParameterError(EdmdError, ValueError):
    """A model or run parameter is out of range (restitution outside [0, 1], negative time...)."""


class CheckpointError(EdmdError, ValueError):
    """A file is not an edmd checkpoint, is truncated, or has an unknown format version."""


class SimulationError(EdmdError, RuntimeError):
    """A run could not continue."""


class InelasticCollapseError(SimulationError):
    """Collisions piled up at one instant (inelastic collapse, McNamara & Young 1992).

    The run stops instead of hanging. Use ``edmd.restitution.TC`` (Luding & McNamara 1998) or
    ``edmd.restitution.Viscoelastic`` (restitution tends to 1 for slow impacts) to avoid it.
    """
