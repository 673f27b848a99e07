"""The dilute hard-sphere (and hard-disk) self-diffusion coefficient beyond its first Sonine
approximation: the factor ``edmd.analysis.theory.SELF_DIFFUSION_SONINE``.

Usage:  python docs/derivations/self_diffusion_sonine.py [--dim 2|3] [--order N]

(3D with 10 polynomials: a few minutes; 2D with 14: seconds.)

The problem. Tagged particles of the same mass and size diffuse through an equilibrium bath
(m = k_B T = 1, n σ^(d−1) = 1). The Chapman–Enskog solution of the tracer (Lorentz–Boltzmann)
equation is f_s = n_s φ(v) (1 − A(v)·∇ ln n_s) with v φ = −L[φ A], L the linear collision
operator against the Maxwellian bath φ, and D = (1/d) ∫ φ v·A dv. Expanding
A = v Σ_p a_p S_p(v²/2) in the Sonine (associated Laguerre) polynomials S_p = L_p^(d/2), which
are orthogonal with the weight φ v², turns it into M a = b with b ∝ δ_p0 and

    M_pq = −(1/d) ⟨ S_p(v²/2) v · ΔS_q ⟩,   ΔS_q = v' S_q(v'²/2) − v S_q(v²/2),

the average over colliding pairs (v, v₂) of the bath at their collision rate; v' is v after the
collision. With N polynomials D_N ∝ [M_N⁻¹]_00 (M_N the leading N × N block), so the ratio
to the first approximation is D_N/D_1 = M_00 [M_N⁻¹]_00, which this script prints.

The averages. With the centre-of-mass velocity G = (v + v₂)/2 (Gaussian, variance 1/2 per
component) and the relative velocity g = v − v₂ (Gaussian, variance 2), v = G + g/2 and
v' = G + g'/2. Hard spheres scatter isotropically in the centre-of-mass frame: g' = |g| n̂, n̂
uniform on the sphere, at rate π σ² |g|. Hard disks do not: the line of centres k̂ makes an
angle θ with ĝ, density ∝ cos θ on (−π/2, π/2), rate 2σ |g|, and g' = g − 2 (g·k̂) k̂. Every
integrand is a polynomial in G (Gauss–Hermite, exact), a polynomial times a Gaussian in |g|
(Gauss–Legendre on [0, 16], converged), and a polynomial in the direction (Gauss–Legendre ×
uniform azimuth in 3D, Gauss–Legendre in θ with the cos θ weight in 2D).

Checks printed: M_00 equals its closed form, (8/3) √π (3D) and 2 √π (2D), i.e. D_1 is the
first approximation 3/(8 n σ²) √(T/(π m)) and 1/(2 n σ) √(T/(π m)); M is symmetric to the
quadrature's accuracy (in 3D the highest elements, of degree beyond what 14 Hermite nodes
integrate exactly, are off by up to 3 × 10⁻², which moves D_N/D_1 by less than 10⁻⁷: it
changes by 3 × 10⁻⁷ from 8 to 10 polynomials).
Results (the numbers in edmd.analysis.theory): 3D 1, 59/58, 1.018690, 1.018900, 1.018940, ...
→ 1.018954; 2D 1, 43/42, 1.026444, 1.026927, 1.027044, ... → 1.027094.
"""

import argparse

import numpy as np
from scipy.special import eval_genlaguerre, roots_hermite, roots_legendre


def _centre_of_mass_nodes(dim: int, nodes: int):
    """Gauss–Hermite nodes and weights for G with variance 1/2 per component."""
    x, w = roots_hermite(nodes)
    w = w / np.sqrt(np.pi)
    grids = np.meshgrid(*([x] * dim), indexing="ij")
    weights = np.prod(np.meshgrid(*([w] * dim), indexing="ij"), axis=0)
    return np.stack([g.ravel() for g in grids], axis=1), weights.ravel()


