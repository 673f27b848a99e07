"""Relaxation to the Maxwell–Boltzmann distribution and the thermalization time.

Conventions: k_B = 1; T = Σ m (v − V_cm)²/(d N); collisions per particle c = 2C/N; times in
simulation units (σ √(m/T) for σ = m = T = 1).

Criteria, computed per snapshot from the velocities relative to the centre of mass (reduced
velocities u = √(m/m̄)(v − V_cm) for unequal masses):

* Sonine coefficient a2 = d/(d+2) ⟨u⁴⟩/⟨u²⟩² − 1 (0 for a Maxwellian). With exactly
  conserved energy and zero momentum its equilibrium mean is a2_N = −2/(d(N−1)+2)
  (:func:`theory.sonine_a2_finite_n`), and its per-snapshot standard error for N independent
  velocities is 1.00/√N (2D), 0.73/√N (3D) (VALIDATION.md §2).
* kurtosis of the Cartesian components ⟨u_α⁴⟩/⟨u_α²⟩² (3 for a Gaussian).
* Boltzmann's H relative to its Maxwell–Boltzmann value (see :func:`boltzmann_h`).
* reduced χ² (and p-value) of the MB fit of |v|² (:func:`velocities.fit_maxwell_boltzmann`).

Thermalization, three ways (each a plain function returning a :class:`Result`):

(a) :func:`chi2_thermalization_time` — the study's own definition (Das 2019, §4.1: "the time
    taken for the system to thermalize by observing when the reduced chi-squared becomes nearly
    constant around unity"), made precise: the first sampled c after which the χ² test of the
    Maxwell–Boltzmann fit of |v|² of each snapshot has p-value ≥ ``p_min`` (default 0.01) for
    every sample in the following ``hold`` collisions per particle (default 5). p ≥ p_min is
    the stated band around χ²/ν = 1 (one-sided: only a too-large χ² rejects MB).
(b) :func:`thermalization_time` — the a2 band: the first sampled c after which
    |a2 − a2_N| < k × SE_N for every sample in the following ``hold`` collisions per particle,
    SE_N = 1.00/√N (2D), 0.73/√N (3D), k = 3.
(c) :func:`a2_relaxation_fit` — an N-independent rate: λ in a2(c) − a2_N = A e^(−λ c), fitted
    by least squares over a window of c, per collision per particle, compared with the
    linearised-Boltzmann value :func:`theory.a2_relaxation_rate` (1/2 in 2D, 8/15 in 3D).

(a) and (b) are detection times, and both depend on N: the a2 band narrows as 1/√N, and the
power of the χ² test grows with N (its non-centrality is ∝ N a2² for a distribution whose
deviation from MB is dominated by a2), so from a fixed start both grow like ln N / (2λ)
(≈ ln N collisions per particle in 2D). Only (c) is a property of the gas. At the study's
N = 64 the a2 band (±0.375 at k = 3) nearly contains the equal-speed starting value −0.5.

The criteria and times are pure functions of recorded arrays. :func:`run_relaxation` (and the
studies built on it: :func:`thermalization_study`, :func:`a2_relaxation_runs`,
:func:`thermalization_scaling`) are drivers kept here under their public names: they record
with an observer (:class:`~edmd.observe.VelocitySampler`) and hand the arrays to them.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
from scipy import optimize, special

from ..errors import InvalidParameterError
from ..moments import (
    kinetic_temperature,
    sonine_a2,  # re-exported: the per-snapshot a2 has one owner
)
from ..observe import At, VelocitySampler, run_observed
from ..simulation import Simulation
from ..state import State, per_particle_to_collisions
from . import theory
from .result import Result, mean_and_error
from .velocities import _fit, _reduced_velocities

__all__ = [
    "A2_SE_COEFFICIENT",
    "DEFAULT_HOLD",
    "boltzmann_h",
    "sonine_a2",
    "RelaxationCriteria",
    "relaxation_criteria",
    "ThermalizationTime",
    "thermalization_time",
    "Chi2ThermalizationTime",
    "chi2_thermalization_time",
    "DEFAULT_P_MIN",
    "A2RelaxationRate",
    "a2_relaxation_fit",
    "DEFAULT_FIT_WINDOW",
    "sonine_velocities",
    "a2_relaxation_runs",
    "ThermalizationScaling",
    "thermalization_scaling",
    "ThermalizationStudy",
    "thermalization_study",
    "run_relaxation",
    "DetectionTimeSlope",
    "detection_time_slope",
]

#: Per-snapshot standard error of a2 is A2_SE_COEFFICIENT[d] / √N (VALIDATION.md §2).
A2_SE_COEFFICIENT = {2: 1.00, 3: 0.73}

#: Default number of speed bins and the reduced speed (|u|/√(T/m̄)) covered by them for H.
H_BINS = 40
H_MAX_REDUCED_SPEED = {2: 5.0, 3: 5.5}


def _h_single(u: np.ndarray, m0: float, n_bins: int):
    """H estimate for one snapshot u (N, d). Returns (H, H_MB, ΔH)."""
    n, d = u.shape
    t = m0 * np.sum(u * u) / (d * n)
    w = np.sqrt(np.sum(u * u, axis=1) / (t / m0))  # reduced speeds
    edges = np.linspace(0.0, H_MAX_REDUCED_SPEED[d], n_bins + 1)
    top = max(edges[-1], float(w.max()) * (1 + 1e-12))
    edges[-1] = top
    idx = np.clip(np.searchsorted(edges, w, side="right") - 1, 0, n_bins - 1)
    p = np.bincount(idx, minlength=n_bins) / n
    omega = 2.0 * math.pi ** (d / 2.0) / special.gamma(d / 2.0)  # area of the unit sphere
    vol = omega * np.diff(edges**d) / d  # shell volumes (reduced units)
    # MB probabilities of the same shells, last shell open to infinity
    cdf = special.gammainc(0.5 * d, 0.5 * edges**2)
    cdf[-1] = 1.0
    q = np.diff(cdf)
    nz = p > 0
    h = float(np.sum(p[nz] * np.log(p[nz] / vol[nz])))
    qz = q > 0
    h_mb = float(np.sum(q[qz] * np.log(q[qz] / vol[qz])))
    miller_madow = (nz.sum() - 1) / (2.0 * n)
    return h, h_mb, h - h_mb - miller_madow


def boltzmann_h(velocities, masses=1.0, n_bins: int = H_BINS):
    """Boltzmann's H = ∫ f ln f d^d v of each snapshot, relative to its Maxwell–Boltzmann value.

    Estimator (assumes an isotropic distribution): the reduced speeds w = |u|/√(T̂/m̄) are
    binned in ``n_bins`` equal shells on [0, 5] (2D) / [0, 5.5] (3D) (faster particles go into
    the last shell); f is taken constant in each shell, f_k = P_k / V_k with P_k the fraction of
    particles and V_k the shell volume, so H = Σ_k P_k ln(P_k/V_k). H_MB is the same sum for the
    MB shell probabilities at the same temperature, which cancels the discretisation error of
    the binning. H is in the reduced velocity units (the physical H differs by (d/2) ln(T/m̄),
    which cancels in ΔH).

    ΔH = H − H_MB − (K_occupied − 1)/(2N) ≈ the Kullback–Leibler divergence of the speed
    distribution from MB: ≥ 0 up to noise, → 0 in equilibrium (the Miller–Madow term removes
    the finite-N bias). The equal-speed start puts every particle in one shell, which gives a
    large finite ΔH (bin dependent; the true H is +∞).

    Returns (H, H_MB, ΔH), floats for one snapshot (N, d), (S,) arrays for (S, N, d).
    """
    u, m0 = _reduced_velocities(velocities, masses, True)
    if isinstance(n_bins, bool) or int(n_bins) != n_bins or n_bins < 2:
        raise InvalidParameterError(f"n_bins must be an integer >= 2, got {n_bins!r}")
    out = np.array([_h_single(us, m0, int(n_bins)) for us in u])
    if np.ndim(velocities) == 2:
        return tuple(float(x) for x in out[0])
    return out[:, 0], out[:, 1], out[:, 2]


# ---------------------------------------------------------------------------------------------
# Relaxation criteria
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass
class RelaxationCriteria(Result):
    """Per-snapshot distances from Maxwell–Boltzmann (arrays of length S).

    Fields
    ------
    times, collisions_per_particle : when the snapshots were taken (c = 2C/N).
    n, dim : particles per snapshot and dimension.
    temperature : T̂ of each snapshot.
    a2 : Sonine coefficient; a2_err : its per-snapshot standard error A/√N (A = 1.00 in 2D,
        0.73 in 3D); a2_equilibrium : finite-N equilibrium mean −2/(d(N−1)+2).
    kurtosis : ⟨u_α⁴⟩/⟨u_α²⟩² of the components (3 for a Gaussian); kurtosis_err: √(24/(N d)),
        the standard error for N d independent Gaussian components.
    h, h_equilibrium, delta_h : Boltzmann's H, its binned MB value and ΔH = H − H_MB − bias
        (see :func:`boltzmann_h`), dimensionless.
    reduced_chi2, chi2_p_value : of the MB fit of |v|² of each snapshot; chi2_dof : its ν
        (None in results made before it was stored).
    """

    times: np.ndarray
    collisions_per_particle: np.ndarray
    n: int
    dim: int
    temperature: np.ndarray
    a2: np.ndarray
    a2_err: float
    a2_equilibrium: float
    kurtosis: np.ndarray
    kurtosis_err: float
    h: np.ndarray
    h_equilibrium: np.ndarray
    delta_h: np.ndarray
    reduced_chi2: np.ndarray
    chi2_p_value: np.ndarray
    chi2_dof: np.ndarray | None = None

    def plot(self, ax=None, which: str = "a2", band: float = 3.0):
        """Draw one criterion against collisions per particle: ``which`` = "a2" (with the
        equilibrium band a2_N ± band × a2_err), "kurtosis", "H" (ΔH, log scale) or "chi2"."""
        ax = self._axes(ax)
        c = self.collisions_per_particle
        if which == "a2":
            ax.plot(c, self.a2, "C0.-", ms=3, lw=0.8, label="a2")
            ax.axhspan(
                self.a2_equilibrium - band * self.a2_err,
                self.a2_equilibrium + band * self.a2_err,
                color="0.85",
                label=f"a2_N ± {band:g} × {A2_SE_COEFFICIENT[self.dim]:.2f}/√N",
            )
            ax.axhline(self.a2_equilibrium, color="k", lw=0.6)
            ax.set_ylabel("Sonine coefficient a2")
        elif which == "kurtosis":
            ax.plot(c, self.kurtosis, "C1.-", ms=3, lw=0.8, label="component kurtosis")
            ax.axhline(3.0, color="k", lw=0.6, label="Gaussian: 3")
            ax.set_ylabel("⟨v_α⁴⟩ / ⟨v_α²⟩²")
        elif which == "H":
            ax.semilogy(
                c,
                np.maximum(self.delta_h, 1e-5),
                "C2.-",
                ms=3,
                lw=0.8,
                label="H − H_MB (bias corrected)",
            )
            ax.set_ylabel("ΔH")
        elif which == "chi2":
            ax.semilogy(c, self.reduced_chi2, "C3.-", ms=3, lw=0.8, label="χ²/ν of MB fit")
            ax.axhline(1.0, color="k", lw=0.6)
            ax.set_ylabel("reduced χ²")
        else:
            raise InvalidParameterError(
                f"which must be 'a2', 'kurtosis', 'H' or 'chi2', got {which!r}"
            )
        ax.set_xlabel("collisions per particle c")
        ax.legend(fontsize=7)
        return ax


def _series(x, s, name):
    a = np.asarray(x, dtype=float)
    if a.shape != (s,):
        raise InvalidParameterError(f"{name} must have shape ({s},), got {a.shape}")
    return a


def relaxation_criteria(
    velocities_series,
    times,
    collisions_per_particle,
    masses=1.0,
    *,
    h_bins: int = H_BINS,
    chi2_bins="auto",
    with_chi2: bool = True,
) -> RelaxationCriteria:
    """Distances from Maxwell–Boltzmann of each snapshot of a run.

    Parameters
    ----------
    velocities_series : (S, N, d) velocities at S instants.
    times, collisions_per_particle : (S,) the instants (time and c = 2C/N).
    masses : scalar or (N,).
    h_bins : speed shells for H (see :func:`boltzmann_h`); chi2_bins : bins of the χ² fits.
    with_chi2 : False skips the χ² fits (NaN χ², p and ν = 0): they take most of the time and
        are not needed for a2 (:func:`a2_relaxation_runs`).
    """
    v = np.asarray(velocities_series, dtype=float)
    if v.ndim != 3:
        raise InvalidParameterError(f"velocities_series must have shape (S, N, d), got {v.shape}")
    s, n, d = v.shape
    t = _series(times, s, "times")
    c = _series(collisions_per_particle, s, "collisions_per_particle")
    u, m0 = _reduced_velocities(v, masses, True)
    comp = u.reshape(s, n * d)
    kurt = np.mean(comp**4, axis=1) / np.mean(comp**2, axis=1) ** 2
    hs = np.array([_h_single(us, m0, int(h_bins)) for us in u])
    red = np.empty(s)
    pv = np.empty(s)
    dof = np.zeros(s, dtype=int)
    red[:] = pv[:] = math.nan
    for i in range(s if with_chi2 else 0):
        fit = _fit(u[i : i + 1], m0, "v2", chi2_bins)
        red[i], pv[i], dof[i] = fit.reduced_chi2, fit.p_value, fit.dof
    return RelaxationCriteria(
        times=t,
        collisions_per_particle=c,
        n=int(n),
        dim=int(d),
        temperature=kinetic_temperature(v, masses),
        a2=sonine_a2(v, masses),
        a2_err=A2_SE_COEFFICIENT[d] / math.sqrt(n),
        a2_equilibrium=float(theory.sonine_a2_finite_n(n, d)),
        kurtosis=kurt,
        kurtosis_err=math.sqrt(24.0 / (n * d)),
        h=hs[:, 0],
        h_equilibrium=hs[:, 1],
        delta_h=hs[:, 2],
        reduced_chi2=red,
        chi2_p_value=pv,
        chi2_dof=dof,
    )


def a2_criteria(
    times, collisions_per_particle, temperature, a2, n: int, dim: int
) -> RelaxationCriteria:
    """Relaxation criteria from a2 alone, e.g. the ``a2`` column of a thermo log, for
    :func:`thermalization_time`.

    ``times``, ``collisions_per_particle`` (c = 2C/N), ``temperature`` and ``a2`` are (S,) series
    of one run of ``n`` particles in ``dim`` dimensions. a2_err is the per-sample standard
    error A/√N (:data:`A2_SE_COEFFICIENT`), a2_equilibrium the finite-N mean −2/(d(N−1)+2); the
    criteria a thermo log has no data for (kurtosis, H, χ²) are NaN.
    """
    a2 = np.asarray(a2, dtype=float)
    s = a2.shape[0] if a2.ndim == 1 else -1
    if s < 0:
        raise InvalidParameterError(f"a2 must be a 1-d series, got shape {a2.shape}")
    nan = np.full(s, math.nan)
    return RelaxationCriteria(
        times=_series(times, s, "times"),
        collisions_per_particle=_series(collisions_per_particle, s, "collisions_per_particle"),
        n=int(n),
        dim=int(dim),
        temperature=_series(temperature, s, "temperature"),
        a2=a2,
        a2_err=A2_SE_COEFFICIENT[dim] / math.sqrt(n),
        a2_equilibrium=float(theory.sonine_a2_finite_n(n, dim)),
        kurtosis=nan,
        kurtosis_err=math.nan,
        h=nan,
        h_equilibrium=nan,
        delta_h=nan,
        reduced_chi2=nan,
        chi2_p_value=nan,
    )


# ---------------------------------------------------------------------------------------------
# Thermalization time
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass
class ThermalizationTime(Result):
    """First instant after which a2 stays in its equilibrium band (see
    :func:`thermalization_time`).

    Fields
    ------
    found : False if no sampled instant qualifies (then index = −1 and the times are NaN).
    index : the snapshot index; collisions_per_particle, time : its c and t.
    resolution : c[index] − c[index − 1], the sampling interval (the band was entered somewhere
        in (c[index − 1], c[index]]); 0 if the very first snapshot qualifies.
    hold : the window (collisions per particle) over which a2 had to stay in the band; None
        means "the rest of the record".
    stayed_for : c[−1] − c[index], the record after the instant.
    leaves_later : whether a2 leaves the band again after the hold window (noise excursions in
        equilibrium do happen: ≈ 0.3% of independent samples at k = 3).
    band : k; half_width : k × a2_err (or the given absolute half-width);
    a2_equilibrium : the band centre a2_N.
    criteria : the :class:`RelaxationCriteria` it was computed from.
    """

    found: bool
    index: int
    collisions_per_particle: float
    time: float
    resolution: float
    hold: float | None
    stayed_for: float
    leaves_later: bool
    band: float
    half_width: float
    a2_equilibrium: float
    criteria: RelaxationCriteria

    def plot(self, ax=None):
        """a2 against c with the band and the thermalization instant."""
        ax = self.criteria.plot(ax, which="a2", band=self.half_width / self.criteria.a2_err)
        if self.found:
            ax.axvline(
                self.collisions_per_particle,
                color="C3",
                ls="--",
                lw=1,
                label=f"thermalized at c = {self.collisions_per_particle:.2f}",
            )
            if self.hold is not None:
                ax.axvspan(
                    self.collisions_per_particle,
                    self.collisions_per_particle + self.hold,
                    color="C3",
                    alpha=0.08,
                    label=f"hold {self.hold:g}",
                )
            ax.legend(fontsize=7)
        return ax


#: Default hold window of :func:`thermalization_time`, collisions per particle (≈ 2.5 e-folding
#: times of a2 in 2D and 3D).
DEFAULT_HOLD = 5.0


def thermalization_time(
    criteria: RelaxationCriteria,
    band: float = 3.0,
    *,
    hold: float | None = DEFAULT_HOLD,
    half_width: float | None = None,
) -> ThermalizationTime:
    """Thermalization time (criterion (b)): the first sampled instant after which a2 enters
    and stays within its equilibrium band |a2 − a2_N| < k × SE_N.

    This is a detection time that depends on N: the band narrows as 1/√N, so the same
    relaxation is declared finished later in a larger system (measured in 2D at η = 0.2 from
    an equal-speed start, k = 3, hold 5, mean ± SE over 8 seeds (5 at 10^4): c_th = 1.06 ± 0.11,
    3.36 ± 0.14, 4.94 ± 0.29, 8.15 ± 0.26 for N = 64, 300, 1000, 10^4), and at N = 64
    the 3-SE band (±0.375) nearly contains the starting a2 = −0.5. For a property of the gas
    use the rate :func:`a2_relaxation_fit`.

    a2_N = −2/(d(N−1)+2) is the finite-N equilibrium mean and SE_N = 1.00/√N (2D), 0.73/√N
    (3D) the per-snapshot standard error of a2 (VALIDATION.md §2). ``band`` is k (default
    k = 3); ``half_width`` overrides k × SE_N with an absolute half-width.

    "Stays" means: every sample in [c, c + hold] is inside the band, with ``hold`` in collisions
    per particle (default 5, about 2.5 e-folding times of a2, so that a2 still drifting in near
    the band edge is not mistaken for equilibrium), and the record must cover the whole window.
    ``hold=None`` demands the band for the entire rest of the record instead; that variant
    depends on the record length — in equilibrium a2 leaves a 3-SE band now and then (its
    fluctuations are correlated over several collisions per particle), so a long enough record
    always contains an excursion and the result then grows with the duration. With a finite
    hold the definition does not depend on the record length.

    Other caveats: the result depends on N (the band narrows as 1/√N, so from an equal-speed
    start, a2 decaying as e^(−c/2) in 2D, it grows like ln N / 2 per e-fold); the sampling
    interval limits the resolution (``resolution``).
    """
    if not isinstance(criteria, RelaxationCriteria):
        raise InvalidParameterError("thermalization_time needs a RelaxationCriteria result")
    if half_width is None:
        if not (band > 0 and math.isfinite(band)):
            raise InvalidParameterError(f"band must be positive, got {band!r}")
        hw = band * criteria.a2_err
    else:
        if not (half_width > 0 and math.isfinite(half_width)):
            raise InvalidParameterError(f"half_width must be positive, got {half_width!r}")
        hw = float(half_width)
        band = hw / criteria.a2_err
    _check_hold(hold)
    inside = np.abs(criteria.a2 - criteria.a2_equilibrium) < hw
    c, t = criteria.collisions_per_particle, criteria.times
    return ThermalizationTime(
        **_held_instant(inside, c, t, hold),
        band=float(band),
        half_width=float(hw),
        a2_equilibrium=criteria.a2_equilibrium,
        criteria=criteria,
    )


def _first_held(inside: np.ndarray, c: np.ndarray, hold: float | None):
    """First index i with inside[j] for every sample j with c[i] ≤ c[j] ≤ c[i] + hold (the
    record must cover the window; ``hold=None``: every later sample). Returns (i, leaves_later)
    with i = −1 if there is none; leaves_later: an outside sample after the window."""
    s = c.size
    cum_out = np.concatenate([[0], np.cumsum(~inside)])  # outside samples before index i
    if hold is None:
        end = np.full(s, s)
        covered = np.ones(s, bool)
    else:
        tol = 1e-9 * max(1.0, abs(float(c[-1])))
        end = np.searchsorted(c, c + hold + tol, side="right")
        covered = c[-1] + tol >= c + hold
    ok = inside & covered & (cum_out[end] - cum_out[np.arange(s)] == 0)
    good = np.flatnonzero(ok)
    if good.size == 0:
        return -1, False
    idx = int(good[0])
    return idx, bool(cum_out[s] - cum_out[end[idx]] > 0)


def _held_instant(inside: np.ndarray, c: np.ndarray, t: np.ndarray, hold: float | None) -> dict:
    """The fields that :class:`ThermalizationTime` and :class:`Chi2ThermalizationTime` share:
    the first instant of :func:`_first_held` (found, index, its c and t, the resolution), the
    hold, how long the record goes on after it and whether the criterion fails again later.
    Nothing found: index −1, NaN times and resolution, 0 stayed_for."""
    idx, leaves = _first_held(inside, c, hold)
    if idx < 0:
        return dict(
            found=False,
            index=-1,
            collisions_per_particle=math.nan,
            time=math.nan,
            resolution=math.nan,
            hold=hold,
            stayed_for=0.0,
            leaves_later=False,
        )
    return dict(
        found=True,
        index=idx,
        collisions_per_particle=float(c[idx]),
        time=float(t[idx]),
        resolution=float(c[idx] - c[idx - 1]) if idx > 0 else 0.0,
        hold=hold,
        stayed_for=float(c[-1] - c[idx]),
        leaves_later=leaves,
    )


def _check_hold(hold):
    if hold is not None and not (hold >= 0 and math.isfinite(hold)):
        raise InvalidParameterError(
            f"hold must be >= 0 (collisions per particle) or None, got {hold!r}"
        )


#: Default p-value threshold of :func:`chi2_thermalization_time`.
DEFAULT_P_MIN = 0.01


@dataclasses.dataclass
class Chi2ThermalizationTime(Result):
    """The study's thermalization time: the first instant after which the χ² test of the
    Maxwell–Boltzmann fit stays passed (see :func:`chi2_thermalization_time`).

    Fields
    ------
    found : False if no sampled instant qualifies (then index = −1 and the times are NaN).
    index : the snapshot index; collisions_per_particle, time : its c and t.
    resolution : c[index] − c[index − 1] (0 if the first snapshot qualifies).
    p_min : the p-value threshold; reduced_chi2_max : the reduced χ² that corresponds to it
        at the median number of degrees of freedom of the snapshots (for the plot).
    hold : the window (collisions per particle) over which p ≥ p_min had to hold (None: the
        rest of the record); stayed_for : c[−1] − c[index].
    leaves_later : whether p falls below p_min again after the hold window (in equilibrium a
        fraction ≈ p_min of independent snapshots does).
    n : particles per snapshot (the test's power, hence the result, grows with N).
    criteria : the :class:`RelaxationCriteria` it was computed from.
    """

    found: bool
    index: int
    collisions_per_particle: float
    time: float
    resolution: float
    p_min: float
    reduced_chi2_max: float
    hold: float | None
    stayed_for: float
    leaves_later: bool
    n: int
    criteria: RelaxationCriteria

    def plot(self, ax=None):
        """Reduced χ² of the MB fit against c, the acceptance line and the instant."""
        ax = self.criteria.plot(ax, which="chi2")
        if math.isfinite(self.reduced_chi2_max):
            ax.axhline(
                self.reduced_chi2_max,
                color="C3",
                ls=":",
                lw=1,
                label=f"p = {self.p_min:g} (χ²/ν = {self.reduced_chi2_max:.2f})",
            )
        if self.found:
            ax.axvline(
                self.collisions_per_particle,
                color="C3",
                ls="--",
                lw=1,
                label=f"χ² thermalized at c = {self.collisions_per_particle:.2f}",
            )
        hold = "rest of record" if self.hold is None else f"{self.hold:g} coll./particle"
        ax.set_title(f"study's criterion: p ≥ {self.p_min:g} held {hold}, N = {self.n}", fontsize=8)
        ax.legend(fontsize=7)
        return ax


def chi2_thermalization_time(
    criteria: RelaxationCriteria, p_min: float = DEFAULT_P_MIN, *, hold: float | None = DEFAULT_HOLD
) -> Chi2ThermalizationTime:
    """Thermalization time as the study defines it: when the reduced χ² of the MB fit settles
    around 1.

    Definition: the first sampled instant c after which every snapshot in [c, c + ``hold``]
    (collisions per particle; default 5, the record must cover the window; ``hold=None``: the
    rest of the record) passes the χ² test of its Maxwell–Boltzmann fit of |v|² at level
    ``p_min`` (p-value ≥ p_min, default 0.01; :func:`velocities.fit_maxwell_boltzmann`: bins
    with expected counts ≥ 5, ν = K − 2). p ≥ p_min is the stated band "χ²/ν consistent with
    1" (χ²/ν below the (1 − p_min) quantile of χ²_ν/ν; only the upper side can reject MB).

    Caveats: the test's power grows with N (a deviation a2 is detected once N a2² is large), so
    the result grows like ln N / (2λ) from a fixed start — a detection time, not a property of
    the gas; compare :func:`a2_relaxation_fit`. Measured in 2D at η = 0.2 from an equal-speed
    start (defaults, 8 seeds, 5 at 10^4): c_th = 3.4 ± 0.7, 4.5 ± 0.5, 4.9 ± 0.3, 7.6 ± 0.6 for
    N = 64, 300, 1000, 10^4. In equilibrium a fraction ≈ p_min of
    independent snapshots fails, so a long hold with many samples can push the instant later by
    noise (``leaves_later`` reports excursions after the window). Snapshots with too few
    occupied bins for a test (NaN p) count as failing.
    """
    if not isinstance(criteria, RelaxationCriteria):
        raise InvalidParameterError("chi2_thermalization_time needs a RelaxationCriteria result")
    if not (0.0 < p_min < 1.0):
        raise InvalidParameterError(f"p_min must be in (0, 1), got {p_min!r}")
    _check_hold(hold)
    from scipy import stats

    p = criteria.chi2_p_value
    inside = np.isfinite(p) & (p >= p_min)
    c, t = criteria.collisions_per_particle, criteria.times
    red_max = math.nan
    if criteria.chi2_dof is not None:
        nus = np.asarray(criteria.chi2_dof)
        nus = nus[nus >= 1]
        if nus.size:
            nu = int(np.median(nus))
            red_max = float(stats.chi2.isf(p_min, nu) / nu)
    return Chi2ThermalizationTime(
        **_held_instant(inside, c, t, hold),
        p_min=float(p_min),
        reduced_chi2_max=red_max,
        n=criteria.n,
        criteria=criteria,
    )


#: Default fit window of :func:`a2_relaxation_fit` in collisions per particle, for a start
#: from a small first-Sonine perturbation (:func:`sonine_velocities`, a2 ≈ 0.15): 1.5 e-folding
#: times, while a2 − a2_N is still well above the noise for N ≳ 10^4.
DEFAULT_FIT_WINDOW = (0.0, 3.0)


@dataclasses.dataclass
class A2RelaxationRate(Result):
    """Relaxation rate of a2 per collision per particle (see :func:`a2_relaxation_fit`).

    Fields
    ------
    rate, rate_err : λ in a2 − a2_N ∝ e^(−λ c) (per collision per particle), fitted to the
        run-averaged a2, and its standard error; efolding, efolding_err : 1/λ in collisions
        per particle.
    theory_rate : the linearised-Boltzmann value :func:`theory.a2_relaxation_rate`;
    deviation_sigma : (rate − theory_rate)/rate_err.
    per_run_rate, per_run_rate_err : the fit of each run alone (noisy, and biased when one
        run's noise is comparable to a2); amplitude : B of the pooled fit (a2 − a2_N at c_min).
    n_runs, n, dim : runs (seeds) pooled, particles per run, dimension.
    window : (c_min, c_max) of the fit; error_method : "jackknife" (leave-one-run-out over
        the runs) or "fit" (one run: least-squares error inflated for the correlation of the
        snapshots).
    collisions_per_particle, mean_a2, mean_a2_err : the run-averaged curve (for the plot),
        a2_equilibrium : a2_N.
    """

    rate: float
    rate_err: float
    efolding: float
    efolding_err: float
    theory_rate: float
    deviation_sigma: float
    per_run_rate: np.ndarray
    per_run_rate_err: np.ndarray
    amplitude: float
    n_runs: int
    n: int
    dim: int
    window: tuple
    error_method: str
    collisions_per_particle: np.ndarray
    mean_a2: np.ndarray
    mean_a2_err: np.ndarray
    a2_equilibrium: float

    def plot(self, ax=None):
        """|a2 − a2_N| (run average) on a log scale against c, with the fit and the theory
        slope through the same point."""
        ax = self._axes(ax)
        c = self.collisions_per_particle
        y = np.abs(self.mean_a2 - self.a2_equilibrium)
        ax.errorbar(
            c,
            y,
            self.mean_a2_err,
            fmt="C0.",
            ms=3,
            lw=0.6,
            capsize=0,
            label=f"|a2 − a2_N|, mean of {self.n_runs} run(s)",
        )
        c0, c1 = self.window
        cc = np.linspace(c0, c1, 50)
        a0 = abs(float(self.amplitude))
        ax.semilogy(
            cc,
            a0 * np.exp(-self.rate * (cc - c0)),
            "C3-",
            lw=1.2,
            label=f"fit λ = {self.rate:.3f} ± {self.rate_err:.3f}",
        )
        ax.semilogy(
            cc,
            a0 * np.exp(-self.theory_rate * (cc - c0)),
            "k--",
            lw=1,
            label=f"linearised Boltzmann λ = {self.theory_rate:.3f}",
        )
        ax.axhline(
            A2_SE_COEFFICIENT[self.dim] / math.sqrt(self.n),
            color="0.6",
            lw=0.8,
            ls=":",
            label="one-snapshot SE of a2",
        )
        ax.set_ylim(bottom=max(1e-4, 0.3 * float(np.nanmin(y[y > 0])) if np.any(y > 0) else 1e-4))
        ax.set_xlabel("collisions per particle c")
        ax.set_ylabel("|a2 − a2_N|")
        ax.set_title(
            f"{self.dim}D, N = {self.n}: a2 relaxation rate (fit on c ∈ [{c0:g}, {c1:g}])",
            fontsize=8,
        )
        ax.legend(fontsize=7)
        return ax


def _fit_rate(c, y, sigma, lam0):
    """Least-squares fit y = B e^(−λ (c − c[0])) with constant σ; returns (λ, σ_λ, B)."""
    b0 = float(y[0]) if y[0] != 0 else -1e-3

    def model(x, b, lam):
        return b * np.exp(-lam * (x - c[0]))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optimize.OptimizeWarning)
        try:
            (b, lam), cov = optimize.curve_fit(
                model,
                c,
                y,
                p0=(b0, lam0),
                sigma=np.full(c.size, sigma),
                absolute_sigma=True,
                maxfev=20000,
            )
        except RuntimeError:  # pragma: no cover - pathological data
            return math.nan, math.nan, math.nan
    err = math.sqrt(cov[1, 1]) if np.isfinite(cov[1, 1]) else math.nan
    return float(lam), float(err), float(b)


def _ar1_inflation(resid: np.ndarray) -> float:
    """√((1 + ρ)/(1 − ρ)) with ρ the lag-1 autocorrelation of the residuals (clipped to
    [0, 0.95]): the factor by which correlated noise (AR(1)) widens a least-squares error."""
    r = resid[np.isfinite(resid)]
    if r.size < 3 or not np.any(r):
        return 1.0
    rho = float(np.sum(r[1:] * r[:-1]) / np.sum(r * r))
    rho = min(max(rho, 0.0), 0.95)
    return math.sqrt((1 + rho) / (1 - rho))


def a2_relaxation_fit(criteria, window: tuple = DEFAULT_FIT_WINDOW) -> A2RelaxationRate:
    """N-independent relaxation rate of a2, fitted, against linearised Boltzmann.

    Definition: least squares of a2(c) − a2_N = B e^(−λ (c − c_min)), a2 averaged over the
    runs, over the snapshots with c_min ≤ c ≤ c_max (``window``, collisions per particle,
    default (0, 3)), every snapshot weighted by its standard error A_d/√(N × runs). λ is a
    rate per collision per particle; it does not depend on N (unlike
    :func:`thermalization_time` and :func:`chi2_thermalization_time`), and the linearised
    Boltzmann equation (first Sonine
    approximation) gives λ = 4(d − 1)/(d(d + 2)) = 1/2 in 2D, 8/15 in 3D
    (:func:`theory.a2_relaxation_rate`). Start the window where |a2| ≲ 0.1: from an
    equal-speed start (a2 = −2/(d+2)) the early decay is nonlinear and slower.

    ``criteria`` : one :class:`RelaxationCriteria` or a list of them (independent runs with the
    same N, sampled at the same c, e.g. seeds); several runs are averaged first and the mean
    curve is fitted (fitting each noisy run and averaging λ is biased at small N). Error: with
    ≥ 2 runs the jackknife over runs (leave one run out, refit);
    with one run the least-squares error (weights A_d/√N) multiplied by √((1 + ρ)/(1 − ρ)),
    ρ the lag-1 autocorrelation of the fit residuals (successive snapshots share most of their
    velocities, so their a2 noise is correlated).

    Which start tests the theory: the linearised value is the exact initial slope from a pure
    first-Sonine perturbation f = φ(1 + a2 S2) with small a2 (:func:`sonine_velocities`; fit
    window from c = 0), and it is the first-Sonine (Rayleigh-quotient) estimate of the slowest
    isotropic mode, so an upper bound on the late-time rate. From the strongly non-Maxwellian
    equal-speed start the decay is slower (measured 0.40 ± 0.02 over c ∈ [4, 12] in 2D,
    N = 10^4, η = 0.1, 8 seeds; the a2(c) curve matches the homogeneous-DSMC sequence −0.26,
    −0.12, −0.05, −0.02 at c = 2, 4, 6, 8 of VALIDATION.md §2): an effective rate of the
    nonlinear relaxation, not the linearised one.
    """
    crits = [criteria] if isinstance(criteria, RelaxationCriteria) else list(criteria)
    if not crits or not all(isinstance(cr, RelaxationCriteria) for cr in crits):
        raise InvalidParameterError("a2_relaxation_fit needs RelaxationCriteria results")
    n, d = crits[0].n, crits[0].dim
    if any(cr.n != n or cr.dim != d for cr in crits):
        raise InvalidParameterError("all runs must have the same N and dimension")
    c_min, c_max = (float(w) for w in window)
    if not (0 <= c_min < c_max):
        raise InvalidParameterError(
            f"window must be (c_min, c_max) with 0 <= c_min < c_max, got {window!r}"
        )
    lam_th = float(theory.a2_relaxation_rate(d))
    c0 = crits[0].collisions_per_particle
    if any(
        cr.collisions_per_particle.shape != c0.shape
        or not np.allclose(cr.collisions_per_particle, c0)
        for cr in crits
    ):
        raise InvalidParameterError("all runs must be sampled at the same c")
    sel = (c0 >= c_min - 1e-9) & (c0 <= c_max + 1e-9)
    if sel.sum() < 3:
        raise InvalidParameterError(
            f"fewer than 3 snapshots in the window {window!r} (record up to c = {c0[-1]:g})"
        )
    cs = c0[sel]
    ys = np.array([cr.a2[sel] - cr.a2_equilibrium for cr in crits])  # (k, m)
    k = len(crits)
    se = crits[0].a2_err

    def fit(y, sig):
        lam, err, b = _fit_rate(cs, y, sig, lam_th)
        if math.isfinite(lam):
            err *= _ar1_inflation(y - b * np.exp(-lam * (cs - cs[0])))
        return lam, err, b

    per = np.array([fit(y, se) for y in ys])
    rate, fit_err, amp = fit(ys.mean(axis=0), se / math.sqrt(k))
    if k >= 2:
        total = ys.sum(axis=0)
        jack = np.array([fit((total - y) / (k - 1), se / math.sqrt(k - 1))[0] for y in ys])
        jack = jack[np.isfinite(jack)]
        rate_err = float(math.sqrt((jack.size - 1) / jack.size * np.sum((jack - jack.mean()) ** 2)))
        method = "jackknife"
    else:
        rate_err, method = fit_err, "fit"
    mean_a2 = np.mean([cr.a2 for cr in crits], axis=0)
    mean_err = np.full(c0.size, se / math.sqrt(k))
    return A2RelaxationRate(
        rate=rate,
        rate_err=rate_err,
        efolding=1.0 / rate if rate else math.inf,
        efolding_err=rate_err / rate**2 if rate else math.nan,
        theory_rate=lam_th,
        deviation_sigma=(rate - lam_th) / rate_err if rate_err > 0 else math.nan,
        per_run_rate=per[:, 0],
        per_run_rate_err=per[:, 1],
        amplitude=float(amp),
        n_runs=len(crits),
        n=int(n),
        dim=int(d),
        window=(c_min, c_max),
        error_method=method,
        collisions_per_particle=c0,
        mean_a2=mean_a2,
        mean_a2_err=mean_err,
        a2_equilibrium=crits[0].a2_equilibrium,
    )


# ---------------------------------------------------------------------------------------------
# Study over packing fractions
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass
class ThermalizationStudy(Result):
    """Thermalization time from an equal-speed start against packing fraction.

    Arrays are per packing fraction; "mean ± err" is over the seeds that thermalized within the
    record (err = sample std/√n_found, NaN for fewer than two).

    Fields
    ------
    thermalization_collisions (± err) : in collisions per particle c = 2C/N.
    thermalization_time (± err) : in time units σ √(m/T).
    enskog_mean_free_time : 1/ω_E (:func:`theory.mean_free_time` at the actual η and T).
    measured_mean_free_time : N t / (2 C) over the whole records (mean over seeds).
    ratio_to_enskog (± err) : thermalization_time / enskog_mean_free_time (≈ the number of
        collisions per particle if the collision rate is Enskog's; expected roughly constant).
    per_seed_collisions, per_seed_time : (n_eta, n_seeds), NaN where not found.
    band, hold : the k and hold window passed to :func:`thermalization_time`.
    criteria : the RelaxationCriteria of every run if ``keep_criteria`` was set, else None.
    chi2_collisions (± err), n_found_chi2 : criterion (a), :func:`chi2_thermalization_time`
        with ``p_min`` on the same runs (collisions per particle).
    rate (± err), rate_n, rate_seeds, theory_rate : criterion (c), the N-independent a2
        relaxation rate (:func:`a2_relaxation_runs`, first-Sonine start, N = rate_n) per
        collision per particle, and linearised Boltzmann; None if ``rate_n`` was not given.

    The thermalization times (a) and (b) are detection times and depend on N (they grow like
    ln N); the rate (c) is the property of the gas.
    """

    packing_fractions: np.ndarray
    n: int
    dim: int
    seeds: list
    temperature: float
    sample_every: float
    duration: float
    band: float
    hold: float | None
    n_found: np.ndarray
    thermalization_collisions: np.ndarray
    thermalization_collisions_err: np.ndarray
    thermalization_time: np.ndarray
    thermalization_time_err: np.ndarray
    enskog_mean_free_time: np.ndarray
    measured_mean_free_time: np.ndarray
    ratio_to_enskog: np.ndarray
    ratio_to_enskog_err: np.ndarray
    per_seed_collisions: np.ndarray
    per_seed_time: np.ndarray
    criteria: list | None = None
    p_min: float = DEFAULT_P_MIN
    chi2_collisions: np.ndarray | None = None
    chi2_collisions_err: np.ndarray | None = None
    n_found_chi2: np.ndarray | None = None
    rate: np.ndarray | None = None
    rate_err: np.ndarray | None = None
    rate_n: int | None = None
    rate_seeds: list | None = None
    theory_rate: float | None = None

    def plot_rate(self, ax=None):
        """The headline: the a2 relaxation rate (c) per collision per particle against η, with
        the linearised-Boltzmann value."""
        ax = self._axes(ax)
        if self.rate is None:
            raise InvalidParameterError("no rate: run thermalization_study with rate_n")
        eta = self.packing_fractions
        ax.errorbar(
            eta,
            self.rate,
            self.rate_err,
            fmt="D-",
            color="C2",
            capsize=3,
            label=f"fitted λ, N = {self.rate_n}; error bars: jackknife over "
            f"{len(self.rate_seeds)} seeds",
        )
        ax.axhline(
            self.theory_rate,
            color="k",
            ls="--",
            lw=1,
            label=f"linearised Boltzmann {self.theory_rate:.3f}",
        )
        ax.set_xlabel("packing fraction η")
        ax.set_ylabel("a2 relaxation rate λ per collision per particle")
        ax.set_ylim(0, 1.5 * self.theory_rate)
        ax.set_title(
            f"(c) N-independent: a2 − a2_N ∝ e^(−λc), {self.dim}D, first-Sonine start", fontsize=8
        )
        ax.legend(fontsize=7)
        return ax

    def plot(self, ax=None):
        """Thermalization times (a) χ² and (b) a2 band in collisions per particle, and (b) in
        Enskog mean free times, against η (N stated in the title)."""
        ax = self._axes(ax)
        eta = self.packing_fractions
        if self.chi2_collisions is not None:
            ax.errorbar(
                eta,
                self.chi2_collisions,
                self.chi2_collisions_err,
                fmt="^-",
                capsize=3,
                color="C1",
                label=f"(a) study: χ² p ≥ {self.p_min:g}, c_th",
            )
        ax.errorbar(
            eta,
            self.thermalization_collisions,
            self.thermalization_collisions_err,
            fmt="o-",
            capsize=3,
            color="C0",
            label=f"(b) |a2 − a2_N| < {self.band:g} SE, c_th",
        )
        ax.errorbar(
            eta,
            self.ratio_to_enskog,
            self.ratio_to_enskog_err,
            fmt="s:",
            capsize=3,
            color="C0",
            mfc="none",
            label="(b) in Enskog mean free times t_th/t_E",
        )
        ax.set_xlabel("packing fraction η")
        ax.set_ylabel("c_th [collisions per particle];  t_th / t_E")
        ax.set_ylim(bottom=0)
        hold = "rest of record" if self.hold is None else f"{self.hold:g} coll./particle"
        ax.set_title(
            f"detection times at N = {self.n} (grow with N), {self.dim}D, equal-speed "
            f"start, hold {hold}",
            fontsize=8,
        )
        ax.legend(fontsize=7)
        return ax


def run_relaxation(state, *, sample_every: float = 0.25, duration: float = 30.0, restitution=1.0):
    """Run a Simulation of ``state`` for ``duration`` collisions per particle, recording the
    velocities every ``sample_every`` collisions per particle (and at the start; the last
    sample is at the end of the run even if it falls between two periods).

    A driver, kept here under its name for users and the demo: the recording is a
    :class:`~edmd.observe.VelocitySampler` at those collision counts, the analysis of the
    arrays it returns is the pure :func:`relaxation_criteria` (and what builds on it).

    Returns (velocities (S, N, d), times (S,), collisions_per_particle (S,), simulation)."""
    sim = Simulation(state, restitution=restitution)
    n = state.n
    step = per_particle_to_collisions(sample_every, n)
    total = per_particle_to_collisions(duration, n)
    if step < 1:
        raise InvalidParameterError(
            f"sample_every = {sample_every!r} is less than one collision for N = {n}"
        )
    sampler = VelocitySampler(At([*range(0, total, step), total]))
    run_observed(sim, [sampler], total)
    c = 2.0 * sampler.collision_counts / n  # as Simulation.collisions_per_particle
    return sampler.velocities, sampler.times, c, sim


def thermalization_study(
    packing_fractions,
    n: int,
    dim: int,
    seeds,
    *,
    temperature: float = 1.0,
    sample_every: float = 0.25,
    duration: float = 30.0,
    band: float = 3.0,
    hold: float | None = DEFAULT_HOLD,
    keep_criteria: bool = False,
    p_min: float = DEFAULT_P_MIN,
    rate_n: int | None = None,
    rate_seeds=None,
) -> ThermalizationStudy:
    """Thermalization time against packing fraction from edmd runs.

    For every packing fraction η and seed: ``State.random(n, dim, packing_fraction=η,
    seed=seed, velocity_distribution="equal_speed", temperature=temperature)`` (all speeds
    equal, a2 = −2/(d+2)), elastic dynamics for ``duration`` collisions per particle with the
    velocities recorded every ``sample_every`` collisions per particle, then
    :func:`relaxation_criteria` and :func:`thermalization_time` with ``band`` and ``hold`` (the
    record must extend at least ``hold`` beyond the thermalization instant: keep
    ``duration`` ≳ 2–3 × the expected time + hold). Equal masses and diameters (σ = m = 1).

    Returns the mean ± standard error over seeds of the thermalization time in collisions per
    particle and in time, with the Enskog mean free time for comparison (t_th/t_E should be
    roughly independent of η: a2 relaxes at a rate fixed per collision). The same runs give
    the study's χ² time (:func:`chi2_thermalization_time` with ``p_min``). Both depend on N.
    With ``rate_n`` also the N-independent rate (c) at every η from
    :func:`a2_relaxation_runs` with N = ``rate_n`` over ``rate_seeds`` (default ``seeds``).
    """
    etas = np.atleast_1d(np.asarray(packing_fractions, dtype=float))
    seeds = list(seeds)
    if not seeds:
        raise InvalidParameterError("seeds must not be empty")
    if not (sample_every > 0 and duration > sample_every):
        raise InvalidParameterError("need 0 < sample_every < duration")
    ne, ns = etas.size, len(seeds)
    pc = np.full((ne, ns), math.nan)
    pa = np.full((ne, ns), math.nan)
    pt = np.full((ne, ns), math.nan)
    mft = np.full((ne, ns), math.nan)
    te = np.empty(ne)
    crit: list | None = [] if keep_criteria else None
    for i, eta in enumerate(etas):
        row = []
        eta_actual = []
        for j, seed in enumerate(seeds):
            st = State.random(
                n,
                dim,
                packing_fraction=float(eta),
                seed=seed,
                velocity_distribution="equal_speed",
                temperature=temperature,
            )
            eta_actual.append(st.packing_fraction)
            v, t, c, sim = run_relaxation(st, sample_every=sample_every, duration=duration)
            cr = relaxation_criteria(v, t, c)
            th = thermalization_time(cr, band, hold=hold)
            if th.found:
                pc[i, j], pt[i, j] = th.collisions_per_particle, th.time
            pa[i, j] = chi2_thermalization_time(cr, p_min, hold=hold).collisions_per_particle
            mft[i, j] = sim.time * n / (2.0 * sim.collisions)
            if keep_criteria:
                row.append(cr)
        if crit is not None:
            crit.append(row)
        te[i] = theory.mean_free_time(float(np.mean(eta_actual)), temperature, 1.0, 1.0, dim=dim)
    mc = np.array([mean_and_error(r) for r in pc])
    mt = np.array([mean_and_error(r) for r in pt])
    ma = np.array([mean_and_error(r) for r in pa])
    rate = rate_err = None
    if rate_n is not None:
        rseeds = seeds if rate_seeds is None else list(rate_seeds)
        fits = [a2_relaxation_runs(int(rate_n), dim, float(eta), rseeds) for eta in etas]
        rate = np.array([f.rate for f in fits])
        rate_err = np.array([f.rate_err for f in fits])
    return ThermalizationStudy(
        packing_fractions=etas,
        n=int(n),
        dim=int(dim),
        seeds=seeds,
        temperature=float(temperature),
        sample_every=float(sample_every),
        duration=float(duration),
        band=float(band),
        hold=hold,
        n_found=np.isfinite(pc).sum(axis=1),
        thermalization_collisions=mc[:, 0],
        thermalization_collisions_err=mc[:, 1],
        thermalization_time=mt[:, 0],
        thermalization_time_err=mt[:, 1],
        enskog_mean_free_time=te,
        measured_mean_free_time=np.nanmean(mft, axis=1),
        ratio_to_enskog=mt[:, 0] / te,
        ratio_to_enskog_err=mt[:, 1] / te,
        per_seed_collisions=pc,
        per_seed_time=pt,
        criteria=crit,
        p_min=float(p_min),
        chi2_collisions=ma[:, 0],
        chi2_collisions_err=ma[:, 1],
        n_found_chi2=np.isfinite(pa).sum(axis=1),
        rate=rate,
        rate_err=rate_err,
        rate_n=None if rate_n is None else int(rate_n),
        rate_seeds=None if rate_n is None else (seeds if rate_seeds is None else list(rate_seeds)),
        theory_rate=float(theory.a2_relaxation_rate(dim)),
    )


def sonine_velocities(n: int, dim: int, a2: float, seed=None, temperature: float = 1.0):
    """N velocities (mass 1) drawn from the first-Sonine distribution f = φ(1 + a2 S2(c²)).

    φ is the Maxwellian at ``temperature``, c² = m v²/(2T) and S2(x) = x²/2 − (d+2)x/2 +
    d(d+2)/8, so that a2 = d/(d+2) ⟨v⁴⟩/⟨v²⟩² − 1 equals ``a2`` up to sampling noise
    (≈ A_d/√N). f ≥ 0 everywhere needs 0 ≤ a2 ≤ 1 (2D) / 0.8 (3D) (S2 ≥ −1 resp. −5/4);
    negative a2 would need a cut in the tail, which changes the moments, and is refused.
    Sampling by rejection from φ. The result has zero total momentum and is rescaled to the
    exact ``temperature`` (both change a2 by O(1/N) only). The start of choice for measuring
    the linearised relaxation rate (:func:`a2_relaxation_fit`).
    """
    d = int(dim)
    if d not in (2, 3):
        raise InvalidParameterError(f"dim must be 2 or 3, got {dim!r}")
    top = 1.0 if d == 2 else 0.8
    if not (0.0 <= a2 <= top):
        raise InvalidParameterError(f"a2 must be in [0, {top}] for {d}D, got {a2!r}")
    rng = np.random.default_rng(seed)
    smin = -1.0 if d == 2 else -1.25
    wmax = 1.0 - a2 * smin  # f/φ is largest where S2 is smallest ...
    parts, have = [], 0
    while have < n:
        v = rng.normal(size=(2 * n, d))
        x = 0.5 * np.sum(v * v, axis=1)
        w = 1.0 + a2 * (0.5 * x * x - 0.5 * (d + 2) * x + d * (d + 2) / 8.0)
        keep = rng.random(2 * n) * max(wmax, float(w.max())) < w  # ... or far in the tail
        parts.append(v[keep])
        have += int(keep.sum())
    v = np.concatenate(parts)[:n]
    v -= v.mean(axis=0)
    v *= math.sqrt(temperature * d * n / np.sum(v * v))
    return v


def a2_relaxation_runs(
    n: int,
    dim: int,
    packing_fraction: float,
    seeds,
    *,
    start: str = "sonine",
    a2_start: float = 0.15,
    window: tuple | None = None,
    sample_every: float = 0.25,
    duration: float | None = None,
) -> A2RelaxationRate:
    """Elastic edmd runs from a non-Maxwellian start and :func:`a2_relaxation_fit` over seeds.

    ``start`` = "sonine" (:func:`sonine_velocities` with ``a2_start``; default window (0, 3):
    tests the linearised-Boltzmann rate) or "equal_speed" (all speeds equal, a2 = −2/(d+2);
    default window (4, 12): the effective rate of the nonlinear relaxation). Positions from
    ``State.random(n, dim, packing_fraction=..., seed=seed)``, σ = m = T = 1; velocities
    recorded every ``sample_every`` collisions per particle up to ``duration`` (default: the end
    of the window).
    """

    if start not in ("sonine", "equal_speed"):
        raise InvalidParameterError(f"start must be 'sonine' or 'equal_speed', got {start!r}")
    if window is None:
        window = DEFAULT_FIT_WINDOW if start == "sonine" else (4.0, 12.0)
    if duration is None:
        duration = float(window[1])
    crits = []
    for seed in seeds:
        if start == "sonine":
            st = State.random(n, dim, packing_fraction=packing_fraction, seed=seed)
            st = State(st.positions, sonine_velocities(n, dim, a2_start, seed=[seed, 1]), st.box)
        else:
            st = State.random(
                n,
                dim,
                packing_fraction=packing_fraction,
                seed=seed,
                velocity_distribution="equal_speed",
            )
        v, t, c, _ = run_relaxation(st, sample_every=sample_every, duration=duration)
        crits.append(relaxation_criteria(v, t, c, with_chi2=False))
    return a2_relaxation_fit(crits, window)


@dataclasses.dataclass
class ThermalizationScaling(Result):
    """The three thermalization measures against N at one packing fraction (finite-size
    scaling; see :func:`thermalization_scaling`).

    Arrays are per N, mean ± standard error over seeds (NaN error for fewer than two found).

    Fields
    ------
    n_values, packing_fraction, dim, seeds.
    chi2_collisions (± err), n_found_chi2 : (a) :func:`chi2_thermalization_time` from an
        equal-speed start, collisions per particle.
    a2_band_collisions (± err), n_found_a2 : (b) :func:`thermalization_time`.
    rate (± err), rate_runs : (c) :func:`a2_relaxation_fit` from a first-Sonine start
        (a2 = 0.15) over rate_runs seeds, per collision per particle; theory_rate :
        linearised Boltzmann.
    p_min, band, hold : the settings of (a) and (b).
    """

    n_values: np.ndarray
    packing_fraction: float
    dim: int
    seeds: list
    chi2_collisions: np.ndarray
    chi2_collisions_err: np.ndarray
    n_found_chi2: np.ndarray
    a2_band_collisions: np.ndarray
    a2_band_collisions_err: np.ndarray
    n_found_a2: np.ndarray
    rate: np.ndarray
    rate_err: np.ndarray
    rate_runs: np.ndarray
    theory_rate: float
    p_min: float
    band: float
    hold: float | None

    def plot(self, ax=None, ax_rate=None):
        """c_th of (a) and (b) against N (log axis) on ``ax``; the rate (c) with its theory
        line on ``ax_rate`` if given."""
        ax = self._axes(ax)
        n = self.n_values
        ax.errorbar(
            n,
            self.chi2_collisions,
            self.chi2_collisions_err,
            fmt="o-",
            capsize=3,
            label=f"(a) study: χ² p ≥ {self.p_min:g}",
        )
        ax.errorbar(
            n,
            self.a2_band_collisions,
            self.a2_band_collisions_err,
            fmt="s--",
            capsize=3,
            label=f"(b) |a2 − a2_N| < {self.band:g} SE",
        )
        ax.set_xscale("log")
        ax.set_xlabel("number of disks N" if self.dim == 2 else "number of spheres N")
        ax.set_ylabel("c_th (collisions per particle)")
        ax.set_ylim(bottom=0)
        hold = "rest of record" if self.hold is None else f"{self.hold:g}"
        ax.set_title(
            f"detection times grow with N ({self.dim}D, η = {self.packing_fraction:g},"
            f" equal-speed start, hold {hold})",
            fontsize=8,
        )
        ax.legend(fontsize=7)
        if ax_rate is not None:
            ax_rate.errorbar(
                n,
                self.rate,
                self.rate_err,
                fmt="D-",
                color="C2",
                capsize=3,
                label="(c) fitted a2 relaxation rate λ",
            )
            ax_rate.axhline(
                self.theory_rate,
                color="k",
                ls="--",
                lw=1,
                label=f"linearised Boltzmann {self.theory_rate:.3f}",
            )
            ax_rate.set_xscale("log")
            ax_rate.set_xlabel(ax.get_xlabel())
            ax_rate.set_ylabel("λ per collision per particle")
            ax_rate.set_ylim(0, 2 * self.theory_rate)
            ax_rate.set_title("the rate does not depend on N (first-Sonine start)", fontsize=8)
            ax_rate.legend(fontsize=7)
        return ax


def thermalization_scaling(
    n_values,
    packing_fraction: float,
    seeds,
    *,
    dim: int = 2,
    duration: float = 25.0,
    sample_every: float = 0.25,
    p_min: float = DEFAULT_P_MIN,
    band: float = 3.0,
    hold: float | None = DEFAULT_HOLD,
    rate_particles: int = 50_000,
    rate_seeds=None,
) -> ThermalizationScaling:
    """c_th by the χ² criterion (a) and the a2 band (b), and the rate (c), against N.

    For each N and seed: (a) and (b) from ``State.random(N, dim, packing_fraction=η,
    seed=seed, velocity_distribution="equal_speed")`` run elastically for ``duration``
    collisions per particle (sampled every ``sample_every``); (c) from
    :func:`a2_relaxation_runs` (first-Sonine start, window (0, 3)) over
    k = max(len(seeds), ⌈rate_particles/N⌉) seeds: the first k of ``rate_seeds`` (a sequence
    at least that long, e.g. seeds derived from the study's base seed), by default 1000, 1001,
    … — the error of λ goes as 1/√(N × runs), so small systems need many runs (≈ 0.04 for
    5·10^4 particles in all). (a) and (b) grow like ln N (:func:`detection_time_slope`); (c)
    does not depend on N.
    """

    ns = np.atleast_1d(np.asarray(n_values, dtype=int))
    seeds = list(seeds)
    if not seeds:
        raise InvalidParameterError("seeds must not be empty")
    a = np.full((ns.size, len(seeds)), math.nan)
    b = np.full((ns.size, len(seeds)), math.nan)
    rate = np.empty(ns.size)
    rate_err = np.empty(ns.size)
    runs = np.empty(ns.size, dtype=int)
    for i, n in enumerate(ns):
        for j, seed in enumerate(seeds):
            st = State.random(
                int(n),
                dim,
                packing_fraction=packing_fraction,
                seed=seed,
                velocity_distribution="equal_speed",
            )
            v, t, c, _ = run_relaxation(st, sample_every=sample_every, duration=duration)
            cr = relaxation_criteria(v, t, c)
            ta = chi2_thermalization_time(cr, p_min, hold=hold)
            tb = thermalization_time(cr, band, hold=hold)
            a[i, j] = ta.collisions_per_particle
            b[i, j] = tb.collisions_per_particle
        k = max(len(seeds), math.ceil(rate_particles / int(n)))
        if rate_seeds is None:
            run_seeds = list(range(1000, 1000 + k))
        else:
            run_seeds = list(rate_seeds)[:k]
            if len(run_seeds) < k:
                raise InvalidParameterError(
                    f"rate_seeds has {len(run_seeds)} seeds, N = {n} needs {k}"
                )
        r = a2_relaxation_runs(int(n), dim, packing_fraction, run_seeds)
        rate[i], rate_err[i], runs[i] = r.rate, r.rate_err, k
    ma = np.array([mean_and_error(x) for x in a])
    mb = np.array([mean_and_error(x) for x in b])
    return ThermalizationScaling(
        n_values=ns,
        packing_fraction=float(packing_fraction),
        dim=int(dim),
        seeds=seeds,
        chi2_collisions=ma[:, 0],
        chi2_collisions_err=ma[:, 1],
        n_found_chi2=np.isfinite(a).sum(axis=1),
        a2_band_collisions=mb[:, 0],
        a2_band_collisions_err=mb[:, 1],
        n_found_a2=np.isfinite(b).sum(axis=1),
        rate=rate,
        rate_err=rate_err,
        rate_runs=runs,
        theory_rate=float(theory.a2_relaxation_rate(dim)),
        p_min=float(p_min),
        band=float(band),
        hold=hold,
    )


@dataclasses.dataclass
class DetectionTimeSlope(Result):
    """c_th = a + b ln N fitted to detection times against N (see :func:`detection_time_slope`).

    Fields
    ------
    slope, slope_err : b, collisions per particle per e-fold of N; intercept, intercept_err : a.
    chi2, dof : of the weighted fit; errors are scaled by √(χ²/dof) when that exceeds 1.
    n_values, values, errors, used : the points and which of them entered the fit.
    expected_slope, expected_slope_err : 1/(2λ) for the given relaxation rate λ (± its
        propagated error), None without a rate; deviation_sigma : (b − 1/(2λ)) over the
        combined error.
    """

    slope: float
    slope_err: float
    intercept: float
    intercept_err: float
    chi2: float
    dof: int
    n_values: np.ndarray
    values: np.ndarray
    errors: np.ndarray
    used: np.ndarray
    expected_slope: float | None = None
    expected_slope_err: float | None = None
    deviation_sigma: float | None = None

    def predict(self, n):
        """a + b ln N."""
        return self.intercept + self.slope * np.log(np.asarray(n, dtype=float))

    def plot(self, ax=None, color="C0", label: str = "fit"):
        """The fit line on a log-N axis over all N given (so that points left out show where
        they fall off); points are drawn by the caller or :meth:`ThermalizationScaling.plot`."""
        ax = self._axes(ax)
        nn = np.geomspace(self.n_values.min(), self.n_values.max(), 50)
        txt = f"{label}: {self.slope:.2f} ± {self.slope_err:.2f} ln N"
        if self.expected_slope is not None:
            txt += f" (1/(2λ) = {self.expected_slope:.2f})"
        ax.plot(nn, self.predict(nn), "-", color=color, lw=4, alpha=0.25, label=txt)
        ax.set_xscale("log")
        ax.legend(fontsize=7)
        return ax


def detection_time_slope(
    n_values,
    c_th,
    c_th_err,
    *,
    n_min: float = 100,
    rate: float | None = None,
    rate_err: float | None = None,
) -> DetectionTimeSlope:
    """Fit c_th = a + b ln N to thermalization (detection) times against N.

    Why ln N: a criterion that declares equilibrium once the deviation a2 − a2_N ≈ A e^(−λc)
    falls below a fixed number k of standard errors A_d/√N is met at
    c_th = [ln(A √N / (k A_d))]/λ, so b = 1/(2λ) per e-fold of N, with λ the relaxation rate
    of the start used (for the equal-speed start the slower effective rate of the nonlinear
    relaxation, ≈ 0.40 in 2D, not the linearised 1/2: :func:`a2_relaxation_fit`). That is the
    a2 band (:func:`thermalization_time`); measured in 2D at η = 0.2 (N = 300 … 10^4, 5 seeds)
    b = 1.37 ± 0.13 against 1/(2λ) = 1.33 ± 0.05. The χ² criterion is not of this form — its
    bins multiply with N (the "auto" rule) and it sees the whole shape, not a2 alone — and
    grows more slowly: b = 0.88 ± 0.14 on the same runs.

    Points with N < ``n_min`` (default 100: at N = 64 the 3-SE band ±0.375 holds the
    equal-speed a2 = −0.5 within a collision per particle, so the criterion sits at the
    sampling resolution) and points without a finite positive error are left out; weights
    1/err². ``rate`` (± ``rate_err``), per collision per particle, gives the expected slope.
    """
    n = np.asarray(n_values, dtype=float)
    y = np.asarray(c_th, dtype=float)
    e = np.asarray(c_th_err, dtype=float)
    if not (n.shape == y.shape == e.shape) or n.ndim != 1:
        raise InvalidParameterError("n_values, c_th and c_th_err must be 1-D of the same length")
    used = (n >= n_min) & np.isfinite(y) & np.isfinite(e) & (e > 0)
    if used.sum() < 2:
        raise InvalidParameterError(
            f"need at least two sizes N >= {n_min} with finite positive errors to fit"
        )
    x = np.log(n[used])
    w = 1.0 / e[used] ** 2
    sw, sx, sy = w.sum(), (w * x).sum(), (w * y[used]).sum()
    sxx, sxy = (w * x * x).sum(), (w * x * y[used]).sum()
    det = sw * sxx - sx * sx
    b = (sw * sxy - sx * sy) / det
    a = (sxx * sy - sx * sxy) / det
    chi2 = float(np.sum(w * (y[used] - a - b * x) ** 2))
    dof = int(used.sum() - 2)
    scale = math.sqrt(chi2 / dof) if dof > 0 and chi2 > dof else 1.0
    b_err = math.sqrt(sw / det) * scale
    a_err = math.sqrt(sxx / det) * scale
    out = DetectionTimeSlope(
        slope=float(b),
        slope_err=float(b_err),
        intercept=float(a),
        intercept_err=float(a_err),
        chi2=chi2,
        dof=dof,
        n_values=n,
        values=y,
        errors=e,
        used=used,
    )
    if rate is not None:
        if not rate > 0:
            raise InvalidParameterError(f"rate must be positive, got {rate!r}")
        out.expected_slope = 0.5 / float(rate)
        out.expected_slope_err = (
            0.5 * float(rate_err) / float(rate) ** 2 if rate_err is not None else 0.0
        )
        tot = math.hypot(b_err, out.expected_slope_err)
        out.deviation_sigma = float((b - out.expected_slope) / tot) if tot > 0 else math.nan
    return out
