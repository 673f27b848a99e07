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

The thermalization time is defined from a2 (:func:`thermalization_time`): the first sampled
instant after which |a2 − a2_N| < k × SE_N holds for every sample in the following ``hold``
collisions per particle (default 5; ``hold=None``: the rest of the record), with
SE_N = 1.00/√N (2D), 0.73/√N (3D) and k = 3 by default.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import special

from ..errors import InvalidParameterError
from . import theory
from .result import Result
from .velocities import _reduced_velocities, _fit

__all__ = [
    "A2_SE_COEFFICIENT", "DEFAULT_HOLD", "boltzmann_h", "sonine_a2",
    "RelaxationCriteria", "relaxation_criteria",
    "ThermalizationTime", "thermalization_time",
    "ThermalizationStudy", "thermalization_study", "run_relaxation",
]

#: Per-snapshot standard error of a2 is A2_SE_COEFFICIENT[d] / √N (VALIDATION.md §2).
A2_SE_COEFFICIENT = {2: 1.00, 3: 0.73}

#: Default number of speed bins and the reduced speed (|u|/√(T/m̄)) covered by them for H.
H_BINS = 40
H_MAX_REDUCED_SPEED = {2: 5.0, 3: 5.5}


def sonine_a2(velocities, masses=1.0):
    """a2 = d/(d+2) ⟨v⁴⟩/⟨v²⟩² − 1 of each snapshot (velocities relative to the centre of mass).

    velocities : (N, d) or (S, N, d); returns a float or an (S,) array. Dimensionless."""
    u, _ = _reduced_velocities(velocities, masses, True)
    d = u.shape[2]
    u2 = np.sum(u * u, axis=2)
    # a2 is scale-free: normalising first keeps a long-cooled gas (T ~ 1e-200) from underflowing
    u2 = u2 / np.mean(u2, axis=1, keepdims=True)
    a2 = d / (d + 2.0) * np.mean(u2**2, axis=1) - 1.0
    return float(a2[0]) if np.ndim(velocities) == 2 else a2


def _h_single(u: np.ndarray, m0: float, n_bins: int):
    """H estimate for one snapshot u (N, d). Returns (H, H_MB, ΔH)."""
    n, d = u.shape
    t = m0 * np.sum(u * u) / (d * n)
    w = np.sqrt(np.sum(u * u, axis=1) / (t / m0))          # reduced speeds
    edges = np.linspace(0.0, H_MAX_REDUCED_SPEED[d], n_bins + 1)
    top = max(edges[-1], float(w.max()) * (1 + 1e-12))
    edges[-1] = top
    idx = np.clip(np.searchsorted(edges, w, side="right") - 1, 0, n_bins - 1)
    p = np.bincount(idx, minlength=n_bins) / n
    omega = 2.0 * math.pi ** (d / 2.0) / special.gamma(d / 2.0)   # area of the unit sphere
    vol = omega * np.diff(edges**d) / d                      # shell volumes (reduced units)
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
    reduced_chi2, chi2_p_value : of the MB fit of |v|² of each snapshot.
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

    def plot(self, ax=None, which: str = "a2", band: float = 3.0):
        """Draw one criterion against collisions per particle: ``which`` = "a2" (with the
        equilibrium band a2_N ± band × a2_err), "kurtosis", "H" (ΔH, log scale) or "chi2"."""
        ax = self._axes(ax)
        c = self.collisions_per_particle
        if which == "a2":
            ax.plot(c, self.a2, "C0.-", ms=3, lw=0.8, label="a2")
            ax.axhspan(self.a2_equilibrium - band * self.a2_err,
                       self.a2_equilibrium + band * self.a2_err, color="0.85",
                       label=f"a2_N ± {band:g} × {A2_SE_COEFFICIENT[self.dim]:.2f}/√N")
            ax.axhline(self.a2_equilibrium, color="k", lw=0.6)
            ax.set_ylabel("Sonine coefficient a2")
        elif which == "kurtosis":
            ax.plot(c, self.kurtosis, "C1.-", ms=3, lw=0.8, label="component kurtosis")
            ax.axhline(3.0, color="k", lw=0.6, label="Gaussian: 3")
            ax.set_ylabel("⟨v_α⁴⟩ / ⟨v_α²⟩²")
        elif which == "H":
            ax.semilogy(c, np.maximum(self.delta_h, 1e-5), "C2.-", ms=3, lw=0.8,
                        label="H − H_MB (bias corrected)")
            ax.set_ylabel("ΔH")
        elif which == "chi2":
            ax.semilogy(c, self.reduced_chi2, "C3.-", ms=3, lw=0.8, label="χ²/ν of MB fit")
            ax.axhline(1.0, color="k", lw=0.6)
            ax.set_ylabel("reduced χ²")
        else:
            raise InvalidParameterError(f"which must be 'a2', 'kurtosis', 'H' or 'chi2', got {which!r}")
        ax.set_xlabel("collisions per particle c")
        ax.legend(fontsize=7)
        return ax


