"""Homogeneous direct simulation Monte Carlo (DSMC) of the Boltzmann equation for smooth
inelastic hard disks (d = 2) and spheres (d = 3): the velocity distribution of a dilute,
spatially uniform gas, freely cooling or heated by white noise.

A second, independent route to the numbers the engine is checked against at the Boltzmann
level: no positions, no cells, no events, only velocities and random binary collisions
(Bird's method with a majorant; Montanero & Santos, Granular Matter 2, 53 (2000) use the same
scheme for the heated gas). The engine's gas at low density must agree with it where molecular
chaos holds; both may differ from first-Sonine theory (:mod:`edmd.analysis.theory`), which is
an approximation (VALIDATION.md §3: 10–25 % in |a2| near ε = 0.8).

Units: m = 1, k_B = 1, the initial T = 1 and n σ^(d−1) = 1: the collision frequency is the
dilute Enskog one, ω = 4 √(π T) (spheres) or 2 √(π T) (disks), and the unit of time is
1/(n σ^(d−1)) √(m/T₀). T = Σ c²/(d N) and a2 = d/(d+2) ⟨c⁴⟩/⟨c²⟩² − 1, c the velocity about
the mean.

The scheme. A pair (i, j) with relative velocity g collides at rate c_d |g|/N per unit time
(c_d = 2 in 2D, π in 3D: the integral of Θ(−g·ê) |g·ê| over the unit sphere); a candidate pair
drawn uniformly is accepted with probability |g|/G, G ≥ |g| a majorant, so candidates come at
rate (N − 1) c_d G/2 and each advances the clock by the inverse. G = 2 max |c_i| at every
sample, an exact bound (|g| ≤ |c_i| + |c_j|); should noise carry a pair past it before the
next sample, G grows to 1.2 |g| there and the run counts it. An accepted pair takes a
direction ê of density ∝ |g·ê| on the approaching hemisphere and the collision rule of
VALIDATION.md §1 with equal masses. White noise of strength ξ0² (d⟨v²⟩/dt = d ξ0² from the
noise alone, as :class:`edmd.WhiteNoise`) is applied exactly in continuous time: each particle
keeps the time it was last touched, and before it takes part in a candidate pair (and at every
sample) it receives the Brownian increment of the time since, a Gaussian of variance
ξ0² Δt per component. With ``kick_rate`` λ instead, particles get the engine's discrete kicks:
Poisson times at rate λ per particle, variance ξ0²/λ per component each (the finite kicks that
make the engine's steady state differ slightly from the white-noise limit,
:func:`edmd.analysis.theory.white_noise_a2`).

A freely cooling run (no noise) rescales all velocities to T = 1 whenever T falls below 10⁻⁶;
a2 and the collisions per particle are unchanged by it, the time is not reported then.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .driving import WhiteNoise
from .errors import InvalidParameterError
from .moments import kinetic_temperature, sonine_a2, spin_cumulants
from .roughness import RoughnessModel, Walton, as_roughness

__all__ = [
    "DSMCRun",
    "collision_frequency",
    "homogeneous",
    "kick_rate",
    "white_noise_temperature",
]

#: the cooling run's floor of T before a rescaling
_T_FLOOR = 1e-6


def collision_frequency(temperature: float, dim: int) -> float:
    """The collision frequency per particle at temperature T in this module's units
    (n σ^(d−1) = m = 1): 2 √(π T) for disks, 4 √(π T) for spheres (Maxwellian)."""
    return (2.0 if dim == 2 else 4.0) * math.sqrt(math.pi * temperature)


def white_noise_temperature(strength: float, restitution: float, dim: int) -> float:
    """The steady T of white noise ξ0² = ``strength`` in this module's units, Maxwellian
    (a2 = 0): ξ0² = ((1 − ε²)/d) ω(T) T (:func:`kick_rate` turns kicks per collision into a
    rate at it)."""
    return (dim * strength / (collision_frequency(1.0, dim) * (1.0 - restitution**2))) ** (2 / 3)


def kick_rate(kicks_per_collision: float, strength: float, restitution: float, dim: int) -> float:
    """The ``kick_rate`` of :func:`homogeneous` that gives K = ``kicks_per_collision`` kicks per
    collision in the steady state of white noise ``strength`` (at its Maxwellian T), e.g. the
    K = λ/ω measured in an engine run that DSMC is to mirror."""
    temperature = white_noise_temperature(strength, restitution, dim)
    return kicks_per_collision * collision_frequency(temperature, dim)


@dataclass(frozen=True)
class DSMCRun:
    """Samples of a homogeneous DSMC run: at each sample the collisions per particle c
    (= 2 C/N), the time (NaN for a freely cooling run, which rescales), T and a2, and the
    majorant's updates (how often a pair was faster than G; then G grew, a bias of that
    order). ``temperature`` is the translational T_tr = ⟨c²⟩/d. A rough run (``roughness``
    given) also samples T_rot = q ⟨s²⟩/f (s = (σ/2) ω, f = 1 in 2D and 3 in 3D), the spins' a2
    and the velocity–spin cumulant a11 (:func:`edmd.moments.spin_cumulants`); None when
    smooth. ``msd``: the mean squared displacement about the mean (``track_displacements``),
    lengths in units of 1/(n σ^(d−1)); it keeps its meaning per collision through a
    cooling run's rescalings (they speed the flights up and the clock down alike). ``stress``
    (rows, k) and ``heat_flux`` (rows, d): the kinetic shear stress in units of T (k = 2
    components in 2D, 5 in 3D) and the heat flux in units of T^(3/2), one row every
    ``stress_step`` collisions per particle from c = 0 (``stress_every``)."""

    dim: int
    n: int
    restitution: float
    c: np.ndarray
    time: np.ndarray
    temperature: np.ndarray
    a2: np.ndarray
    majorant_updates: int
    rotational_temperature: np.ndarray | None = None
    a2_rotational: np.ndarray | None = None
    a11: np.ndarray | None = None
    msd: np.ndarray | None = None
    stress: np.ndarray | None = None
    heat_flux: np.ndarray | None = None
    stress_step: float | None = None

    def after(self, c_min: float) -> np.ndarray:
        """The a2 samples from c ≥ ``c_min`` (the steady or scaling state)."""
        return self.a2[self.c >= c_min]

    @property
    def temperature_ratio(self) -> np.ndarray | None:
        """T_rot/T_tr at each sample (None when smooth)."""
        if self.rotational_temperature is None:
            return None
        return self.rotational_temperature / self.temperature


@njit(cache=True)
def _seed(seed):
    # Numba compiles the legacy np.random API (one generator per thread, apart from NumPy's);
    # seeding it inside compiled code makes the run repeatable
    np.random.seed(seed)


@njit(cache=True)
def _catch_up(i, t, v, touched, xi, dim):
    """Particle i's Brownian increment from its last touch to time t (continuous noise)."""
    dt = t - touched[i]
    if dt > 0.0 and xi > 0.0:
        s = math.sqrt(xi * dt)
        for k in range(dim):
            v[i, k] += s * np.random.standard_normal()
    touched[i] = t


