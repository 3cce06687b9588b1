#!/usr/bin/env python3
"""The correlation of a globe render seen from a geostationary satellite with the disk it was fitted to.

    geostationary_correlation.py DISK.png RENDER.png SUB_LON CX,CY,R FOV_DEG [--table CSV] [--out SIDE.png]

DISK.png is the satellite's colour-enhanced disk (inverted through the table, default
data/colour_tables/geoips-infrared.csv, to the infrared rule's intensity (40 C - T) / 130 C,
as `nephele fit --colour-table` does); RENDER.png is `nephele render MODEL --view globe
--eye-latlon 0,SUB_LON --altitude 35786 --fov FOV_DEG` (a pinhole camera at the satellite looking
at the Earth's centre). Each pixel of the disk's fixed grid (uniform in scan angle, PROJ geos,
sweep y) is looked up in the render along its line of sight, and the Pearson correlation of the
two over the disk's pixels is printed. --out writes the disk and the resampled render side by
side (grey PNG, through ffmpeg). numpy and ffmpeg only.
"""
import argparse
import math
import os
import subprocess
import sys

import numpy as np

R, H = 6371.0, 35786.0  # nephele's sphere, the satellite's height
A, B = 6378.137, 6356.752314245  # WGS84, where the fixed grid is (core/geo.h)


def read_png(path, fmt, channels):
    probe = subprocess.run(["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries", "stream=width,height",
                            "-of", "csv=p=0", path], check=True, capture_output=True, text=True).stdout.strip()
    w, h = (int(v) for v in probe.split(",")[:2])
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", path, "-f", "rawvideo", "-pix_fmt", fmt, "-"], check=True,
                         capture_output=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(h, w, channels).astype(np.float64)


def write_grey_png(path, image):
    """Writes a 2-D uint8 array as a grey PNG (through ffmpeg)."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    subprocess.run(["ffmpeg", "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "gray", "-s",
                    f"{image.shape[1]}x{image.shape[0]}", "-i", "-", path], input=image.tobytes(), check=True)


def default_table():
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "colour_tables", "geoips-infrared.csv")


def disk_intensity(path, table_path=None):
    """The disk's intensities through the colour table (nearest colour; the infrared rule
    (40 C - T) / 130 C), and its valid pixels (alpha > 0)."""
    rgba = read_png(path, "rgba", 4)
    table = np.loadtxt(table_path or default_table(), delimiter=",", comments="#", dtype=str)
    rows = [r for r in table if r[0].strip().isdigit()]
    lut = np.array([[float(v) for v in r[:3]] for r in rows])
    values = np.array([float(r[3]) for r in rows])
    h, w = rgba.shape[:2]
    px = rgba[..., :3].reshape(-1, 3)
    colours, inverse = np.unique(px, axis=0, return_inverse=True)
    nearest = np.argmin(((colours[:, None, :] - lut[None, :, :]) ** 2).sum(-1), axis=1)
    temp = values[nearest][inverse.reshape(-1)].reshape(h, w)
    return np.clip((40.0 - temp) / 130.0, 0, 1), rgba[..., 3] > 0


def fov_for_disk(size_px, radius_px):
    """The field of view (degrees) of a size_px pinhole render at the satellite that shows the
    disk's limb radius_px from its centre, as the disk of that radius in a size_px image."""
    return math.degrees(2 * math.atan(size_px / 2 * math.tan(math.asin(R / (R + H))) / radius_px))


def along_lines_of_sight(render, shape, cx, cy, rad, fov):
    """The pinhole render (2-D array) looked up along each fixed-grid pixel's line of sight
    (nephele's fixed grid, src/nephele/core/geo.cpp: uniform in scan angle, PROJ geos on WGS84,
    sweep y; the ground point's geodetic latitude and longitude is nephele's sphere point of
    that latitude and longitude), bilinearly: an array of the disk's shape."""
    # Satellite frame: x toward the satellite, y east, z north; the camera (at R + H on nephele's
    # sphere) looks along -x, right = east, up = north.
    h, w = shape
    rh, rw = render.shape
    angle = math.asin(A / (A + H)) / rad
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    ax, ay = (xx - cx) * angle, (cy - yy) * angle
    dy, dz = np.tan(ax), np.tan(ay) / np.cos(ax)  # direction (-1, dy, dz)
    norm = np.sqrt(1 + dy * dy + dz * dz)
    d0, d1, d2 = -1 / norm, dy / norm, dz / norm
    dist = A + H
    qa = (d0 * d0 + d1 * d1) / A ** 2 + d2 * d2 / B ** 2
    qb, qc = dist * d0 / A ** 2, dist * dist / A ** 2 - 1
    disc = qb * qb - qa * qc
    hit = disc >= 0
    t = np.where(hit, (-qb - np.sqrt(np.maximum(disc, 0))) / qa, 0)
    qx, qy, qz = dist + t * d0, t * d1, t * d2
    lat = np.arctan2(qz * A * A / (B * B), np.hypot(qx, qy))
    lon = np.arctan2(qy, qx)
    sx, sy, sz = R * np.cos(lat) * np.cos(lon), R * np.cos(lat) * np.sin(lon), R * np.sin(lat)
    depth = (R + H) - sx
    # Rays that miss the Earth: their direction (off the disk; masked by the caller).
    ey, ez = np.where(hit, sy / depth, dy), np.where(hit, sz / depth, dz)
    tan_half = math.tan(math.radians(fov) / 2)
    u, v = ey / tan_half, ez / tan_half
    rx = (u * rh / rw + 1) * 0.5 * rw - 0.5
    ry = (1 - v) * 0.5 * rh - 0.5
    x0 = np.clip(np.floor(rx).astype(int), 0, rw - 2)
    y0 = np.clip(np.floor(ry).astype(int), 0, rh - 2)
    fx, fy = np.clip(rx - x0, 0, 1), np.clip(ry - y0, 0, 1)
    return (render[y0, x0] * (1 - fx) + render[y0, x0 + 1] * fx) * (1 - fy) + \
        (render[y0 + 1, x0] * (1 - fx) + render[y0 + 1, x0 + 1] * fx) * fy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("disk")
    ap.add_argument("render")
    ap.add_argument("sub_lon", type=float)
    ap.add_argument("disk_circle")
    ap.add_argument("fov", type=float)
    ap.add_argument("--table", default=default_table())
    ap.add_argument("--out")
    a = ap.parse_args()
    cx, cy, rad = (float(v) for v in a.disk_circle.split(","))
    disk, valid = disk_intensity(a.disk, a.table)
    h, w = disk.shape
    seen = along_lines_of_sight(read_png(a.render, "gray", 1)[..., 0], (h, w), cx, cy, rad, a.fov)
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    inside = valid & (np.hypot(xx - cx, yy - cy) < rad - 1)
    c = np.corrcoef(disk[inside], seen[inside])[0, 1]
    print(f"correlation {c:.4f} over {inside.sum()} disk pixels")
    if a.out:
        write_grey_png(a.out, np.concatenate([disk * 255 * inside, seen * inside], axis=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