def _speed_nodes(dim: int, nodes: int, g_max: float = 16.0):
    """Nodes and weights for |g|, the Maxwell distribution of variance 2 per component."""
    x, w = roots_legendre(nodes)
    g = 0.5 * g_max * (x + 1.0)
    w = 0.5 * g_max * w
    if dim == 3:
        density = 4.0 * np.pi * g**2 * (4.0 * np.pi) ** -1.5 * np.exp(-(g**2) / 4.0)
    else:
        density = 2.0 * np.pi * g * (4.0 * np.pi) ** -1.0 * np.exp(-(g**2) / 4.0)
    return g, w * density


def _after_collision(dim: int, g: float, polar: int = 24, azimuth: int = 48):
    """(g' directions scaled by |g|, weights) per unit rate: each row a post-collision relative
    velocity for g along the last axis, the weights summing to the rate per σ^(d−1)."""
    if dim == 3:
        mu, wmu = roots_legendre(polar)
        phi = 2.0 * np.pi * np.arange(azimuth) / azimuth
        MU, PHI = np.meshgrid(mu, phi, indexing="ij")
        s = np.sqrt(1.0 - MU**2)
        n = np.stack([(s * np.cos(PHI)).ravel(), (s * np.sin(PHI)).ravel(), MU.ravel()], axis=1)
        w = np.repeat(wmu, azimuth) / (2.0 * azimuth)  # uniform on the sphere, sums to 1
        return g * n, np.pi * g * w
    x, wx = roots_legendre(4 * polar)
    theta = 0.5 * np.pi * x
    w = 0.5 * np.pi * wx * np.cos(theta)  # sums to 2
    k = np.stack([np.sin(theta), np.cos(theta)], axis=1)  # angle θ from ĝ = (0, 1)
    gvec = np.array([0.0, g])
    return gvec[None, :] - 2.0 * (k @ gvec)[:, None] * k, g * w


def collision_matrix(dim: int, order: int, hermite: int | None = None, speeds: int = 80):
    """M_pq for p, q < ``order``."""
    alpha = dim / 2.0
    G, wG = _centre_of_mass_nodes(dim, hermite or (14 if dim == 3 else 24))
    gs, wgs = _speed_nodes(dim, speeds)
    M = np.zeros((order, order))
    for g, wg in zip(gs, wgs):
        half = np.zeros(dim)
        half[-1] = 0.5 * g
        v = G + half
        v2 = np.sum(v * v, axis=1)
        S = np.array([eval_genlaguerre(p, alpha, v2 / 2.0) for p in range(order)])
        after, rate = _after_collision(dim, g)
        vp = G[:, None, :] + 0.5 * after[None, :, :]
        vp2 = np.sum(vp * vp, axis=2)
        v_dot_vp = np.sum(v[:, None, :] * vp, axis=2)
        Sp = np.array([eval_genlaguerre(q, alpha, vp2 / 2.0) for q in range(order)])
        gain = np.sum(Sp * v_dot_vp[None] * rate[None, None, :], axis=2)
        loss = S * v2[None] * rate.sum()
        M -= wg / dim * np.einsum("pi,qi,i->pq", S, gain - loss, wG)
    return M


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, choices=(2, 3), default=3)
    parser.add_argument("--order", type=int, default=None)
    args = parser.parse_args()
    order = args.order or (10 if args.dim == 3 else 14)
    M = collision_matrix(args.dim, order)
    closed = (8.0 / 3.0 if args.dim == 3 else 2.0) * np.sqrt(np.pi)
    print(
        f"{args.dim}D: M_00 = {M[0, 0]:.12f} (closed form {closed:.12f}); "
        f"asymmetry {np.abs(M - M.T).max():.1e}"
    )
    for n in range(1, order + 1):
        print(f"{n:3d} polynomials: D_N/D_1 = {M[0, 0] * np.linalg.inv(M[:n, :n])[0, 0]:.7f}")


if __name__ == "__main__":
    main()