@njit(cache=True)
def _flush(i, t, v, x, since):
    """Particle i's free flight since its last velocity change, into its displacement x."""
    dt = t - since[i]
    for k in range(v.shape[1]):
        x[i, k] += v[i, k] * dt
    since[i] = t


@njit(cache=True)
def _direction(g, gabs, dim, e):
    """Into e: a unit vector of density ∝ |ĝ·ê| on the hemisphere where g·ê < 0."""
    gx, gy = g[0] / gabs, g[1] / gabs
    if dim == 2:
        s = 2.0 * np.random.random() - 1.0  # sin θ uniform: density ∝ cos θ
        c = math.sqrt(1.0 - s * s)
        e[0] = -(c * gx - s * gy)
        e[1] = -(c * gy + s * gx)
        return
    gz = g[2] / gabs
    c = math.sqrt(np.random.random())  # cos² θ uniform: density ∝ cos θ
    s = math.sqrt(1.0 - c * c)
    phi = 2.0 * math.pi * np.random.random()
    # two unit vectors normal to ĝ
    if abs(gx) < 0.9:
        ax, ay, az = 1.0, 0.0, 0.0
    else:
        ax, ay, az = 0.0, 1.0, 0.0
    dot = ax * gx + ay * gy + az * gz
    ux, uy, uz = ax - dot * gx, ay - dot * gy, az - dot * gz
    un = math.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / un, uy / un, uz / un
    wx, wy, wz = gy * uz - gz * uy, gz * ux - gx * uz, gx * uy - gy * ux
    cp, sp = math.cos(phi), math.sin(phi)
    e[0] = -(c * gx + s * (cp * ux + sp * wx))
    e[1] = -(c * gy + s * (cp * uy + sp * wy))
    e[2] = -(c * gz + s * (cp * uz + sp * wz))


