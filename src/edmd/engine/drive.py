"""Random kicks: the stochastic (white-noise) thermostat of a driven granular gas, as events of
the one dispatch (:mod:`edmd.driving` is the Python side: the model and its checks).

Every particle carries a Poisson clock of rate λ/2 in true time (``Events.kick_at`` holds the
engine time it next rings). When it rings, the particle i and a partner j drawn uniformly among
the others receive opposite momentum kicks ±Δp, each component Gaussian with variance
(2 μ_ij)² ξ0² / λ (μ_ij the reduced mass). Total momentum is kept exactly; each particle takes
part in kicks at rate λ on average, so that for equal masses its velocity receives white noise
of strength ξ0²: d⟨v²⟩/dt = d ξ0², dT/dt = m ξ0² from the kicks alone (Williams & MacKintosh,
Phys. Rev. E 54, R9 (1996); van Noije, Ernst, Trizac & Pagonabarraga, Phys. Rev. E 59, 4326
(1999)). Kicks much more frequent than collisions (λ ≫ the collision frequency) approach the
white-noise limit.

The Andersen thermostat (kind KIND_ANDERSEN) uses the same clocks at rate ν per particle: a
ring redraws the particle's velocity from the Maxwell distribution at the bath temperature.

``Drive.params`` holds (kind, first, second): (1, ξ0², λ) for white noise, (2, T_bath, ν) for
Andersen (:meth:`edmd.driving.WhiteNoise.lower`).

The partner is drawn by its *user* index (``Drive.engine_of`` maps it to its storage slot), so
that a re-sort of the storage (:mod:`edmd.engine.storage`) does not change the run.
"""

import numpy as np

from .geometry import advance
from .jit import kernel
from .layout import V
from .state import ENERGY, SCALE
from .walls import gaussian, uniform

# The driving kinds, defined here once (edmd.driving lowers its models to them).
KIND_WHITE_NOISE = 1
KIND_ANDERSEN = 2


@kernel(inline="always")
def driven(ev):
    """True if the gas is driven by kicks (the kick clocks have rows)."""
    return ev.kick_at.shape[0] > 0


@kernel(inline="always")
def next_kick(t, drive, scale):
    """The engine time of the next ring of a particle's Poisson clock after engine time t: rate
    λ/2 for white noise (each ring kicks two), ν for Andersen (true time; engine durations are
    true ones / S)."""
    rate = drive.params[2] * (0.5 if drive.params[0] == KIND_WHITE_NOISE else 1.0)
    return t - np.log1p(-uniform(drive.rng)) / (rate * scale)


@kernel()
def start_kicks(t, ev, drive, scale):
    """Draw every particle's first kick time after engine time t."""
    for i in range(ev.kick_at.shape[0]):
        ev.kick_at[i] = next_kick(t, drive, scale)


@kernel(inline="always")
def on_bath(i, te, par, ev, sc, drive, grid):
    """Andersen: particle i (synchronised to engine time te) takes a velocity drawn from the
    Maxwell distribution at the bath temperature (in the lab: under gravity the falling frame's
    g te is taken off); its clock is wound for its next ring."""
    P, fs, g = par.P, sc.fs, grid.gravity
    scale = fs[SCALE]
    m = par.mass[i]
    spread = np.sqrt(drive.params[1] / m) * scale
    gained = 0.0
    for k in range(grid.box.shape[0]):
        before = P[i, V + k] + g[k] * te
        after = spread * gaussian(drive.rng)
        gained += 0.5 * m * (after * after - before * before)
        P[i, V + k] = after - g[k] * te
    fs[ENERGY] += gained
    drive.work[0] += gained / (scale * scale)
    drive.kicks[0] += 1
    par.ncoll[i] += 1
    ev.kick_at[i] = next_kick(te, drive, scale)


@kernel(inline="always")
def on_kick(i, te, par, ev, sc, drive, grid):
    """Particle i's kick clock rings at engine time te (i is synchronised). White noise: i and
    a random partner get opposite kicks; Andersen: :func:`on_bath`. i's clock is wound for its
    next ring. Returns the partner to re-predict besides i (−1: none). The collision counts of
    the particles kicked, the stamps of other particles' events with them, grow."""
    if drive.params[0] == KIND_ANDERSEN:
        on_bath(i, te, par, ev, sc, drive, grid)
        return -1
    P, mass, order = par.P, par.mass, par.order
    n = P.shape[0]
    dim = grid.box.shape[0]
    fs = sc.fs
    scale = fs[SCALE]
    # a partner among the other n - 1 user indices
    u = int(uniform(drive.rng) * (n - 1))
    if u >= order[i]:
        u += 1
    j = drive.engine_of[u]
    advance(j, te, P, dim)
    mi = mass[i]
    mj = mass[j]
    mu = mi * mj / (mi + mj)
    # momentum kick in engine units (engine velocities are S x true ones)
    spread = 2.0 * mu * np.sqrt(drive.params[1] / drive.params[2]) * scale
    gained = 0.0
    for k in range(dim):
        dp = spread * gaussian(drive.rng)
        vi = P[i, V + k]
        vj = P[j, V + k]
        ui = vi + dp / mi
        uj = vj - dp / mj
        gained += 0.5 * (mi * (ui * ui - vi * vi) + mj * (uj * uj - vj * vj))
        P[i, V + k] = ui
        P[j, V + k] = uj
    fs[ENERGY] += gained
    drive.work[0] += gained / (scale * scale)
    drive.kicks[0] += 1
    par.ncoll[i] += 1
    par.ncoll[j] += 1
    ev.kick_at[i] = next_kick(te, drive, scale)
    return j
