#!/usr/bin/env python3
"""The exact-slab correction table of the column model (docs/light-check.md, "The exact-slab table").

    g++ -O2 -std=c++20 -o /tmp/slab_mc scripts/slab_mc.cpp
    python3 scripts/make_slab_table.py [--mc /tmp/slab_mc] [--photons N] [--seed N] \
        [--out src/nephele/render/slab_table.inc]

For the default optics (Henyey-Greenstein g = 0.8, albedo 1) and a homogeneous slab of optical
thickness tc lit by a sun at cosine mu0 (no ground), the factor F(mu0, tc, mu) by which the
column model's multiply scattered terms (the forward peak's light scattered by the smooth part and
the delta-Eddington column's diffuse source; render.cpp's shade) must be multiplied so that the
model's radiance leaving the slab's top toward view cosine mu and azimuth phi from the sun's beam's
(0, 45, ..., 180 degrees; the Monte Carlo's mirror azimuths averaged) is the exact one:

    F = (MC_2+ + exact_1 - model_single) / model_column

MC_2+ is the light scattered two or more times, by Monte Carlo (scripts/slab_mc.cpp, the real
Henyey-Greenstein phase function); exact_1 the single scattering in closed form; model_single the
model's single scattering (seen through the delta-scaled transmittance, as render.cpp does);
model_column its column terms, integrated along the view ray through the slab. Writes the table
as the C++ include src/nephele/render/slab_table.inc, which the renderer reads (slab_factor.cpp)
and writes into the browser viewer's scenes (meta.slab), with the Monte Carlo's
largest and median standard error of a factor in a comment. Needs numpy; 5-10 minutes on 2 cores.
"""
import argparse
import subprocess

import numpy as np