@njit(cache=True)
def _mean_velocity(v):
    n, dim = v.shape
    mean = np.zeros(dim)
    for i in range(n):
        for k in range(dim):
            mean[k] += v[i, k]
    return mean / n


@njit(cache=True)
def _majorant(v):
    """2 max |c_i|: no pair's relative speed exceeds it."""
    n, dim = v.shape
    mean = _mean_velocity(v)
    top = 0.0
    for i in range(n):
        c2 = 0.0
        for k in range(dim):
            u = v[i, k] - mean[k]
            c2 += u * u
        top = max(top, c2)
    return 2.0 * math.sqrt(top)


@njit(cache=True)
def _spin_kick(i, j, v, s, e, g, gn, eps, roughness, dim):
    """The tangential part of a rough collision of i and j (normal ê, relative velocity g,
    gn = g·ê < 0), spins s = (σ/2) ω in velocity units (one column in 2D, three in 3D): the
    contact velocity g_c = g − (s_i + s_j) × ê has tangential part g_t, which becomes −β g_t
    through v_i −= η_t g_t, v_j += η_t g_t and s_i, s_j += (η_t/q) ê × g_t, with
    η_t = q (1 + β)/(2 (1 + q)) (the engine's rule, edmd.engine.collide.collide_rough, with
    equal masses and diameters). ``roughness`` = [rough, β0, q, μ, Walton's model or not]."""
    q = roughness[2]
    if dim == 2:
        w = s[i, 0] + s[j, 0]
        t0 = g[0] + w * e[1] - gn * e[0]
        t1 = g[1] - w * e[0] - gn * e[1]
        t2 = 0.0
    else:
        w0, w1, w2 = s[i, 0] + s[j, 0], s[i, 1] + s[j, 1], s[i, 2] + s[j, 2]
        t0 = g[0] - (w1 * e[2] - w2 * e[1]) - gn * e[0]
        t1 = g[1] - (w2 * e[0] - w0 * e[2]) - gn * e[1]
        t2 = g[2] - (w0 * e[1] - w1 * e[0]) - gn * e[2]
    tt = t0 * t0 + t1 * t1 + t2 * t2
    beta = roughness[1]
    if roughness[4] != 0.0 and tt > 0.0:
        # Walton's Coulomb bound (edmd.roughness.Walton): slide when sticking needs more
        # tangential impulse than μ times the normal one (written out here, not imported from
        # the engine: Numba's cache of this file would not see an edit there)
        beta = min(
            beta, -1.0 + roughness[3] * (1.0 + eps) * (1.0 + 1.0 / q) * abs(gn) / math.sqrt(tt)
        )
    h = q * (1.0 + beta) / (2.0 * (1.0 + q))
    v[i, 0] -= h * t0
    v[j, 0] += h * t0
    v[i, 1] -= h * t1
    v[j, 1] += h * t1
    k = h / q
    if dim == 2:
        dz = k * (e[0] * t1 - e[1] * t0)
        s[i, 0] += dz
        s[j, 0] += dz
        return
    v[i, 2] -= h * t2
    v[j, 2] += h * t2
    d0 = k * (e[1] * t2 - e[2] * t1)
    d1 = k * (e[2] * t0 - e[0] * t2)
    d2 = k * (e[0] * t1 - e[1] * t0)
    s[i, 0] += d0
    s[j, 0] += d0
    s[i, 1] += d1
    s[j, 1] += d1
    s[i, 2] += d2
    s[j, 2] += d2