def _series(x, s, name):
    a = np.asarray(x, dtype=float)
    if a.shape != (s,):
        raise InvalidParameterError(f"{name} must have shape ({s},), got {a.shape}")
    return a


def relaxation_criteria(velocities_series, times, collisions_per_particle, masses=1.0, *,
                        h_bins: int = H_BINS, chi2_bins="auto") -> RelaxationCriteria:
    """Distances from Maxwell–Boltzmann of each snapshot of a run.

    Parameters
    ----------
    velocities_series : (S, N, d) velocities at S instants.
    times, collisions_per_particle : (S,) the instants (time and c = 2C/N).
    masses : scalar or (N,).
    h_bins : speed shells for H (see :func:`boltzmann_h`); chi2_bins : bins of the χ² fits.
    """
    v = np.asarray(velocities_series, dtype=float)
    if v.ndim != 3:
        raise InvalidParameterError(
            f"velocities_series must have shape (S, N, d), got {v.shape}")
    s, n, d = v.shape
    t = _series(times, s, "times")
    c = _series(collisions_per_particle, s, "collisions_per_particle")
    u, m0 = _reduced_velocities(v, masses, True)
    u2 = np.sum(u * u, axis=2)
    temperature = m0 * u2.mean(axis=1) / d
    a2 = d / (d + 2.0) * np.mean(u2**2, axis=1) / np.mean(u2, axis=1) ** 2 - 1.0
    comp = u.reshape(s, n * d)
    kurt = np.mean(comp**4, axis=1) / np.mean(comp**2, axis=1) ** 2
    hs = np.array([_h_single(us, m0, int(h_bins)) for us in u])
    red = np.empty(s)
    pv = np.empty(s)
    for i in range(s):
        fit = _fit(u[i:i + 1], m0, "v2", chi2_bins)
        red[i], pv[i] = fit.reduced_chi2, fit.p_value
    return RelaxationCriteria(
        times=t, collisions_per_particle=c, n=int(n), dim=int(d), temperature=temperature,
        a2=a2, a2_err=A2_SE_COEFFICIENT[d] / math.sqrt(n),
        a2_equilibrium=float(theory.sonine_a2_finite_n(n, d)), kurtosis=kurt,
        kurtosis_err=math.sqrt(24.0 / (n * d)), h=hs[:, 0], h_equilibrium=hs[:, 1],
        delta_h=hs[:, 2], reduced_chi2=red, chi2_p_value=pv)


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
            ax.axvline(self.collisions_per_particle, color="C3", ls="--", lw=1,
                       label=f"thermalized at c = {self.collisions_per_particle:.2f}")
            if self.hold is not None:
                ax.axvspan(self.collisions_per_particle, self.collisions_per_particle
                           + self.hold, color="C3", alpha=0.08, label=f"hold {self.hold:g}")
            ax.legend(fontsize=7)
        return ax


#: Default hold window of :func:`thermalization_time`, collisions per particle (≈ 2.5 e-folding
#: times of a2 in 2D and 3D).
DEFAULT_HOLD = 5.0


