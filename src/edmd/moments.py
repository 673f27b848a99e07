"""Kinetic moments of velocity snapshots: the kinetic temperature and the Sonine coefficient a2.

These are the per-snapshot quantities that both the observers (:mod:`edmd.observe`, which
record them during a run) and the analyses (:mod:`edmd.analysis`, which build estimators with
errors on top of them) need, so they live here, below both: pure NumPy, no dynamics.

Conventions (as everywhere in edmd): k_B = 1; velocities in simulation units (√(T/m) for
σ = m = T = 1); kinetic temperature T = Σ m (v − V_cm)² / (d N) with V_cm the mass-weighted
centre-of-mass velocity of each snapshot. With unequal masses the moments are taken of the
reduced velocities u = √(m/m̄) (v − V_cm), m̄ the mean mass (so that m̄ u² = m (v − V_cm)²).

Shapes: one snapshot is (N, d), a series of S snapshots (S, N, d), d = 2 or 3; masses are a
scalar (all equal) or one per particle, (N,).
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidParameterError

__all__ = [
    "kinetic_heat_flux",
    "kinetic_shear_stress",
    "kinetic_temperature",
    "mass_array",
    "reduced_velocities",
    "sonine_a2",
    "species_of",
    "spin_cumulants",
    "traceless_components",
    "velocity_array",
]


def species_of(*keys):
    """The kinds of particles (species) by per-particle ``keys`` (e.g. diameters, masses and
    moments of inertia, each (N,)): (kinds (K, len(keys)) in NumPy's sorted order, the kind of
    each particle (N,), the number of particles of each kind (K,)). One definition, so that the
    thermo log's ``temperature_s`` columns and the analyses that read them mean the same s."""
    kinds, label, counts = np.unique(
        np.column_stack([np.asarray(k, dtype=float) for k in keys]),
        axis=0,
        return_inverse=True,
        return_counts=True,
    )
    return kinds, label.reshape(-1), counts


def velocity_array(velocities) -> np.ndarray:
    """(S, N, d) float array from (N, d) or (S, N, d) input, checked finite and non-empty."""
    try:
        v = np.asarray(velocities, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            "velocities must be a numeric array of shape (N, d) or (S, N, d)"
        ) from None
    if v.ndim == 2:
        v = v[None]
    if v.ndim != 3 or v.shape[-1] not in (2, 3):
        raise InvalidParameterError(
            f"velocities must have shape (N, d) or (S, N, d) with d = 2 or 3, got {v.shape}"
        )
    if v.shape[0] == 0 or v.shape[1] == 0:
        raise InvalidParameterError(f"velocities are empty (shape {v.shape})")
    if not np.all(np.isfinite(v)):
        raise InvalidParameterError("velocities contain NaN or inf")
    return v


def mass_array(masses, n: int) -> np.ndarray:
    """(N,) float masses from a scalar or an (N,) array, checked positive and finite."""
    try:
        m = np.asarray(masses, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"masses must be a number or an array, got {masses!r}"
        ) from None
    if m.ndim == 0:
        m = np.full(n, float(m))
    if m.shape != (n,):
        raise InvalidParameterError(f"masses must be a scalar or have shape ({n},), got {m.shape}")
    if not (np.all(np.isfinite(m)) and np.all(m > 0)):
        raise InvalidParameterError("masses must be positive and finite")
    return m


def reduced_velocities(velocities, masses, subtract_mean: bool = True):
    """Reduced velocities u = √(m/m̄)(v − V_cm), shape (S, N, d), and m̄.

    V_cm is the mass-weighted mean of each snapshot (removed only if ``subtract_mean``)."""
    v = velocity_array(velocities)
    m = mass_array(masses, v.shape[1])
    if subtract_mean:
        vcm = np.einsum("n,snd->sd", m, v) / m.sum()
        v = v - vcm[:, None, :]
    m0 = float(m.mean())
    u = v * np.sqrt(m / m0)[None, :, None]
    return u, m0


def sonine_a2(velocities, masses=1.0):
    """a2 = d/(d+2) ⟨u⁴⟩/⟨u²⟩² − 1 of each snapshot (velocities relative to the centre of mass).

    The raw per-snapshot coefficient, dimensionless and scale-free (0 for a Maxwellian; no
    finite-N correction: the estimator with errors and the −2/(d(N−1)+2) offset is
    :func:`edmd.analysis.cooling.sonine_a2`). velocities : (N, d) or (S, N, d); returns a
    float or an (S,) array."""
    u, _ = reduced_velocities(velocities, masses, True)
    d = u.shape[2]
    u2 = np.sum(u * u, axis=2)
    # a2 is scale-free: normalising first keeps a long-cooled gas (T ~ 1e-200) from underflowing
    u2 = u2 / np.mean(u2, axis=1, keepdims=True)
    a2 = d / (d + 2.0) * np.mean(u2**2, axis=1) - 1.0
    return float(a2[0]) if np.ndim(velocities) == 2 else a2


def kinetic_temperature(velocities, masses=1.0):
    """T = Σ m (v − V_cm)² / (d N) of a snapshot (N, d): a float; of each snapshot of an
    (S, N, d) series: an (S,) array (each by the same formula as one snapshot)."""
    if np.ndim(velocities) == 3:
        return np.array([kinetic_temperature(v, masses) for v in velocities])
    v = np.asarray(velocities, dtype=float)
    m = np.broadcast_to(np.asarray(masses, dtype=float), (v.shape[0],))
    vcm = (m[:, None] * v).sum(axis=0) / m.sum()
    dv = v - vcm
    return float(np.sum(m[:, None] * dv * dv) / dv.size)