@njit(cache=True)
def _run(v, s, x, since, touched, clock, eps, roughness, xi, kick_rate, collisions, state):
    """Run until ``collisions`` more collisions. ``clock`` = [t, G, next kick time];
    ``state`` = [majorant updates]; ``s`` the spins and ``roughness`` as for
    :func:`_spin_kick` (smooth: ``roughness[0]`` = 0 and ``s`` is not touched). Continuous
    noise if kick_rate is 0, discrete kicks else (on the velocities only). ``x`` (n, d): the
    displacements, each particle's flight added (from ``since``, the time of its last velocity
    change) before its velocity changes; not tracked if ``x`` has one row for n > 1."""
    n, dim = v.shape
    track = x.shape[0] == n
    rough = roughness[0] != 0.0
    cd = 2.0 if dim == 2 else math.pi
    t, big = clock[0], clock[1]
    next_kick = clock[2]
    g = np.empty(dim)
    e = np.empty(dim)
    done = 0
    kick_spread = math.sqrt(xi / kick_rate) if kick_rate > 0.0 else 0.0
    continuous = xi > 0.0 and kick_rate == 0.0
    while done < collisions:
        t += 2.0 / ((n - 1) * cd * big)
        while kick_rate > 0.0 and next_kick <= t:
            k = np.random.randint(n)
            if track:
                _flush(k, next_kick, v, x, since)
            for a in range(dim):
                v[k, a] += kick_spread * np.random.standard_normal()
            next_kick += -math.log(1.0 - np.random.random()) / (kick_rate * n)
        i = np.random.randint(n)
        j = np.random.randint(n - 1)
        if j >= i:
            j += 1
        if continuous:
            _catch_up(i, t, v, touched, xi, dim)
            _catch_up(j, t, v, touched, xi, dim)
        gabs = 0.0
        for a in range(dim):
            g[a] = v[i, a] - v[j, a]
            gabs += g[a] * g[a]
        gabs = math.sqrt(gabs)
        if gabs > big:
            big = 1.2 * gabs
            state[0] += 1
        if np.random.random() * big >= gabs:
            continue
        if track:
            _flush(i, t, v, x, since)
            _flush(j, t, v, x, since)
        _direction(g, gabs, dim, e)
        gn = 0.0
        for a in range(dim):
            gn += g[a] * e[a]
        f = 0.5 * (1.0 + eps) * gn
        for a in range(dim):
            v[i, a] -= f * e[a]
            v[j, a] += f * e[a]
        if rough:
            # g is the relative velocity before the normal kick: its tangential part is the
            # same after it
            _spin_kick(i, j, v, s, e, g, gn, eps, roughness, dim)
        done += 1
    clock[0], clock[1], clock[2] = t, big, next_kick


@njit(cache=True)
def _flush_all(v, x, since, t):
    for i in range(v.shape[0]):
        _flush(i, t, v, x, since)


@njit(cache=True)
def _fluxes(v, out):
    """Into ``out``: :func:`edmd.moments.kinetic_shear_stress` (the first 2 or 5 entries) and
    :func:`edmd.moments.kinetic_heat_flux` (the last d) of unit masses: the same definitions,
    compiled because a Green–Kubo run samples them every few collisions (a test holds them
    equal)."""
    n, dim = v.shape
    mean = _mean_velocity(v)
    # the speed scale first, so that a long-cooled gas neither underflows nor loses digits
    scale = 0.0
    for i in range(n):
        for a in range(dim):
            scale = max(scale, abs(v[i, a] - mean[a]))
    stress = np.zeros((dim, dim))  # Σ c_a c_b
    energy_flux = np.zeros(dim)  # Σ c c²/2
    c = np.zeros(dim)
    for i in range(n):
        c2 = 0.0
        for a in range(dim):
            c[a] = (v[i, a] - mean[a]) / scale
            c2 += c[a] * c[a]
        for a in range(dim):
            for b in range(a, dim):
                stress[a, b] += c[a] * c[b]
            energy_flux[a] += 0.5 * c2 * c[a]
    trace = stress[0, 0] + stress[1, 1] + (stress[2, 2] if dim == 3 else 0.0)
    per_t = dim / trace  # 1/(N T)
    out[0] = stress[0, 1] * per_t
    if dim == 2:
        out[1] = 0.5 * (stress[0, 0] - stress[1, 1]) * per_t
        first_heat = 2
    else:
        out[1] = stress[0, 2] * per_t
        out[2] = stress[1, 2] * per_t
        out[3] = 0.5 * (stress[0, 0] - stress[1, 1]) * per_t
        out[4] = (stress[0, 0] + stress[1, 1] - 2.0 * stress[2, 2]) / (2.0 * math.sqrt(3.0)) * per_t
        first_heat = 5
    # Σ c (c²/2 − (d+2) T/2) = Σ c c²/2, since Σ c = 0; over N T^(3/2), T = trace/(d N)
    temperature = trace / (dim * n)
    for a in range(dim):
        out[first_heat + a] = energy_flux[a] / (n * temperature**1.5)


@njit(cache=True)
def _catch_up_all(v, touched, t, xi):
    for i in range(v.shape[0]):
        _catch_up(i, t, v, touched, xi, v.shape[1])


def _spin_moments(v, s, q, dim):
    """T_rot and the cumulants (a2_tr, a2_rot, a11) of one sample (unit masses, I = q)."""
    tr2 = np.sum((v - v.mean(axis=0)) ** 2, axis=1)
    rot2 = q * np.sum(s * s, axis=1)
    a2_tr, a2_rot, a11 = spin_cumulants(tr2, rot2, dim)
    return float(rot2.mean() / s.shape[1]), float(a2_rot[0]), float(a11[0])