def thermalization_time(criteria: RelaxationCriteria, band: float = 3.0, *,
                        hold: float | None = DEFAULT_HOLD,
                        half_width: float | None = None) -> ThermalizationTime:
    """Thermalization time: the first sampled instant after which a2 enters and stays within
    its equilibrium band |a2 − a2_N| < k × SE_N.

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
    if hold is not None and not (hold >= 0 and math.isfinite(hold)):
        raise InvalidParameterError(f"hold must be >= 0 (collisions per particle) or None, "
                                    f"got {hold!r}")
    inside = np.abs(criteria.a2 - criteria.a2_equilibrium) < hw
    c, t = criteria.collisions_per_particle, criteria.times
    s = c.size
    # number of outside samples before index i
    cum_out = np.concatenate([[0], np.cumsum(~inside)])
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
        return ThermalizationTime(False, -1, math.nan, math.nan, math.nan, hold, 0.0, False,
                                  float(band), float(hw), criteria.a2_equilibrium, criteria)
    idx = int(good[0])
    res = float(c[idx] - c[idx - 1]) if idx > 0 else 0.0
    leaves = bool(cum_out[s] - cum_out[end[idx]] > 0)
    return ThermalizationTime(True, idx, float(c[idx]), float(t[idx]), res, hold,
                              float(c[-1] - c[idx]), leaves, float(band), float(hw),
                              criteria.a2_equilibrium, criteria)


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

    def plot(self, ax=None):
        """Thermalization time in collisions per particle and in Enskog mean free times
        against η."""
        ax = self._axes(ax)
        eta = self.packing_fractions
        ax.errorbar(eta, self.thermalization_collisions, self.thermalization_collisions_err,
                    fmt="o-", capsize=3, label="collisions per particle c_th")
        ax.errorbar(eta, self.ratio_to_enskog, self.ratio_to_enskog_err, fmt="s--", capsize=3,
                    label="t_th / t_Enskog")
        ax.set_xlabel("packing fraction η")
        ax.set_ylabel("thermalization time")
        ax.set_ylim(bottom=0)
        hold = "rest of record" if self.hold is None else f"{self.hold:g} coll./particle"
        ax.set_title(f"{self.dim}D, N = {self.n}, equal-speed start, band {self.band:g} SE, "
                     f"hold {hold}", fontsize=8)
        ax.legend(fontsize=7)
        return ax


def _mean_err(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1:
        return float(x[0]), math.nan
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


def run_relaxation(state, *, sample_every: float = 0.25, duration: float = 30.0,
                   restitution=1.0):
    """Run a Simulation of ``state`` for ``duration`` collisions per particle, recording the
    velocities every ``sample_every`` collisions per particle (and at the start).

    Returns (velocities (S, N, d), times (S,), collisions_per_particle (S,), simulation)."""
    from ..simulation import Simulation

    sim = Simulation(state, restitution=restitution)
    n = state.n
    step = max(1, int(round(sample_every * n / 2.0)))
    total = int(math.ceil(duration * n / 2.0))
    vs, ts, cs = [sim.velocities], [sim.time], [sim.collisions_per_particle]
    while sim.collisions < total:
        sim.run(collisions=min(step, total - sim.collisions))
        vs.append(sim.velocities)
        ts.append(sim.time)
        cs.append(sim.collisions_per_particle)
    return np.array(vs), np.array(ts), np.array(cs), sim


def thermalization_study(packing_fractions, n: int, dim: int, seeds, *,
                         temperature: float = 1.0, sample_every: float = 0.25,
                         duration: float = 30.0, band: float = 3.0,
                         hold: float | None = DEFAULT_HOLD,
                         keep_criteria: bool = False) -> ThermalizationStudy:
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
    roughly independent of η: a2 relaxes at a rate fixed per collision).
    """
    from ..state import State

    etas = np.atleast_1d(np.asarray(packing_fractions, dtype=float))
    seeds = list(seeds)
    if not seeds:
        raise InvalidParameterError("seeds must not be empty")
    if not (sample_every > 0 and duration > sample_every):
        raise InvalidParameterError("need 0 < sample_every < duration")
    ne, ns = etas.size, len(seeds)
    pc = np.full((ne, ns), math.nan)
    pt = np.full((ne, ns), math.nan)
    mft = np.full((ne, ns), math.nan)
    te = np.empty(ne)
    crit = [] if keep_criteria else None
    for i, eta in enumerate(etas):
        row = []
        eta_actual = []
        for j, seed in enumerate(seeds):
            st = State.random(n, dim, packing_fraction=float(eta), seed=seed,
                              velocity_distribution="equal_speed", temperature=temperature)
            eta_actual.append(st.packing_fraction)
            v, t, c, sim = run_relaxation(st, sample_every=sample_every, duration=duration)
            cr = relaxation_criteria(v, t, c)
            th = thermalization_time(cr, band, hold=hold)
            if th.found:
                pc[i, j], pt[i, j] = th.collisions_per_particle, th.time
            mft[i, j] = sim.time * n / (2.0 * sim.collisions)
            if keep_criteria:
                row.append(cr)
        if keep_criteria:
            crit.append(row)
        te[i] = theory.mean_free_time(float(np.mean(eta_actual)), temperature, 1.0, 1.0, dim=dim)
    mc = np.array([_mean_err(r) for r in pc])
    mt = np.array([_mean_err(r) for r in pt])
    return ThermalizationStudy(
        packing_fractions=etas, n=int(n), dim=int(dim), seeds=seeds,
        temperature=float(temperature), sample_every=float(sample_every),
        duration=float(duration), band=float(band), hold=hold,
        n_found=np.isfinite(pc).sum(axis=1),
        thermalization_collisions=mc[:, 0], thermalization_collisions_err=mc[:, 1],
        thermalization_time=mt[:, 0], thermalization_time_err=mt[:, 1],
        enskog_mean_free_time=te, measured_mean_free_time=np.nanmean(mft, axis=1),
        ratio_to_enskog=mt[:, 0] / te, ratio_to_enskog_err=mt[:, 1] / te,
        per_seed_collisions=pc, per_seed_time=pt, criteria=crit)
