"""Rough, spinning disks cooling freely: the two-temperature homogeneous cooling state.

Usage:  python examples/rough.py OUTDIR [--quick]

Inelastic (ε = 0.9) rough disks in 2D with a constant tangential restitution β = −0.5, 0, 0.5
and 1, started with equal translational and rotational temperatures T_tr = T_rot = 1. Each
collision passes energy between translation and rotation, and the gas settles into a
homogeneous cooling state in which both temperatures fall at the same rate and their ratio
r = T_rot/T_tr is fixed; the Maxwellian kinetic theory gives r and the cooling rate per
collision (Huthmann & Zippelius, Phys. Rev. E 56, R6275 (1997); Luding, Huthmann, McNamara &
Zippelius, Phys. Rev. E 58, 3416 (1998): ``edmd.analysis.theory.rough_hcs_temperature_ratio``
and ``rough_hcs_cooling_rate_per_collision``).

Writes rough_hcs.png into OUTDIR (left: T_tr and T_rot against collisions per particle c;
right: r against c with the theory values and with DSMC of the Boltzmann equation from the
same start, ``edmd.dsmc``) and prints, per β, the mean ratio over the second half with its
block error, the theory, the cooling rates and DSMC's ratio. N = 2000 to c = 60 takes a few
seconds on one core once the engine is compiled; --quick (N = 500, c = 50) about two.

The gas is dilute (η = 0.01) on purpose: the homogeneous cooling state is unstable to shear
modes (vortices) and clusters in boxes many mean free paths λ across, and L/λ grows as
√(N η). With N = 2000 at η = 0.1 vortices appear after c ≈ 10, T_tr then includes their slowly
decaying flow, and T_rot/T_tr drifts far below the theory; at η = 0.01 (L ≈ 400, λ ≈ 28) the
gas stays homogeneous to c = 60. Measured (N = 2000): r within 5 % of the Maxwellian theory
for every β, the cooling rates within 1 %. The Maxwellian theory leaves out the non-Gaussian
corrections (Santos, Kremer & dos Santos, Phys. Fluids 23, 030604 (2011)); DSMC keeps them,
and the engine's ratio follows DSMC's, not the theory's.
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import edmd  # noqa: E402
from edmd import dsmc  # noqa: E402
from edmd.analysis import theory  # noqa: E402
from edmd.analysis.rotation import temperature_ratio  # noqa: E402
from edmd.observe import Every, ThermoLog  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "rough-figures"
quick = "--quick" in sys.argv
os.makedirs(out, exist_ok=True)
N, C_END = (500, 50.0) if quick else (2000, 60.0)
EPS, DIM, ETA = 0.9, 2, 0.01
BETAS = (-0.5, 0.0, 0.5, 1.0)


def rough_model(beta: float) -> edmd.ConstantRoughness:
    return edmd.ConstantRoughness(beta)  # q = 1/2: uniform disks


def cool(beta: float) -> np.recarray:
    """The thermo log of one freely cooling gas of rough disks with tangential restitution
    ``beta``, sampled every half collision per particle up to c = C_END."""
    rough = rough_model(beta)
    state = edmd.State.random(
        N, DIM, packing_fraction=ETA, seed=7, spin_temperature=1.0, inertia=rough.shape_factor(DIM)
    )
    sim = edmd.Simulation(state, EPS, roughness=rough)
    log = ThermoLog(Every(per_particle=0.5))
    sim.attach(log)
    sim.run(collisions=int(C_END * N / 2))
    return log.to_records()


fig, ax = plt.subplots(1, 2, figsize=(10, 4.0), constrained_layout=True)
print(f"rough disks, ε = {EPS}, N = {N}, η = {ETA}: T_rot/T_tr over c >= {C_END / 2:g}")
print("   β    ratio (sim)        theory   deviation   -dlnT/dc (sim)  theory   ratio (DSMC)")
for k, beta in enumerate(BETAS):
    rec = cool(beta)
    c, t_tr, t_rot = rec.collisions_per_particle, rec.T_translational, rec.T_rotational
    r_th = float(theory.rough_hcs_temperature_ratio(EPS, beta, DIM))
    rate_th = float(theory.rough_hcs_cooling_rate_per_collision(EPS, beta, DIM))
    res = temperature_ratio(c, t_tr, t_rot, c_min=C_END / 2, theory=r_th)
    late = c >= C_END / 2
    rate = -np.polyfit(c[late], np.log(t_tr[late]), 1)[0]
    # the Boltzmann equation from the same start (T_tr = T_rot = 1), 10⁴ particles
    boltzmann = dsmc.homogeneous(
        10_000, DIM, EPS, collisions_per_particle=C_END, roughness=rough_model(beta), seed=k
    )
    r_dsmc = boltzmann.temperature_ratio[boltzmann.c >= C_END / 2].mean()
    print(
        f"{beta:5.1f}  {res.mean:.4f} ± {res.mean_err:.4f}   {r_th:.4f}   "
        f"{100 * (res.mean / r_th - 1):+6.1f} %     {rate:.4f}          {rate_th:.4f}   "
        f"{r_dsmc:.4f}"
    )
    col = f"C{k}"
    ax[0].semilogy(c, t_tr, color=col, lw=1.2, label=f"β = {beta:g}")
    ax[0].semilogy(c, t_rot, color=col, lw=1.0, ls="--")
    ax[1].plot(c, rec.T_ratio, color=col, lw=1.0, label=f"β = {beta:g}")
    ax[1].axhline(r_th, color=col, lw=0.8, ls=":")
    ax[1].plot(boltzmann.c, boltzmann.temperature_ratio, color="k", lw=0.6, alpha=0.6)
ax[0].set_xlabel("collisions per particle c")
ax[0].set_ylabel("temperature (solid: $T_{tr}$, dashed: $T_{rot}$)")
ax[0].legend(frameon=False, fontsize=8)
ax[1].set_xlabel("collisions per particle c")
ax[1].plot([], [], color="k", lw=0.6, alpha=0.6, label="DSMC (Boltzmann)")
ax[1].plot([], [], color="k", lw=0.8, ls=":", label="Maxwellian theory")
ax[1].set_ylabel("$T_{rot}/T_{tr}$")
ax[1].legend(frameon=False, fontsize=8, ncol=2)
fig.suptitle(f"homogeneous cooling of rough disks: ε = {EPS}, N = {N}, η = {ETA}", fontsize=10)
fig.savefig(os.path.join(out, "rough_hcs.png"), dpi=120)
print("wrote", os.path.join(out, "rough_hcs.png"))
