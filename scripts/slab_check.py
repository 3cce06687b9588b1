#!/usr/bin/env python3
"""nephele's column model on one plane-parallel slab against a Monte Carlo solution (docs/light-check.md).

    python3 scripts/slab_check.py [--photons N] [--seed N]

A homogeneous slab of optical thickness tc (albedo 1, Henyey-Greenstein g = 0.8, black below), lit by
a sun of irradiance pi at elevations 10, 30, 60 and 90 degrees: the radiance leaving its top toward
the zenith (the satellite view) by Monte Carlo (photons from the top, the local estimate toward the
zenith at every scattering) and by the renderer's column model (render.cpp's shade along a vertical
ray: exact single scattering, the forward peak's light scattered by the smooth part, the
delta-Eddington column's diffuse source, all seen through the delta-scaled transmittance). In a
slab the model's tilted and vertical depths agree, so the ratio is the plane-parallel part of the
model's error, without any 3D effect. Needs numpy; about a minute.
"""
import argparse

import numpy as np

G = 0.8


def phase_hg(c, g):
    d = 1 + g * g - 2 * g * c
    return (1 - g * g) / (4 * np.pi * d * np.sqrt(d))


def monte_carlo(tc, mu0, photons, rng):
    """Radiance toward the zenith at the top: (first order, all orders)."""
    d = np.tile([np.sqrt(1 - mu0 * mu0), 0.0, -mu0], (photons, 1))
    tau = np.zeros(photons)
    alive = np.ones(photons, bool)
    first, total, order = 0.0, 0.0, 0
    while alive.any():
        idx = np.nonzero(alive)[0]
        depth = tau[idx] - np.log(rng.random(idx.size)) * (-d[idx, 2])
        out = (depth < 0) | (depth > tc)
        alive[idx[out]] = False
        idx = idx[~out]
        tau[idx] = depth[~out]
        if idx.size == 0:
            break
        contrib = (phase_hg(d[idx, 2], G) * np.exp(-tau[idx])).sum()
        total += contrib
        if order == 0:
            first = contrib
        u = rng.random(idx.size)
        s = (1 - G * G) / (1 - G + 2 * G * u)
        c = (1 + G * G - s * s) / (2 * G)
        phi = 2 * np.pi * rng.random(idx.size)
        sn = np.sqrt(np.maximum(0, 1 - c * c))
        dd = d[idx]
        a = np.where(np.abs(dd[:, 2:3]) < 0.9, np.array([[0, 0, 1.0]]), np.array([[1.0, 0, 0]]))
        u1 = np.cross(dd, a)
        u1 /= np.linalg.norm(u1, axis=1, keepdims=True)
        u2 = np.cross(dd, u1)
        d[idx] = c[:, None] * dd + sn[:, None] * (np.cos(phi)[:, None] * u1 + np.sin(phi)[:, None] * u2)
        order += 1
    scale = mu0 * np.pi / photons  # the incident flux pi mu0 shared by the photons
    return first * scale, total * scale


def column_model(tc, mu0, steps=4000):
    """render.cpp's shade for a vertical ray down through the slab (ColumnScattering, albedo 1)."""
    f = G * G
    s, albedo, g = 1 - f, 1.0, G / (1 + G)
    t = (np.arange(steps) + 0.5) / steps * tc
    dt = tc / steps
    x, T, m = s * t, s * tc, mu0  # the slab's depth of each point: mu0 s tau_sun = s t
    e, e_bottom = np.exp(-x / m), np.exp(-T / m)
    b = 0.75 * albedo * m
    A = -b * (m + 2 / 3 + (2 / 3 - m) * e_bottom) / ((1 - g) * T + 4 / 3)
    B = b * (m + 2 / 3) + 2 / 3 * A
    I1, I0 = b * e + A, -b * m * e + (1 - g) * A * x + B
    cos_theta = -mu0
    sun_t = np.exp(-t / mu0)
    j_single = np.pi * phase_hg(cos_theta, G) * sun_t
    j_peak = np.pi * albedo * phase_hg(cos_theta, g) * (np.exp(-s * t / mu0) - sun_t)
    j_diffuse = np.maximum(0, albedo * (I0 + g * I1))
    seen = np.exp(-s * t)
    return float((seen * (j_single + s * (j_peak + j_diffuse)) * dt).sum())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--photons", type=int, default=40000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print("| slab optical depth | sun | Monte Carlo (first order) | column model | ratio |")
    print("|---|---|---|---|---|")
    for tc in (2, 8, 32):
        for el in (10, 30, 60, 90):
            mu0 = float(np.sin(np.radians(el)))
            first, total = monte_carlo(tc, mu0, args.photons, rng)
            model = column_model(tc, mu0)
            print(f"| {tc} | {el}° | {total:.4f} ({first:.4f}) | {model:.4f} | {model / total:.3f} |", flush=True)


if __name__ == "__main__":
    main()
