#!/usr/bin/env python3
"""Do the coasts of the ground nephele puts on the sphere line up with a satellite's disk?

    geostationary_landmarks.py DISK.png RENDER.png CX,CY,R FOV_DEG [--tolerance PX] [--crops DIR]

RENDER.png is `nephele render MODEL --view globe --eye-latlon 0,0 --altitude 35786 --fov FOV_DEG
--ground MAP` of a geostationary model with no metaballs (the ground alone, as the satellite at
0 E sees it on nephele's sphere); DISK.png is the satellite's disk (MTG-I1's, colour-enhanced
infrared, inverted through the colour table as geostationary_correlation.py does) with the disk
CX,CY,R of that model. Each fixed-grid pixel is looked up in the render along its line of sight
(geostationary_correlation.along_lines_of_sight), so the two are on one grid.

For each landmark (a coast, cloud-free on the 2025-06-23 12:00Z MTG disk), a 48x48 window around
the pixel where nephele's fixed grid puts its latitude and longitude: the shift (dx, dy) of the
ground relative to the disk (the ground shows at (x + dx, y + dy) what the disk shows at (x, y);
x east, y south) that maximizes the normalized cross-correlation of the gradient magnitudes of
the two, searched over +-6 px and refined by the quadratic through the 3x3 around the peak.

nephele's fixed grid is on the WGS84 ellipsoid the satellite sees, and each of its points goes
to nephele's sphere at its geodetic latitude and longitude (where the Blue Marble has them;
src/nephele/core/geo.h), so the ground should show each coast where the disk does: shift 0.
(On the sphere alone, before, coasts sat 0.9-1.3 px poleward: the flattening, 0.19 degrees of
latitude at 45 degrees.) The script asserts, for each landmark, that the peak is inside the
search, that its correlation is >= 0.5, that it is a peak and not a ridge (a straight coast),
and that the measured shift is within --tolerance px (default 1.0) of zero. Exit 1 if any is
not. numpy and ffmpeg only.
"""
import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import geostationary_correlation as gc  # noqa: E402

# Cloud-free coasts with contrast in both images (looked at on crops): name, latitude, longitude
# (WGS84, degrees), the feature.
LANDMARKS = [
    ("cap_blanc", 20.8, -17.0, "Cap Blanc and the Banc d'Arguin, Mauritania"),
    ("canaries", 28.0, -15.5, "the Canary Islands and the coast of Morocco"),
    ("gulf_of_sidra", 31.0, 18.5, "the Gulf of Sidra, Libya"),
    ("nile_delta", 31.3, 31.0, "the Nile delta"),
    ("cyprus", 35.0, 33.2, "Cyprus"),
    ("sinai", 28.5, 33.8, "Sinai between the Gulfs of Suez and Aqaba"),
    ("qatar", 25.8, 50.8, "Qatar and Bahrain, the Arabian Gulf"),
    ("benguela", -12.6, 13.4, "the coast of Angola at Benguela and Lobito"),
]
# Cloud hides Dakar, Gibraltar, Cape Guardafui, Cape Agulhas and the Bay of Biscay, and Cape Bon
# correlates only 0.37; the straight coasts of Namibia and southern Angola (Walvis Bay,
# Luderitz, Cabo Frio: sharpness 0.09-0.15, shifts up to 0.9 px off along the coast) fix only
# the shift across them: left out.
WINDOW, SEARCH, MIN_NCC, MIN_SHARPNESS = 48, 6, 0.5, 0.1
A_WGS84, B_WGS84 = 6378.137, 6356.752314


def ellipsoid_pixel(lat, lon, cx, cy, rad):
    """Where the satellite sees the geodetic lat, lon on WGS84 (PROJ +proj=geos +h=35786, sweep y,
    nephele's fixed grid): pixel x, y."""
    e2 = 1 - (B_WGS84 / A_WGS84) ** 2
    p, l = math.radians(lat), math.radians(lon)
    n = A_WGS84 / math.sqrt(1 - e2 * math.sin(p) ** 2)
    point = np.array([n * math.cos(p) * math.cos(l), n * math.cos(p) * math.sin(l), n * (1 - e2) * math.sin(p)])
    return _pixel(point, A_WGS84 + gc.H, math.asin(A_WGS84 / (A_WGS84 + gc.H)) / rad, cx, cy)


def _unit(lat, lon):
    p, l = math.radians(lat), math.radians(lon)
    return np.array([math.cos(p) * math.cos(l), math.cos(p) * math.sin(l), math.sin(p)])


def _pixel(point, distance, angle, cx, cy):
    vx, vy, vz = distance - point[0], point[1], point[2]  # from the satellite over 0 E
    ax, ay = math.atan(vy / vx), math.atan(vz / math.hypot(vx, vy))  # sweep y
    return cx + ax / angle, cy - ay / angle


def gradient_magnitude(image):
    gy, gx = np.gradient(image)
    return np.hypot(gx, gy)


def _standardized(a):
    return (a - a.mean()) / (a.std() + 1e-12)