G = 0.8
MU0 = [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
LOG2_TC = list(range(-2, 7))  # tc = 0.25 ... 64
MU = [0.15, 0.3, 0.5, 0.7, 0.85, 1.0]  # upward views only (downward ones: factor 1)
PHI = [0, 45, 90, 135, 180]  # the view's azimuth from the sun's beam's, degrees (0: the forward side)


def phase_hg(c, g):
    d = 1 + g * g - 2 * g * c
    return (1 - g * g) / (4 * np.pi * d * np.sqrt(d))


def model_terms(tc, mu0, mu, phi_deg, steps=40000):
    """(exact single, model single, model column terms) toward (mu, phi) (render.cpp's shade)."""
    f = G * G
    s, g = 1 - f, G / (1 + G)
    t = (np.arange(steps) + 0.5) / steps * tc
    dt = tc / steps
    x, T, m = s * t, s * tc, mu0
    e, e_bottom = np.exp(-x / m), np.exp(-T / m)
    b = 0.75 * m
    A = -b * (m + 2 / 3 + (2 / 3 - m) * e_bottom) / ((1 - g) * T + 4 / 3)
    B = b * (m + 2 / 3) + 2 / 3 * A
    I1, I0 = b * e + A, -b * m * e + (1 - g) * A * x + B
    path = t / mu if mu > 0 else (tc - t) / -mu
    w = dt / abs(mu)
    # The cosine between the sun's beam (along +x, -z) and the view direction.
    c = np.sqrt(1 - mu0 * mu0) * np.sqrt(max(0.0, 1 - mu * mu)) * np.cos(np.radians(phi_deg)) - mu0 * mu
    p, p_smooth = phase_hg(c, G), phase_hg(c, g)
    sun_t = np.exp(-t / mu0)
    exact1 = float((np.exp(-path) * np.pi * p * sun_t * w).sum())
    seen = np.exp(-s * path)
    single = float((seen * np.pi * p * sun_t * w).sum())
    j_peak = np.pi * p_smooth * (np.exp(-s * t / mu0) - sun_t)
    j_diffuse = np.maximum(0, I0 + g * mu * I1)
    column = float((seen * s * (j_peak + j_diffuse) * w).sum())
    return exact1, single, column


def monte_carlo(mc, tc, mu0, photons, seed):
    """[mu][phi] (mean, standard error) of the light scattered twice or more, mirror azimuths folded."""
    out = subprocess.run([mc, str(G), str(photons), str(seed), repr(mu0), repr(tc)] + [repr(m) for m in MU],
                         check=True, capture_output=True, text=True).stdout.split("\n")
    rows = np.array([list(map(float, line.split()))[1:] for line in out if line.strip()]).reshape(len(MU), 8, 2)
    mean, se = np.zeros((len(MU), len(PHI))), np.zeros((len(MU), len(PHI)))
    for a in range(len(PHI)):  # azimuth a * 45 and its mirror 360 - a * 45
        pair = sorted({a, (8 - a) % 8})
        mean[:, a] = rows[:, pair, 0].mean(axis=1)
        se[:, a] = np.sqrt((rows[:, pair, 1] ** 2).sum(axis=1)) / len(pair)
    return mean, se


def fmt_array(a):
    return ", ".join(f"{v:.4f}f" for v in a)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mc", default="/tmp/slab_mc")
    ap.add_argument("--photons", type=int, default=1000000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="src/nephele/render/slab_table.inc")
    args = ap.parse_args()
    factor = np.zeros((len(MU0), len(LOG2_TC), len(MU), len(PHI)))
    error = np.zeros_like(factor)
    for i, mu0 in enumerate(MU0):
        for j, l2 in enumerate(LOG2_TC):
            tc = 2.0**l2
            mc, se = monte_carlo(args.mc, tc, mu0, args.photons, args.seed + 1000 * i + j)
            for k, mu in enumerate(MU):
                for a, phi in enumerate(PHI):
                    exact1, single, column = model_terms(tc, mu0, mu, phi)
                    factor[i, j, k, a] = (mc[k, a] + exact1 - single) / column
                    error[i, j, k, a] = se[k, a] / column
            print(f"mu0 {mu0} tc {tc}: " + " ".join(f"{v:.3f}" for v in factor[i, j, :, 0]) + " | 180: " +
                  " ".join(f"{v:.3f}" for v in factor[i, j, :, -1]), flush=True)
    cmd = f"python3 scripts/make_slab_table.py --photons {args.photons} --seed {args.seed}"
    with open(args.out, "w") as fo:
        fo.write(f"// Generated by `{cmd}` (scripts/slab_mc.cpp's Monte Carlo); do not edit.\n")
        fo.write("// The exact-slab factor of the column model's multiply scattered terms (docs/light-check.md):\n")
        fo.write("// kSlabFactor[mu0][log2 tc][mu][phi] for Henyey-Greenstein g = 0.8, albedo 1; tc the slab's\n")
        fo.write("// unscaled optical thickness, mu the view cosine (upward), phi the view's azimuth from the\n")
        fo.write("// sun's beam's (0: the forward side, 45 degree steps to 180). Largest Monte Carlo\n")
        fo.write(f"// standard error of a factor: {error.max():.4f}; median {np.median(error):.4f}.\n")
        fo.write(f"constexpr float kSlabG = {G}f, kSlabAlbedo = 1.0f;\n")
        fo.write(f"constexpr int kSlabLog2TcMin = {LOG2_TC[0]};\n")
        fo.write(f"constexpr std::array<float, {len(MU0)}> kSlabMu0 = {{{fmt_array(MU0)}}};\n")
        fo.write(f"constexpr std::array<float, {len(MU)}> kSlabMu = {{{fmt_array(MU)}}};\n")
        fo.write(f"constexpr float kSlabFactor[{len(MU0)}][{len(LOG2_TC)}][{len(MU)}][{len(PHI)}] = {{\n")
        for i, mu0 in enumerate(MU0):
            fo.write(f"    {{  // mu0 = {mu0}\n")
            for j, l2 in enumerate(LOG2_TC):
                fo.write(f"        {{  // tc = {2.0**l2:g}\n")
                for k in range(len(MU)):
                    fo.write(f"            {{{fmt_array(factor[i, j, k])}}},\n")
                fo.write("        },\n")
            fo.write("    },\n")
        fo.write("};\n")
    print(f"largest standard error {error.max():.4f}, median {np.median(error):.4f}")


if __name__ == "__main__":
    main()
