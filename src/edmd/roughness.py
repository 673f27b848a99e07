"""Roughness models: what a collision does to the tangential relative velocity at the contact.

A model is a small immutable object with one method, :meth:`RoughnessModel.tangential`, which
gives the coefficient of tangential restitution β of one collision: the tangential part of the
relative velocity of the contact points, g_t, becomes −β g_t (β = −1: smooth, the spins are
never touched; β = 0: the tangential motion of the contact stops; β = +1: perfectly rough, the
tangential motion is reversed and no energy is lost to it). Like the restitution models
(:mod:`edmd.restitution`), it *lowers* itself to the flat array the compiled collision rule
reads (:func:`edmd.engine.collide.collide_rough`).

Rough particles spin: each has an angular velocity ω (ω_z in 2D, three components in 3D) and a
moment of inertia I_i = q m_i (σ_i/2)². The shape factor q belongs to the model
(``inertia``; default: q = 1/2, a uniform disk, in 2D and q = 2/5, a uniform sphere, in 3D),
since only rough collisions ever see it.

Conventions: n = (r_i − r_j)/|r_i − r_j| at contact; the contact point lies at
r_i − (σ_i/2) n; g_c = v_i − v_j − (σ_i/2 ω_i + σ_j/2 ω_j) × n is the relative velocity of
the contact points and g_t = g_c − (g_c·n) n its tangential part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidParameterError, from_tagged_dict

#: Codes shared with the compiled collision rule (``engine/collide.py``): the first entry of
#: the lowered array.
KIND_SMOOTH = 0
KIND_CONSTANT = 1

#: Default shape factor q of I = q m (σ/2)², per dimension: uniform disks and spheres.
DEFAULT_INERTIA = {2: 0.5, 3: 0.4}


def _check_inertia(q) -> float | None:
    if q is None:
        return None
    try:
        q = float(q)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"inertia (q of I = q m (σ/2)²) must be a number, got {q!r}") from None
    # (a body whose mass lies within its radius has q <= 1 in 2D, <= 2/3 in 3D; larger q is
    # allowed as a model of grains with a heavy rim beyond the contact radius)
    if not (q > 0 and math.isfinite(q)):
        raise InvalidParameterError(
            f"inertia (q of I = q m (σ/2)²) must be positive and finite (1/2 a uniform disk, "
            f"2/5 a uniform sphere), got {q!r}")
    return q


class RoughnessModel:
    """Base class. Subclasses implement :meth:`tangential`, :meth:`lower` and :meth:`to_dict`."""

    #: False only for :class:`Smooth`: a run with a rough model carries spins
    rough = True

    def tangential(self, g_normal: float, g_tangential: float) -> float:  # pragma: no cover
        """β of one collision with normal and tangential contact speeds (magnitudes)."""
        raise NotImplementedError

    def shape_factor(self, dim: int) -> float:
        """q of I = q m (σ/2)² in ``dim`` dimensions."""
        return DEFAULT_INERTIA[dim]

    def lower(self, dim: int) -> np.ndarray:  # pragma: no cover - abstract
        """The (3,) float64 array the engine reads: kind, β, q."""
        raise NotImplementedError

    def to_dict(self) -> dict:  # pragma: no cover - abstract
        """A JSON-able description, inverted by :func:`from_dict`."""
        raise NotImplementedError


@dataclass(frozen=True)
class Smooth(RoughnessModel):
    """Smooth particles (β = −1): collisions act along the line of centres only and spins are
    neither stored nor changed. The default; a run with it is the engine without roughness."""

    rough = False

    def tangential(self, g_normal=0.0, g_tangential=0.0):
        return -1.0

    def lower(self, dim):
        return np.array([float(KIND_SMOOTH), -1.0, 0.0])

    def to_dict(self):
        return {"kind": "smooth"}


@dataclass(frozen=True)
class ConstantRoughness(RoughnessModel):
    """A constant coefficient of tangential restitution ``beta`` in [−1, 1] (−1 smooth, +1
    perfectly rough), with moment of inertia I = ``inertia`` × m (σ/2)² (None: 1/2 in 2D, 2/5
    in 3D). A collision loses (1 − ε²) μ g_n²/2 + (1 − β²) μ q/(1 + q) |g_t|²/2 of translational
    plus rotational kinetic energy (:mod:`edmd.engine.collide`)."""

    beta: float = 1.0
    inertia: float | None = None

    def __post_init__(self):
        try:
            beta = float(self.beta)
        except (TypeError, ValueError):
            raise InvalidParameterError(
                f"tangential restitution beta must be a number in [-1, 1], got {self.beta!r}"
            ) from None
        if not (-1.0 <= beta <= 1.0):  # also rejects NaN
            raise InvalidParameterError(
                f"tangential restitution beta must lie in [-1, 1] (-1 smooth, +1 perfectly "
                f"rough), got {beta}")
        object.__setattr__(self, "beta", beta)
        object.__setattr__(self, "inertia", _check_inertia(self.inertia))

    def tangential(self, g_normal=0.0, g_tangential=0.0):
        return self.beta

    def shape_factor(self, dim):
        return DEFAULT_INERTIA[dim] if self.inertia is None else self.inertia

    def lower(self, dim):
        return np.array([float(KIND_CONSTANT), self.beta, self.shape_factor(dim)])

    def to_dict(self):
        return {"kind": "constant", "beta": self.beta, "inertia": self.inertia}


def as_roughness(roughness) -> RoughnessModel:
    """A model from None (:class:`Smooth`), a float β (:class:`ConstantRoughness`) or a model."""
    if roughness is None:
        return Smooth()
    if isinstance(roughness, RoughnessModel):
        return roughness
    if isinstance(roughness, bool):
        raise InvalidParameterError("roughness must be a number in [-1, 1] or a model object, "
                                    "got a bool")
    return ConstantRoughness(roughness)


def from_dict(d: dict | None) -> RoughnessModel:
    """Inverse of ``model.to_dict()`` (None: :class:`Smooth`, what files without roughness
    mean)."""
    if d is None:
        return Smooth()
    return from_tagged_dict(d, "kind", {"smooth": Smooth, "constant": ConstantRoughness},
                            "roughness model")