def best_shift(disk_grad, ground_grad, x0, y0, window=WINDOW, search=SEARCH):
    """The shift (dx, dy) of the ground's window that best matches the disk's window at (x0, y0)
    (its top-left pixel), subpixel (the vertex of the quadratic through the 3x3 around the
    peak); its correlation; whether the peak is inside the search; and the peak's sharpness
    across its flattest direction over across its sharpest (the eigenvalues of the quadratic:
    near 0 on a straight coast, which fixes only the shift across it)."""
    a = _standardized(disk_grad[y0:y0 + window, x0:x0 + window])
    ncc = np.empty((2 * search + 1, 2 * search + 1))
    for dy in range(-search, search + 1):
        for dx in range(-search, search + 1):
            b = ground_grad[y0 + dy:y0 + dy + window, x0 + dx:x0 + dx + window]
            ncc[dy + search, dx + search] = (a * _standardized(b)).mean()
    iy, ix = np.unravel_index(np.argmax(ncc), ncc.shape)
    if not (0 < ix < 2 * search and 0 < iy < 2 * search):
        return float(ix - search), float(iy - search), float(ncc[iy, ix]), False, 0.0
    n = ncc[iy - 1:iy + 2, ix - 1:ix + 2]
    g = np.array([n[1, 2] - n[1, 0], n[2, 1] - n[0, 1]]) / 2
    hxy = (n[2, 2] - n[2, 0] - n[0, 2] + n[0, 0]) / 4
    hess = np.array([[n[1, 2] - 2 * n[1, 1] + n[1, 0], hxy], [hxy, n[2, 1] - 2 * n[1, 1] + n[0, 1]]])
    curvatures = np.linalg.eigvalsh(-hess)  # ascending; both > 0 at a peak
    sharpness = float(curvatures[0] / curvatures[1]) if curvatures[1] > 0 else 0.0
    step = -np.linalg.solve(hess, g) if curvatures[0] > 0 else np.zeros(2)
    step = np.clip(step, -1, 1)
    return ix - search + float(step[0]), iy - search + float(step[1]), float(ncc[iy, ix]), True, sharpness


def _crop(image, x0, y0, window):
    c = image[y0:y0 + window, x0:x0 + window]
    return (c - c.min()) / (c.max() - c.min() + 1e-12) * 255


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("disk")
    ap.add_argument("render")
    ap.add_argument("disk_circle")
    ap.add_argument("fov", type=float)
    ap.add_argument("--table", default=gc.default_table())
    ap.add_argument("--tolerance", type=float, default=1.0)
    ap.add_argument("--crops", help="write each landmark's disk | ground crop (x4) to this folder")
    a = ap.parse_args()
    cx, cy, rad = (float(v) for v in a.disk_circle.split(","))
    disk, _ = gc.disk_intensity(a.disk, a.table)
    ground = gc.along_lines_of_sight(gc.read_png(a.render, "gray", 1)[..., 0], disk.shape, cx, cy, rad, a.fov)
    disk_grad, ground_grad = gradient_magnitude(disk), gradient_magnitude(ground)
    km = gc.H * math.asin(A_WGS84 / (A_WGS84 + gc.H)) / rad  # the pixel at the sub-satellite point
    print(f"{'landmark':13s} {'pixel':>9s} {'shift px':>13s} {'km':>13s} {'expected':>13s} {'off':>5s} {'ncc':>5s} "
          f"{'sharp':>5s}")
    failures = []
    for name, lat, lon, _ in LANDMARKS:
        x, y = ellipsoid_pixel(lat, lon, cx, cy, rad)
        fx, fy = 0.0, 0.0  # nephele's ground shows it where the disk does
        x0, y0 = int(round(x)) - WINDOW // 2, int(round(y)) - WINDOW // 2
        sx, sy, ncc, inside, sharpness = best_shift(disk_grad, ground_grad, x0, y0)
        residual = math.hypot(sx - fx, sy - fy)
        print(f"{name:13s} {x:4.0f},{y:4.0f} {sx:+6.2f},{sy:+6.2f} {sx * km:+6.1f},{sy * km:+6.1f} "
              f"{fx:+6.2f},{fy:+6.2f} {residual:5.2f} {ncc:5.2f} {sharpness:5.2f}")
        if not inside:
            failures.append(f"{name}: the best shift is at the edge of the +-{SEARCH} px search")
        elif ncc < MIN_NCC:
            failures.append(f"{name}: correlation {ncc:.2f} < {MIN_NCC}")
        elif sharpness < MIN_SHARPNESS:
            failures.append(f"{name}: the peak is a ridge (sharpness {sharpness:.2f} < {MIN_SHARPNESS})")
        elif residual > a.tolerance:
            failures.append(f"{name}: {residual:.2f} px from where the disk shows it (> {a.tolerance})")
        if a.crops:
            os.makedirs(a.crops, exist_ok=True)
            gap = np.full((WINDOW, 2), 255.0)
            side = np.concatenate([_crop(disk, x0, y0, WINDOW), gap, _crop(ground, x0, y0, WINDOW)], axis=1)
            gc.write_grey_png(os.path.join(a.crops, f"{name}.png"), np.kron(side, np.ones((4, 4))))
    print(f"(x east, y south; km at the disk's {km:.2f} km pixel of the sub-satellite point; off: px from the "
          "expected shift, 0)")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
