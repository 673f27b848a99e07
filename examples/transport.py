"""Shear viscosity, thermal conductivity and self-diffusion of the hard-sphere fluid against
Enskog's theory.

Usage:  python examples/transport.py OUTDIR [--quick] [--dim 2]

For each packing fraction an elastic gas of hard spheres (3D, N = 250) runs with
``transport=True``. The engine keeps the Einstein–Helfand moments exactly, and
``edmd.analysis.transport`` turns their spread into η and λ with errors over 16 blocks.
Enskog's values come from ``edmd.analysis.theory.enskog_shear_viscosity`` and
``enskog_thermal_conductivity`` (Chapman & Cowling, §16.5; for disks Gass, J. Chem. Phys.
54, 1898 (1971)).

``--dim 2`` does the same for hard disks (N = 250; transport_2d.png). In 2D the fluxes'
correlations decay only as 1/t (the long-time tails), so the measured coefficients can creep
up with the fit lags and the box size where Enskog has no such term. At η = 0.1 (N = 256, the
slow test in tests/analysis/test_transport.py) fit lags from 10–30 up to 40–120 mean free
times agree within the errors: the periodic box cuts the tails off after a sound crossing.

Writes transport.png into OUTDIR (η/η_E, λ/λ_E and D/D_E against the packing fraction) and
prints one row per density: η, λ, their errors and their ratios to Enskog, and D/D_E (the
mean-squared displacement of the same run, fit lags 10–100 mean free times; in 3D also with
Yeh & Hummer's correction for the periodic box, ξ T/(6π η L) with the measured η: in a box
of 250 spheres it is 5–20 % of D). At low density the measured
values are at Enskog's within a few per cent. At higher density the viscosity rises above it
(correlated collisions, the "ring" terms Enskog leaves out; Alder, Gass & Wainwright, J.
Chem. Phys. 53, 3813 (1970)): the departures are measured, not tuned away. The full run takes
about 4 minutes on one core once the engine is compiled; --quick (two densities, shorter runs)
about 20 s, with errors of 5–10 %.

The fit lags are set in mean free times, 10 to 30. The heat flux decorrelates more slowly than
the stress: at η = 0.05 a fit over 4–12 mean free times gave λ/λ_E = 0.973 ± 0.020 (N = 1000),
and one over 10–30 gave 1.007 ± 0.042. Longer lags only add noise.
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import edmd  # noqa: E402
from edmd.analysis import structure, theory, transport  # noqa: E402
from edmd.observe import Every, HelfandLog, PositionSampler  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "transport-figures"
quick = "--quick" in sys.argv
DIM = int(sys.argv[sys.argv.index("--dim") + 1]) if "--dim" in sys.argv else 3
os.makedirs(out, exist_ok=True)
N = 250
ETAS = (0.1, 0.25) if quick else (0.05, 0.1, 0.2, 0.3, 0.4)
#: run length in mean free times
FREE_TIMES = 4000 if quick else 30000


#: Yeh & Hummer's finite-size coefficient of self-diffusion in a cubic periodic box,
#: D(L) = D − ξ T/(6π η L) with ξ = 2.837297 (J. Phys. Chem. B 108, 15873 (2004))
YEH_HUMMER_XI = 2.837297


def measure(eta: float):
    """η and λ (a TransportResult), the self-diffusion coefficient with its error and the box
    side of an elastic gas of spheres (or disks) at packing fraction ``eta`` (T = 1), one run."""
    state = edmd.State.random(N, DIM, packing_fraction=eta, seed=1)
    tau = float(theory.mean_free_time(eta, 1.0, dim=DIM))
    sim = edmd.Simulation(state, transport=True)
    sim.run(time=30 * tau)  # forget the start
    log = HelfandLog(Every(time=0.2 * tau))
    positions = PositionSampler(Every(time=5 * tau))
    sim.attach(log)
    sim.attach(positions)
    sim.run(time=FREE_TIMES * tau)
    x = positions.unwrapped()
    fit = structure.diffusion_coefficient(
        x, np.arange(len(x)) * 5 * tau, t_min=10 * tau, t_max=100 * tau, blocks=8
    )
    r = transport.from_log(log, fit_range=(10 * tau, 30 * tau))
    return r, fit.D, fit.D_err, float(state.box[0])


rows = []
print(
    " eta   viscosity          eta/eta_E        conductivity       lambda/lambda_E    "
    "D/D_E" + ("  (Yeh-Hummer)" if DIM == 3 else "")
)
for eta in ETAS:
    r, diff, diff_err, box = measure(eta)
    visc = float(theory.enskog_shear_viscosity(eta, r.temperature, dim=DIM))
    cond = float(theory.enskog_thermal_conductivity(eta, r.temperature, dim=DIM))
    d_e = float(theory.enskog_self_diffusion(eta, r.temperature, dim=DIM))
    # in 3D, the box's hydrodynamic drag on a diffusing particle, with the measured viscosity
    corrected = diff + (
        YEH_HUMMER_XI * r.temperature / (6 * np.pi * r.viscosity * box) if DIM == 3 else 0.0
    )
    rows.append(
        (
            eta,
            r.viscosity / visc,
            r.viscosity_err / visc,
            r.conductivity / cond,
            r.conductivity_err / cond,
            diff / d_e,
            diff_err / d_e,
            corrected / d_e,
        )
    )
    print(
        f"{eta:5.2f}  {r.viscosity:.4f} ± {r.viscosity_err:.4f}  "
        f"{r.viscosity / visc:.3f} ± {r.viscosity_err / visc:.3f}    "
        f"{r.conductivity:.4f} ± {r.conductivity_err:.4f}  "
        f"{r.conductivity / cond:.3f} ± {r.conductivity_err / cond:.3f}    "
        f"{diff / d_e:.3f} ± {diff_err / d_e:.3f}"
        + (f"  ({corrected / d_e:.3f})" if DIM == 3 else "")
    )

a = np.array(rows)
fig, ax = plt.subplots(figsize=(5.2, 3.6), constrained_layout=True)
ax.errorbar(a[:, 0], a[:, 1], a[:, 2], fmt="o-", capsize=3, label="shear viscosity η/η_E")
ax.errorbar(a[:, 0], a[:, 3], a[:, 4], fmt="s-", capsize=3, label="thermal conductivity λ/λ_E")
ax.errorbar(
    a[:, 0], a[:, 5], a[:, 6], fmt="^:", mfc="none", capsize=3, label="self-diffusion D/D_E"
)
if DIM == 3:
    ax.plot(a[:, 0], a[:, 7], "^-", color="C2", label="D/D_E, box-size corrected")
ax.axhline(1.0, color="k", lw=0.8)
ax.set_xlabel("packing fraction η")
ax.set_ylabel("measured / Enskog")
particles = "hard spheres" if DIM == 3 else "hard disks"
ax.set_title(f"{particles}, N = {N}: transport coefficients against Enskog", fontsize=9)
ax.legend(fontsize=8)
figure = os.path.join(out, "transport.png" if DIM == 3 else "transport_2d.png")
fig.savefig(figure, dpi=120)
print(f"wrote {figure}")