def spin_cumulants(tr2, rot2, dim: int):
    """(a2_tr, a2_rot, a11) of each snapshot from the particles' weighted squares
    ``tr2`` = m (v − V_cm)² and ``rot2`` = I ω², each (S, N): a2 = k/(k + 2) ⟨x⁴⟩/⟨x²⟩² − 1 of
    the k-component vectors √m (v − V_cm) (k = d) and √I ω (k = f: 1 in 2D, 3 in 3D), and the
    velocity–spin correlation a11 = ⟨m c² I ω²⟩/(⟨m c²⟩⟨I ω²⟩) − 1, the cumulants of the kinetic
    theory of rough particles (Santos, Kremer & dos Santos, Phys. Fluids 23, 030604 (2011)).
    Each snapshot in units of its own means, so a long-cooled gas does not underflow; NaN for a
    snapshot whose spins (or speeds) are all 0. Arrays (S,)."""
    tr2, rot2 = np.atleast_2d(tr2), np.atleast_2d(rot2)
    f = 1 if dim == 2 else 3
    with np.errstate(divide="ignore", invalid="ignore"):
        x = tr2 / np.mean(tr2, axis=1, keepdims=True)
        y = rot2 / np.mean(rot2, axis=1, keepdims=True)
    a2_tr = dim / (dim + 2.0) * np.mean(x * x, axis=1) - 1.0
    a2_rot = f / (f + 2.0) * np.mean(y * y, axis=1) - 1.0
    return a2_tr, a2_rot, np.mean(x * y, axis=1) - 1.0


def traceless_components(tensor) -> np.ndarray:
    """(S, k) the shear components of symmetric tensors (S, d, d): the off-diagonal ones and the
    traceless normal combinations (T_xx − T_yy)/2 and, in 3D, (T_xx + T_yy − 2 T_zz)/(2√3) —
    the l = 2 part, whose k = 2 (2D) or 5 (3D) components fluctuate alike and independently in
    an isotropic fluid (so each serves equally for a shear viscosity; the trace, bulk, drops
    out)."""
    t = np.asarray(tensor, dtype=float)
    d = t.shape[1]
    cols = [t[:, a, b] for a in range(d) for b in range(a + 1, d)]
    cols.append(0.5 * (t[:, 0, 0] - t[:, 1, 1]))
    if d == 3:
        cols.append((t[:, 0, 0] + t[:, 1, 1] - 2.0 * t[:, 2, 2]) / (2.0 * np.sqrt(3.0)))
    return np.stack(cols, axis=1)


def kinetic_shear_stress(velocities, masses=1.0) -> np.ndarray:
    """The kinetic shear stress of each snapshot in units of its temperature: the
    :func:`traceless_components` of Σ m c_a c_b/(N T), c the velocities about the centre of
    mass; (k,) for one snapshot (N, d), (S, k) for (S, N, d). Scale-free, so that a cooling gas
    gives a stationary series; its variance is (1 + a2)/N (1/N for a Maxwellian)."""
    u, _ = reduced_velocities(velocities, masses, True)
    # in units of each snapshot's speed scale first: a long-cooled gas (T ~ 1e-230) would
    # lose its digits in the products
    u = u / np.sqrt(np.mean(u * u, axis=(1, 2), keepdims=True))
    tensor = np.einsum("sna,snb->sab", u, u)  # Σ m c_a c_b, in units of m̄ times the scale²
    n_t = np.trace(tensor, axis1=1, axis2=2) / u.shape[2]  # N T in the same units
    out = traceless_components(tensor / n_t[:, None, None])
    return out[0] if np.ndim(velocities) == 2 else out


def kinetic_heat_flux(velocities, masses=1.0) -> np.ndarray:
    """The kinetic heat flux of each snapshot in units of its temperature:
    Σ c (m c²/2 − (d + 2) T/2)/(N T^(3/2)) × √m̄, c the velocities about the centre of mass
    (the energy carried less the enthalpy's convection); (d,) for one snapshot (N, d), (S, d)
    for (S, N, d). Scale-free like :func:`kinetic_shear_stress`; each component's variance is
    (d + 2)/(2N) for a Maxwellian of equal masses."""
    v = velocity_array(velocities)
    m = mass_array(masses, v.shape[1])
    vcm = np.einsum("n,snd->sd", m, v) / m.sum()
    c = v - vcm[:, None, :]
    # in units of each snapshot's speed scale first (T^(3/2) of a long-cooled gas underflows)
    c = c / np.sqrt(np.mean(c * c, axis=(1, 2), keepdims=True))
    d = c.shape[2]
    energy = 0.5 * m[None, :] * np.sum(c * c, axis=2)  # (S, N)
    temperature = 2.0 * energy.mean(axis=1) / d  # (S,)
    excess = energy - 0.5 * (d + 2) * temperature[:, None]
    flux = np.einsum("sn,snd->sd", excess, c) / c.shape[1]
    out = flux * np.sqrt(m.mean()) / temperature[:, None] ** 1.5
    return out[0] if np.ndim(velocities) == 2 else out
