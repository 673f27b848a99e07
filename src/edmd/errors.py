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


def positive_finite(x, name: str) -> float:
    """``x`` as a float if it is a positive finite number, else an InvalidParameterError that
    names ``name`` (the one check of every model's positive parameters)."""
    import math

    try:
        x = float(x)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number, got {x!r}") from None
    if not (x > 0 and math.isfinite(x)):
        raise InvalidParameterError(f"{name} must be positive and finite, got {x!r}")
    return x


def from_tagged_dict(d: dict, key: str, classes: dict, what: str):
    """The model object a ``to_dict()`` described: ``d[key]`` names its class in ``classes``,
    the other entries are its parameters; an InvalidParameterError names ``what`` went wrong
    (the one inverse of every model's ``to_dict``)."""
    d = dict(d)
    name = d.pop(key, None)
    if name not in classes:
        raise InvalidParameterError(f"unknown {what} {name!r}; expected one of {sorted(classes)}")
    try:
        return classes[name](**d)
    except TypeError as exc:
        raise InvalidParameterError(f"bad parameters for {what} {name!r}: {exc}") from None


class SimulationError(EdmdError, RuntimeError):
    """A run could not continue."""


class InelasticCollapseError(SimulationError):
    """Collisions piled up at one instant (inelastic collapse, McNamara & Young 1992).

    The run stops instead of hanging. Use ``edmd.restitution.TC`` (Luding & McNamara 1998) or
    ``edmd.restitution.Viscoelastic`` (restitution tends to 1 for slow impacts) to avoid it.
    """
