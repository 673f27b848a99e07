"""Rough, spinning particles: translational and rotational temperatures, their ratio and the
Sonine coefficients a2 of both distributions.

Conventions (as everywhere in edmd): k_B = 1; T_tr = Σ m (v − V_cm)² / (d N); T_rot =
Σ I ω² / (f N) with f = 1 rotational degree of freedom per disk (2D: ω is ω_z, arrays (N, 1))
and f = 3 per sphere (3D: arrays (N, 3)); I the moments of inertia (``sim.moments_of_inertia``).
The Sonine coefficient a2 of a distribution of k-component vectors x (here √m v and √I ω) is
a2 = k/(k + 2) ⟨x⁴⟩/⟨x²⟩² − 1 (0 for a Gaussian).

Snapshots: one snapshot is (N, ·); several (S, N, ·) are pooled for a2 and give the mean of
the per-snapshot temperatures with its standard error over snapshots.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import InvalidParameterError
from ..moments import species_of, spin_cumulants
from .result import Result, mean_and_error

__all__ = ["TemperatureRatio", "TwoTemperatures", "temperature_ratio", "two_temperatures"]


def _snapshots(x, name: str, cols=None) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3 or a.shape[1] == 0 or (cols is not None and a.shape[2] not in cols):
        raise InvalidParameterError(
            f"{name} must have shape (N, k) or (S, N, k), got {np.shape(x)}"
        )
    if not np.all(np.isfinite(a)):
        raise InvalidParameterError(f"{name} must be finite")
    return a


def _weights(w, n: int, name: str) -> np.ndarray:
    a = np.asarray(w, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,) or not np.all(a > 0):
        raise InvalidParameterError(f"{name} must be positive, a scalar or shape ({n},)")
    return a


@dataclasses.dataclass
class TwoTemperatures(Result):
    """Translational and rotational temperatures (mean over snapshots, standard error over
    snapshots: NaN for one), their ratio r = T_rot/T_tr (per snapshot, then averaged) and the
    Sonine coefficients a2 of √m (v − V_cm) and √I ω (each snapshot's, averaged: snapshots of
    a cooling gas may differ in temperature). ``a11`` is the velocity–spin correlation
    ⟨m c² I ω²⟩/(⟨m c²⟩⟨I ω²⟩) − 1 (per snapshot, averaged; 0 when speeds and spins are
    independent), the cumulant a₁₁ of the kinetic theory of rough particles (Santos, Kremer &
    dos Santos, Phys. Fluids 23, 030604 (2011)). ``theory_ratio`` a value to compare with (e.g.
    :func:`edmd.analysis.theory.rough_hcs_temperature_ratio`), or None."""

    T_tr: float
    T_tr_err: float
    T_rot: float
    T_rot_err: float
    ratio: float
    ratio_err: float
    a2_tr: float
    a2_rot: float
    snapshots: int
    theory_ratio: float | None = None
    a11: float = math.nan
    #: per species (particles of one mass and one moment of inertia, in the order of
    #: ``species_masses``): T_tr and T_rot averaged over the snapshots, the moments of inertia
    #: and the numbers of particles; None for one species
    species_masses: np.ndarray | None = None
    T_tr_species: np.ndarray | None = None
    T_rot_species: np.ndarray | None = None
    species_inertia: np.ndarray | None = None
    species_counts: np.ndarray | None = None

    def plot(self, ax=None):
        ax = self._axes(ax)
        ax.bar(
            [0, 1],
            [self.T_tr, self.T_rot],
            yerr=[self.T_tr_err, self.T_rot_err],
            color=["C0", "C1"],
        )
        ax.set_xticks([0, 1], ["$T_{tr}$", "$T_{rot}$"])
        ax.set_ylabel("temperature")
        ax.set_title(
            f"$T_{{rot}}/T_{{tr}}$ = {self.ratio:.4g}"
            + ("" if self.theory_ratio is None else f" (theory {self.theory_ratio:.4g})")
        )
        return ax


def two_temperatures(
    velocities, angular_velocities, masses, inertia, theory_ratio: float | None = None
) -> TwoTemperatures:
    """T_tr, T_rot, their ratio and both a2 from one snapshot (N, d) and (N, f) or several
    (S, N, ·) (the centre-of-mass velocity removed from each snapshot); ``masses`` and
    ``inertia`` (the moments of inertia I) scalars or per particle (N,)."""
    v = _snapshots(velocities, "velocities", (2, 3))
    w = _snapshots(angular_velocities, "angular_velocities", (1, 3))
    s, n, d = v.shape
    if w.shape[:2] != (s, n) or w.shape[2] != (1 if d == 2 else 3):
        raise InvalidParameterError(
            f"angular_velocities of shape {np.shape(angular_velocities)} do not go with "
            f"velocities of shape {np.shape(velocities)} (2D: (N, 1) spins, 3D: (N, 3))"
        )
    f = w.shape[2]
    m = _weights(masses, n, "masses")
    inertia = _weights(inertia, n, "inertia")
    vcm = np.einsum("i,sik->sk", m, v) / m.sum()
    tr2 = m[None, :] * np.sum((v - vcm[:, None, :]) ** 2, axis=2)  # m (v − V_cm)², (S, N)
    rot2 = inertia[None, :] * np.sum(w * w, axis=2)  # I ω², (S, N)
    t_tr = tr2.sum(axis=1) / (d * n)
    t_rot = rot2.sum(axis=1) / (f * n)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = t_rot / t_tr
    (T_tr, T_tr_err), (T_rot, T_rot_err), (r, r_err) = map(mean_and_error, (t_tr, t_rot, ratio))
    # each snapshot's cumulants, averaged: snapshots of a cooling gas differ in temperature, and
    # pooled raw they would add the spread of the temperatures to the cumulants
    a2_tr, a2_rot, a11 = (float(np.mean(x)) for x in spin_cumulants(tr2, rot2, d))
    # species: one per distinct (mass, moment of inertia); the centre of mass is the mixture's
    kinds, label, counts = species_of(m, inertia)
    per_species = {}
    if kinds.shape[0] > 1:
        per_species = {
            "species_masses": kinds[:, 0],
            "species_inertia": kinds[:, 1],
            "species_counts": counts,
            "T_tr_species": np.array(
                [
                    tr2[:, label == k].sum(axis=1).mean() / (d * counts[k])
                    for k in range(kinds.shape[0])
                ]
            ),
            "T_rot_species": np.array(
                [
                    rot2[:, label == k].sum(axis=1).mean() / (f * counts[k])
                    for k in range(kinds.shape[0])
                ]
            ),
        }
    return TwoTemperatures(
        T_tr=T_tr,
        T_tr_err=T_tr_err,
        T_rot=T_rot,
        T_rot_err=T_rot_err,
        ratio=r,
        ratio_err=r_err,
        a2_tr=a2_tr,
        a2_rot=a2_rot,
        snapshots=s,
        theory_ratio=theory_ratio,
        a11=a11,
        **per_species,
    )


@dataclasses.dataclass
class TemperatureRatio(Result):
    """r = T_rot/T_tr against collisions per particle c, and its mean over c >= ``c_min``
    with the standard error from ``blocks`` consecutive blocks of samples (successive samples
    are correlated; blocks much longer than the relaxation of r are nearly independent)."""

    c: np.ndarray
    ratio: np.ndarray
    c_min: float
    mean: float
    mean_err: float
    blocks: int
    theory: float | None = None

    def plot(self, ax=None):
        ax = self._axes(ax)
        ax.plot(self.c, self.ratio, "C0-", lw=1, label="simulation")
        sel = self.c >= self.c_min
        if sel.any():
            ax.fill_between(
                self.c[sel],
                self.mean - self.mean_err,
                self.mean + self.mean_err,
                color="C0",
                alpha=0.3,
                label=f"mean {self.mean:.4g}",
            )
        if self.theory is not None:
            ax.axhline(self.theory, color="k", ls="--", lw=1, label="Maxwellian theory")
        ax.set_xlabel("collisions per particle c")
        ax.set_ylabel("$T_{rot}/T_{tr}$")
        ax.legend(frameon=False)
        return ax


def temperature_ratio(
    c, T_tr, T_rot, *, c_min: float = 0.0, blocks: int = 10, theory: float | None = None
) -> TemperatureRatio:
    """The ratio T_rot/T_tr of temperatures sampled at collisions per particle ``c`` (1-D,
    increasing), its mean over c >= ``c_min`` and that mean's block standard error."""
    c, a, b = (np.asarray(x, dtype=float) for x in (c, T_tr, T_rot))
    if c.ndim != 1 or a.shape != c.shape or b.shape != c.shape:
        raise InvalidParameterError("c, T_tr and T_rot must be 1-D arrays of equal length")
    if np.any(a <= 0) or np.any(b < 0):
        raise InvalidParameterError("T_tr must be positive and T_rot non-negative")
    ratio = b / a
    sel = ratio[c >= c_min]
    nb = int(min(blocks, sel.size))
    if nb < 2:
        raise InvalidParameterError(f"need at least 2 samples with c >= c_min = {c_min}")
    means = np.array([x.mean() for x in np.array_split(sel, nb)])
    return TemperatureRatio(
        c=c,
        ratio=ratio,
        c_min=float(c_min),
        mean=float(sel.mean()),
        mean_err=float(means.std(ddof=1) / math.sqrt(nb)),
        blocks=nb,
        theory=theory,
    )
