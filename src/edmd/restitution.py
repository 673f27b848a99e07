"""Restitution models: how much of the normal relative velocity survives a collision.

A model is a small immutable object with one method, :meth:`restitution`, which gives the
coefficient of normal restitution ε for one collision. The compiled engine cannot call Python
objects, so each model also *lowers* itself to ``(kind, params)``: an integer code and a float64
array that :func:`edmd.engine.collide.restitution_of` evaluates with the same formula.
Both paths are tested against each other.

Conventions: impact speed ``g`` is the magnitude of the normal relative velocity |(v1 - v2)·ê|
before the collision, in the user's units (length / time); times are simulation time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidParameterError, from_tagged_dict

#: Integer codes shared with the compiled collision rule (``engine/collide.py``).
KIND_CONSTANT = 0
KIND_TC = 1
KIND_VISCOELASTIC = 2

#: Viscoelastic series coefficients (Ramírez, Pöschel, Brilliantov & Schwager,
#: Phys. Rev. E 60, 4465 (1999)): C1 = 1.15344, C2 = (3/5) C1².
C1_VISCOELASTIC = 1.15344
C2_VISCOELASTIC = 0.6 * C1_VISCOELASTIC**2


def _check_eps(eps: float) -> float:
    try:
        eps = float(eps)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"restitution must be a number in [0, 1] or a model object, got {eps!r}"
        ) from None
    if not (0.0 <= eps <= 1.0):  # also rejects NaN
        raise InvalidParameterError(
            f"coefficient of restitution must lie in [0, 1] (1 = elastic), got {eps}"
        )
    return eps


class RestitutionModel:
    """Base class. Subclasses implement :meth:`restitution` and :meth:`lower`."""

    def restitution(self, impact_speed: float, since_last_1: float = math.inf,
                    since_last_2: float = math.inf) -> float:  # pragma: no cover - abstract
        """ε for a collision at normal impact speed ``impact_speed``.

        ``since_last_1``/``since_last_2`` are the times since each partner's previous collision
        (``inf`` if it never collided); only :class:`TC` uses them.
        """
        raise NotImplementedError

    def lower(self) -> tuple[int, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def elastic(self) -> bool:
        """True if every collision conserves energy."""
        return False

    def to_dict(self) -> dict:
        """A JSON-able description, inverted by :func:`from_dict`."""
        raise NotImplementedError  # pragma: no cover


@dataclass(frozen=True)
class Constant(RestitutionModel):
    """A constant coefficient of restitution ``eps`` in [0, 1]; 1 is elastic."""

    eps: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "eps", _check_eps(self.eps))

    def restitution(self, impact_speed, since_last_1=math.inf, since_last_2=math.inf):
        return self.eps

    def lower(self):
        return KIND_CONSTANT, np.array([self.eps, 0.0, 0.0])

    @property
    def elastic(self):
        return self.eps == 1.0

    def to_dict(self):
        return {"model": "constant", "eps": self.eps}


@dataclass(frozen=True)
class TC(RestitutionModel):
    """The TC model (Luding & McNamara, Granular Matter 1, 113 (1998)).

    A collision has restitution ``eps``, except that it is elastic when either partner's
    previous collision happened less than ``tc`` (simulation time units) ago. It removes
    inelastic collapse; ``tc`` of 1e-3–1e-5 of the mean free time leaves dilute dynamics
    unchanged (check that results do not move when ``tc`` is halved).
    """

    eps: float = 1.0
    tc: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "eps", _check_eps(self.eps))
        tc = float(self.tc)
        if not (tc >= 0.0 and math.isfinite(tc)):
            raise InvalidParameterError(f"TC contact duration tc must be finite and >= 0, got {self.tc}")
        object.__setattr__(self, "tc", tc)

    def restitution(self, impact_speed, since_last_1=math.inf, since_last_2=math.inf):
        if since_last_1 < self.tc or since_last_2 < self.tc:
            return 1.0
        return self.eps

    def lower(self):
        return KIND_TC, np.array([self.eps, self.tc, 0.0])

    @property
    def elastic(self):
        return self.eps == 1.0

    def to_dict(self):
        return {"model": "tc", "eps": self.eps, "tc": self.tc}


@dataclass(frozen=True)
class Viscoelastic(RestitutionModel):
    """Viscoelastic particles (Brilliantov, Spahn, Hertzsch & Pöschel, PRE 53, 5382 (1996)).

    ε(g) = 1 − C₁ β g^(1/5) + C₂ β² g^(2/5), with β = A κ^(2/5) (units of (time/length)^(1/5))
    the material's damping constant, C₁ = 1.15344, C₂ = (3/5) C₁² (Ramírez et al., PRE 60,
    4465 (1999)). ε → 1 for slow impacts, so inelastic collapse is suppressed and a freely
    cooling gas cools as T ∝ t^(−5/3) at late times.

    Range of validity: the truncated series holds for small dissipation, x = β g^(1/5) ≪ 1.
    It reaches its minimum ε_min = 1 − C₁²/(4C₂) ≈ 0.583 at x = C₁/(2C₂) and would turn back up
    beyond; edmd keeps ε = ε_min there (never outside [0, 1]) — treat results with impacts in that
    regime as qualitative. It is a 3D contact law; in 2D it is a model choice.
    """

    beta: float = 0.0

    def __post_init__(self):
        beta = float(self.beta)
        if not (beta >= 0.0 and math.isfinite(beta)):
            raise InvalidParameterError(f"viscoelastic damping beta must be finite and >= 0, got {self.beta}")
        object.__setattr__(self, "beta", beta)

    #: the lowest ε the truncated series reaches
    eps_min = 1.0 - C1_VISCOELASTIC**2 / (4.0 * C2_VISCOELASTIC)

    @classmethod
    def from_restitution(cls, eps: float, impact_speed: float) -> "Viscoelastic":
        """The model whose ε equals ``eps`` at normal impact speed ``impact_speed``.

        ``eps`` must lie in (ε_min, 1], ε_min ≈ 0.583, the range the series covers.
        """
        eps = _check_eps(eps)
        if eps <= cls.eps_min:
            raise InvalidParameterError(
                f"the viscoelastic series cannot give eps = {eps}: its minimum is {cls.eps_min:.4f}; "
                "choose eps above that or use Constant/TC"
            )
        if not impact_speed > 0:
            raise InvalidParameterError(f"impact_speed must be > 0, got {impact_speed}")
        # Smaller root of C2 x^2 - C1 x + (1 - eps) = 0: the branch where eps falls with speed.
        disc = C1_VISCOELASTIC**2 - 4.0 * C2_VISCOELASTIC * (1.0 - eps)
        x = (C1_VISCOELASTIC - math.sqrt(disc)) / (2.0 * C2_VISCOELASTIC)
        return cls(beta=x / impact_speed**0.2)

    def restitution(self, impact_speed, since_last_1=math.inf, since_last_2=math.inf):
        x = self.beta * abs(impact_speed) ** 0.2
        x = min(x, C1_VISCOELASTIC / (2.0 * C2_VISCOELASTIC))
        return 1.0 - C1_VISCOELASTIC * x + C2_VISCOELASTIC * x * x

    def lower(self):
        return KIND_VISCOELASTIC, np.array([1.0, 0.0, self.beta])

    @property
    def elastic(self):
        return self.beta == 0.0

    def to_dict(self):
        return {"model": "viscoelastic", "beta": self.beta}


def as_model(restitution) -> RestitutionModel:
    """A model from a float (meaning :class:`Constant`) or a model object."""
    if isinstance(restitution, RestitutionModel):
        return restitution
    if isinstance(restitution, bool):
        raise InvalidParameterError("restitution must be a number in [0, 1] or a model object, got a bool")
    return Constant(restitution)


def from_dict(d: dict) -> RestitutionModel:
    """Inverse of ``model.to_dict()``."""
    return from_tagged_dict(d, "model", {"constant": Constant, "tc": TC,
                                         "viscoelastic": Viscoelastic}, "restitution model")
