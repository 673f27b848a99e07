"""The shear viscosity of a freely cooling granular gas against the elastic gas's.

Usage:  python examples/hcs_viscosity.py OUTDIR [--quick]

A cooling gas has no steady state in time, but it has one in the collisions per particle c:
the stress in units of the temperature, X = Σ m c_x c_y/(N T), is stationary. It relaxes at
ν_η − ζ per collision, while Chapman–Enskog theory gives η = p/(ν_η − ζ/2) (Brey, Dufty, Kim &
Santos, Phys. Rev. E 58, 4638 (1998)). The Green–Kubo integral of X weighted by e^(−ζτ/2)
therefore measures η of the homogeneous cooling state, in units of p/ω (ω the collision
frequency): N ∫ C = η ω/p (``edmd.analysis.transport.green_kubo``).

For smooth inelastic spheres at ε = 1, 0.9, 0.8, 0.7 and 0.6, this script measures it two ways:
- homogeneous DSMC of the Boltzmann equation (``edmd.dsmc``, 2000 particles, 2 × 10⁴ collisions
  each);
- the engine at η = 0.01 (1000 spheres in a box of 3 mean free paths, far below the critical
  length; 4 replicas of 2500 collisions per particle; elastic, 0.8 and 0.6 only).

Both are drawn over η_HCS/η_elastic from the theory, ``theory.hcs_viscosity_ratio``, which is
1 at ε = 1. The elastic gas sits 1.6 % above its first Sonine value, the known higher-Sonine
factor of hard spheres.

Writes hcs_viscosity.png into OUTDIR and prints a table: N ∫ C over the elastic first Sonine
1/ν_η, with its error, for DSMC and the engine. This takes about 6 minutes on one core;
--quick (DSMC only, 500 particles, 5000 collisions each) takes about 15 s.
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import edmd  # noqa: E402
from edmd import dsmc  # noqa: E402
from edmd.analysis import theory, transport  # noqa: E402
from edmd.moments import kinetic_shear_stress  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "hcs-viscosity-figures"
quick = "--quick" in sys.argv
os.makedirs(out, exist_ok=True)
DIM, STEP, MAX_LAG = 3, 0.1, 8.0
EPS = (1.0, 0.9, 0.8, 0.7, 0.6)
ENGINE_EPS = () if quick else (1.0, 0.8, 0.6)
N_DSMC, C_DSMC = (500, 5000) if quick else (2000, 20000)
NU = float(theory.stress_relaxation_rate_per_collision(1.0, DIM))  # 0.8 per collision


def weight(eps: float) -> float:
    """ζ/2: the weight's rate, from the cooling rate per collision (Maxwellian)."""
    return float(theory.haff_cooling_rate_per_collision(eps, DIM)) / 2


def dsmc_value(eps: float) -> tuple[float, float]:
    """N ∫ C from DSMC, with its block error, from c = 20 on."""
    run = dsmc.homogeneous(
        N_DSMC, DIM, eps, collisions_per_particle=C_DSMC, sample_every=10, stress_every=STEP
    )
    gk = transport.green_kubo(
        run.stress[int(20 / STEP) :], STEP, max_lag=MAX_LAG, decay=weight(eps), blocks=10
    )
    return N_DSMC * gk.integral, N_DSMC * gk.integral_err


def engine_value(eps: float, n=1000, replicas=4, cpp=2500) -> tuple[float, float]:
    """N ∫ C from the engine at η = 0.01, with the error over replicas."""
    model = {} if eps == 1.0 else {"restitution": eps, "rescale_every": 20 * n}
    series = []
    for seed in range(replicas):
        sim = edmd.Simulation(edmd.State.random(n, DIM, packing_fraction=0.01, seed=seed), **model)
        sim.run(collisions=10 * n)
        rows = []
        for _ in range(int(cpp / STEP)):
            sim.run(collisions=int(round(STEP * n / 2)))
            rows.append(kinetic_shear_stress(sim.velocities))
        series.append(rows)
    gk = transport.green_kubo(np.array(series), STEP, max_lag=MAX_LAG, decay=weight(eps))
    return n * gk.integral, n * gk.integral_err


print("spheres: N ∫ C (Green–Kubo, weight exp(−ζτ/2)) over the elastic first Sonine 1/ν_η")
print("   ε    theory (Maxwellian)   DSMC               edmd (η = 0.01)")
rows = []
for eps in EPS:
    th = float(theory.hcs_viscosity_ratio(eps, DIM))
    d, d_err = (x * NU for x in dsmc_value(eps))
    e, e_err = (x * NU for x in engine_value(eps)) if eps in ENGINE_EPS else (np.nan, np.nan)
    rows.append((eps, th, d, d_err, e, e_err))
    engine_text = f"{e:.4f} ± {e_err:.4f}" if np.isfinite(e) else "-"
    print(f"{eps:5.2f}  {th:.4f}                {d:.4f} ± {d_err:.4f}    {engine_text}")

rows = np.array(rows)
grid = np.linspace(0.55, 1.0, 50)
fig, ax = plt.subplots(figsize=(5.5, 4.0), constrained_layout=True)
ax.plot(grid, theory.hcs_viscosity_ratio(grid, DIM), "k-", lw=1, label="Brey et al. (Maxwellian)")
ax.plot(grid, 1.016 * theory.hcs_viscosity_ratio(grid, DIM), "k:", lw=1, label="× 1.016")
ax.errorbar(rows[:, 0], rows[:, 2], rows[:, 3], fmt="o", color="C0", label="DSMC")
engine = np.isfinite(rows[:, 4])
if engine.any():
    ax.errorbar(
        rows[engine, 0] + 0.005,
        rows[engine, 4],
        rows[engine, 5],
        fmt="s",
        color="C1",
        label="edmd, η = 0.01",
    )
ax.set_xlabel("coefficient of restitution ε")
ax.set_ylabel("η ν_η(1)/p")
ax.set_title("shear viscosity of the cooling gas (spheres), over 1/ν_η(1)", fontsize=9)
ax.legend(frameon=False, fontsize=8)
fig.savefig(os.path.join(out, "hcs_viscosity.png"), dpi=120)
print("wrote", os.path.join(out, "hcs_viscosity.png"))