def homogeneous(
    n: int,
    dim: int,
    restitution: float,
    *,
    collisions_per_particle: float,
    driving: WhiteNoise | None = None,
    kick_rate: float | None = None,
    roughness: RoughnessModel | float | None = None,
    spin_temperature: float = 1.0,
    track_displacements: bool = False,
    stress_every: float | None = None,
    sample_every: float = 1.0,
    seed: int = 0,
) -> DSMCRun:
    """A homogeneous DSMC run of ``n`` particles from a Maxwellian at T = 1, sampled every
    ``sample_every`` collisions per particle for ``collisions_per_particle`` of them.

    ``restitution`` ε ∈ [0, 1]; ``driving`` None (free cooling) or a :class:`edmd.WhiteNoise`
    (its ``strength`` ξ0² in this module's units; its ``rate`` is ignored unless ``kick_rate``
    is given, which makes the noise discrete kicks at that rate per particle, as in the
    engine). ``roughness`` (an :mod:`edmd.roughness` model or a constant β, as for
    :class:`edmd.Simulation`) makes the particles rough, of equal diameters, with spins from a
    Maxwellian at T_rot = ``spin_temperature``; the noise acts on the velocities only.
    ``track_displacements`` integrates each particle's free flights (not with continuous
    noise, whose velocities change between collisions) and samples the mean squared
    displacement ``msd``: the Boltzmann equation's self-diffusion, D = lim MSD/(2 d t).
    ``stress_every`` (collisions per particle; it must divide ``sample_every``) samples the
    kinetic shear stress and heat flux in units of T and T^(3/2),
    :func:`edmd.moments.kinetic_shear_stress` and ``kinetic_heat_flux`` (the Green–Kubo
    integrands of the shear viscosity and the thermal conductivity,
    :func:`edmd.analysis.transport.green_kubo`), that often: compiled, so it can be much more
    often than the other samples.
    Deterministic for a given ``seed`` within one process (Numba's generator).

    Example: the white-noise steady state of spheres at ε = 0.8::

        run = homogeneous(20000, 3, 0.8, collisions_per_particle=500,
                          driving=edmd.WhiteNoise(1.0, 1.0))
        block_average(run.after(50.0))  # edmd.analysis.eos.block_average

    and the two-temperature cooling state of rough spheres at ε = 0.9, β = 0.5::

        run = homogeneous(20000, 3, 0.9, collisions_per_particle=40, roughness=0.5)
        run.temperature_ratio[run.c >= 10].mean()
    """
    if dim not in (2, 3):
        raise InvalidParameterError(f"dim must be 2 or 3, got {dim!r}")
    if not (int(n) == n and n >= 2):
        raise InvalidParameterError(f"DSMC needs n >= 2 particles, got {n!r}")
    eps = float(restitution)
    if not (0.0 <= eps <= 1.0):
        raise InvalidParameterError(f"restitution must be in [0, 1], got {restitution!r}")
    if driving is not None and not isinstance(driving, WhiteNoise):
        raise InvalidParameterError(
            f"DSMC drives only with edmd.WhiteNoise, got {type(driving).__name__}"
        )
    if kick_rate is not None and (driving is None or not (kick_rate > 0 and kick_rate < np.inf)):
        raise InvalidParameterError(
            f"kick_rate needs driving=WhiteNoise(...) and a positive finite rate, got {kick_rate!r}"
        )
    if not (collisions_per_particle > 0 and sample_every > 0):
        raise InvalidParameterError("collisions_per_particle and sample_every must be > 0")
    if track_displacements and driving is not None and kick_rate is None:
        raise InvalidParameterError(
            "track_displacements needs straight free flights: not with continuous white noise "
            "(give kick_rate for the engine's discrete kicks)"
        )
    model = as_roughness(roughness)
    if not (spin_temperature > 0 and math.isfinite(spin_temperature)):
        raise InvalidParameterError(
            f"spin_temperature must be positive and finite, got {spin_temperature!r}"
        )
    _, beta0, q, friction = model.lower(dim)  # kind, β0, q, μ (μ only Walton's)
    rough = model.rough
    q = float(q) if rough else 1.0
    walton = isinstance(model, Walton)
    kernel_roughness = np.array([float(rough), beta0, q, friction, float(walton)])
    n = int(n)
    xi = 0.0 if driving is None else float(driving.strength)
    rate = 0.0 if kick_rate is None else float(kick_rate)
    _seed(int(seed))
    rng = np.random.default_rng(seed)
    v = rng.standard_normal((n, dim))
    v -= v.mean(axis=0)
    f = 1 if dim == 2 else 3
    # spins s = (σ/2) ω: T_rot = I ω²/f = q s²/f with m = 1
    s = rng.standard_normal((n, f)) * math.sqrt(spin_temperature / q) if rough else np.zeros((1, f))
    touched = np.zeros(n)
    rows = n if track_displacements else 1
    x, since = np.zeros((rows, dim)), np.zeros(rows)
    clock = np.array([0.0, _majorant(v), 0.0])
    if rate > 0.0:
        clock[2] = rng.exponential(1.0 / (rate * n))
    state = np.zeros(1, np.int64)
    per_sample = max(1, int(round(sample_every * n / 2)))
    samples = int(collisions_per_particle / sample_every)
    cs, times = [0.0], [0.0]
    temps, a2s = [kinetic_temperature(v)], [sonine_a2(v)]
    spin_rows = [_spin_moments(v, s, q, dim)] if rough else []
    msd = [0.0]
    flux_rows = []  # the shear stress's 2 (2D) or 5 (3D) components, then the heat flux's d
    flux_samples, per_flux = 1, per_sample  # flux samples per sample, collisions between them
    continuous = xi > 0.0 and rate == 0.0
    if stress_every is not None:
        per_flux = max(1, int(round(stress_every * n / 2)))
        if not (stress_every > 0 and per_sample % per_flux == 0):
            raise InvalidParameterError(
                f"stress_every must divide sample_every: {per_sample} collisions between "
                f"samples, {per_flux} between stress samples (stress_every={stress_every!r})"
            )
        flux_samples = per_sample // per_flux
        row = np.empty((5 if dim == 3 else 2) + dim)
        _fluxes(v, row)
        flux_rows.append(row.copy())
    scaled = False
    for k in range(1, samples + 1):
        for _ in range(flux_samples):
            _run(v, s, x, since, touched, clock, eps, kernel_roughness, xi, rate, per_flux, state)
            if stress_every is not None:
                if continuous:
                    # every particle's Brownian increment up to now first (exact)
                    _catch_up_all(v, touched, clock[0], xi)
                _fluxes(v, row)
                flux_rows.append(row.copy())
        if continuous:
            _catch_up_all(v, touched, clock[0], xi)
        T = kinetic_temperature(v)
        cs.append(2.0 * k * per_sample / n)
        times.append(np.nan if scaled else clock[0])
        temps.append(T)
        a2s.append(sonine_a2(v))
        if rough:
            spin_rows.append(_spin_moments(v, s, q, dim))
        if track_displacements:
            _flush_all(v, x, since, clock[0])
            msd.append(float(np.mean(np.sum((x - x.mean(axis=0)) ** 2, axis=1))))
        if driving is None and T < _T_FLOOR:
            # free cooling: back to T_tr = 1 (spins by the same factor, so the ratio stays); the
            # time is no longer meaningful. The centre-of-mass velocity goes first, as the
            # engine's rescaling removes it: the round-off momentum does not cool, so each
            # rescaling would otherwise blow it up against the thermal speeds, until after a few
            # it swamps them (measured: spheres at ε = 0.8 froze into a2 = −0.4 after
            # c ≈ 1100)
            v -= v.mean(axis=0)
            v *= 1.0 / math.sqrt(T)
            s *= 1.0 / math.sqrt(T)
            scaled = True
        clock[1] = _majorant(v)
    spins = np.array(spin_rows).reshape(-1, 3) if rough else None
    return DSMCRun(
        dim=dim,
        n=n,
        restitution=eps,
        c=np.array(cs),
        time=np.array(times),
        temperature=np.array(temps),
        a2=np.array(a2s),
        majorant_updates=int(state[0]),
        rotational_temperature=None if spins is None else spins[:, 0],
        a2_rotational=None if spins is None else spins[:, 1],
        a11=None if spins is None else spins[:, 2],
        msd=np.array(msd) if track_displacements else None,
        stress=np.array(flux_rows)[:, :-dim] if stress_every is not None else None,
        heat_flux=np.array(flux_rows)[:, -dim:] if stress_every is not None else None,
        stress_step=2.0 * per_flux / n if stress_every is not None else None,
    )
