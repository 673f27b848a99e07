"""Beyond the periodic box: a gas between a hot and a cold wall, a vibrated bed under gravity,
and a granular gas heated by white noise against kinetic theory.

Usage:  python examples/driven.py OUTDIR [--quick] [--wall sawtooth|sinusoidal]

Writes walls_profiles.png, vibrated_bed.png and white_noise.png into OUTDIR and prints the
numbers they show (about a minute on one core; --quick in a few seconds). ``--wall
sinusoidal`` vibrates the bed's floor for real (amplitude 0.3, ω = 10: the same peak speed 3
as the default sawtooth floor, Γ = A ω² / g = 30).
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import edmd  # noqa: E402
from edmd import dsmc, moments  # noqa: E402
from edmd.analysis import theory  # noqa: E402
from edmd.analysis.eos import block_average  # noqa: E402
from edmd.analysis.profiles import profiles  # noqa: E402
from edmd.rundir.movie import draw_snapshot  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "driven-figures"
quick = "--quick" in sys.argv
os.makedirs(out, exist_ok=True)
scale = 0.2 if quick else 1.0
wall_kind = sys.argv[sys.argv.index("--wall") + 1] if "--wall" in sys.argv else "sawtooth"
if wall_kind not in ("sawtooth", "sinusoidal"):
    sys.exit(f"--wall must be sawtooth or sinusoidal, got {wall_kind!r}")


def sample(sim, count, **run):
    """``count`` snapshots of ``sim``, each after ``run`` more."""
    snaps = []
    for _ in range(count):
        sim.run(**run)
        snaps.append(sim.state)
    return snaps


# 1. Heat conduction: elastic disks between a wall at T = 2 and one at T = 0.5.
st = edmd.State.random(2000, 2, packing_fraction=0.1, seed=1, walls="y")
sim = edmd.Simulation(st, boundaries={"y": (edmd.ThermalWall(2.0), edmd.ThermalWall(0.5))}, seed=1)
sim.run(collisions=int(100_000 * scale))
p = profiles(sample(sim, 50, collisions=int(4000 * scale) or 1), axis="y", bins=16)
fig, ax = plt.subplots(figsize=(6, 3.8), constrained_layout=True)
p.plot(ax)
ax.set_title("elastic disks between walls at T = 2 (bottom) and 0.5 (top)", fontsize=9)
fig.savefig(os.path.join(out, "walls_profiles.png"), dpi=120)
print(
    "heat conduction: T from",
    f"{p.temperature[0]:.3f} to {p.temperature[-1]:.3f};",
    "wall pressures",
    np.round(sim.wall_impulse[1] / sim.time / st.box[0], 4),
)

# 2. A vibrated bed: inelastic disks on a sawtooth (or sinusoidal) floor under gravity.
st = edmd.State.random(2000, 2, box=[120.0, 120.0], seed=2, walls="y")
floor = (
    edmd.SawtoothWall(speed=3.0)
    if wall_kind == "sawtooth"
    else edmd.SinusoidalWall(amplitude=0.3, angular_frequency=10.0)
)
bed = edmd.Simulation(
    st, edmd.TC(0.9, 1e-4), boundaries={"y": (floor, edmd.Wall())}, gravity=(0.0, -1.0)
)
bed.run(time=200 * scale)
p = profiles(sample(bed, 40, time=2.0 * scale), axis="y", bins=24)
fig, ax = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
draw_snapshot(bed.state, ax[0], "speed", title="vibrated bed, last frame", walls=(1,))
p.plot(ax[1])
fig.savefig(os.path.join(out, "vibrated_bed.png"), dpi=120)
injected, lost = bed.wall_work.sum(), bed.dissipated_energy
print(
    f"vibrated bed ({wall_kind} floor): floor put in {injected:.4g}, collisions lost {lost:.4g}, "
    f"centre of mass at y = {bed.state.positions[:, 1].mean():.3g}"
)

# 3. White-noise heating: the steady temperature and the shape (a2) of the velocity
# distribution against kinetic theory and DSMC of the Boltzmann equation, at several ε.
rows = []
for eps in (0.95, 0.9, 0.8, 0.7):
    st = edmd.State.random(2000, 2, packing_fraction=0.05, seed=3)
    gas = edmd.Simulation(st, eps, driving=edmd.WhiteNoise(strength=0.5, rate=20.0), seed=3)
    gas.run(collisions=int(60_000 * scale))
    c0, t0 = gas.collisions, gas.time
    snaps = sample(gas, int(100 * scale), collisions=2000)  # 2 collisions per particle apart
    temps = [s.temperature for s in snaps]
    a2, a2_err = block_average([moments.sonine_a2(s.velocities) for s in snaps], 10)
    kicks = 20.0 / (2 * (gas.collisions - c0) / (2000 * (gas.time - t0)))  # per collision
    # the Boltzmann equation with the same kicks per collision (homogeneous DSMC)
    boltzmann = dsmc.homogeneous(
        5000,
        2,
        eps,
        collisions_per_particle=200 * scale,
        driving=edmd.WhiteNoise(1.0, 1.0),
        kick_rate=dsmc.kick_rate(kicks, 1.0, eps, 2),
        seed=1,
    )
    b2, b2_err = block_average(boltzmann.after(20.0 * scale), 10)
    rows.append(
        (
            eps,
            np.mean(temps),
            np.std(temps, ddof=1) / np.sqrt(len(temps)),
            float(theory.white_noise_temperature(0.5, eps, 0.05, dim=2)),
            a2,
            a2_err,
            b2,
            b2_err,
            float(theory.white_noise_a2(eps, 2, kicks)),
        )
    )
rows = np.array(rows)
fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
ax = axes[0]
ax.errorbar(rows[:, 0], rows[:, 1], rows[:, 2], fmt="o", label="edmd, N = 2000")
e = np.linspace(0.65, 0.97, 50)
ax.plot(
    e, theory.white_noise_temperature(0.5, e, 0.05, dim=2), "k-", label="m ξ0² = ζ(T) T (Enskog)"
)
ax.set_xlabel("restitution ε")
ax.set_ylabel("steady temperature")
ax.set_yscale("log")
ax.legend(fontsize=8)
ax.set_title("white-noise heated gas, η = 0.05, ξ0² = 0.5", fontsize=9)
ax = axes[1]
ax.errorbar(rows[:, 0], rows[:, 4], rows[:, 5], fmt="o", label="edmd, N = 2000")
ax.errorbar(
    rows[:, 0] + 0.004, rows[:, 6], rows[:, 7], fmt="s", mfc="none", label="DSMC, same kicks"
)
ax.plot(e, theory.white_noise_a2(e, 2), "k-", label="first Sonine, white-noise limit")
ax.plot(e, theory.sonine_a2_van_noije_ernst(e, 2), "k:", label="cooling state (vN–E)")
ax.axhline(0.0, color="0.7", lw=0.8)
ax.set_xlabel("restitution ε")
ax.set_ylabel("Sonine coefficient a2")
ax.legend(fontsize=7)
ax.set_title("shape of the steady state", fontsize=9)
fig.savefig(os.path.join(out, "white_noise.png"), dpi=120)
for eps, t, err, th, a2, a2_err, b2, b2_err, a2_th in rows:
    print(
        f"white noise, ε = {eps:.2f}: T = {t:.4g} ± {err:.2g}, theory {th:.4g} "
        f"({100 * (t / th - 1):+.1f} %); a2 = {a2:.4f} ± {a2_err:.4f}, DSMC {b2:.4f} ± "
        f"{b2_err:.4f}, first Sonine with these kicks {a2_th:.4f}"
    )
