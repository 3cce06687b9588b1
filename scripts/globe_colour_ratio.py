#!/usr/bin/env python3
"""How much a low sun colours the clouds seen on the globe (issue 15, item 6 and its goal "at a
10 degree sun on the globe, lit clouds have >= 1.3x their noon red/blue ratio in the PNG").

Fits the bundled 2048x1024 global cloud map (8000 metaballs, as the demo), renders the globe from
geostationary altitude over (10 N, 40 W) over the Blue Marble with the sun overhead there (noon)
and with the sub-solar point 80 degrees east (the sun 10 degrees above the horizon at the view's
centre), and prints the red/blue ratio of the lit cloud pixels at 10 degrees over that at noon:
in linear radiance, and in the PNG that nephele writes (its 8-bit values, and those values
decoded back to linear light). The same with the sky light off (ambient=0) shows how much of the
colour the sky light, which the renderer keeps at full strength and blue down to a 2 degree sun,
takes away.

Cloud pixels: within 60 pixels (about 8 degrees of arc) of the view's centre, where the noon
render is brighter than the cloud-free one by 0.15 in luminance; lit: the brighter half of those
at 10 degrees.

Usage: PYTHONPATH=build/python /usr/bin/python3 scripts/globe_colour_ratio.py [SIZE]  (default 512)
"""
import os
import struct
import sys
import tempfile
import zlib
from pathlib import Path

import numpy as np

import nephele

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "data/samples"


def read_png_rgb(path):
    """An 8-bit RGB PNG as written by nephele (non-interlaced), decoded with zlib alone."""
    data = Path(path).read_bytes()
    pos, chunks = 8, {}
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunks.setdefault(kind, []).append(data[pos + 8:pos + 8 + n])
        pos += 12 + n
    w, h, depth, colour = struct.unpack(">IIBB", chunks[b"IHDR"][0][:10])
    assert depth == 8 and colour == 2, (depth, colour)
    raw = zlib.decompress(b"".join(chunks[b"IDAT"]))
    stride, bpp = 3 * w, 3
    out = np.zeros((h, stride), np.int32)
    prev = np.zeros(stride, np.int32)
    for y in range(h):
        f, line = raw[y * (stride + 1)], np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        cur = line.copy()
        if f == 1 or f == 3 or f == 4:  # Sub, Average, Paeth depend on the left byte: one by one
            for x in range(stride):
                a = cur[x - bpp] if x >= bpp else 0
                b, c = prev[x], prev[x - bpp] if x >= bpp else 0
                if f == 1:
                    cur[x] = (line[x] + a) & 255
                elif f == 3:
                    cur[x] = (line[x] + (a + b) // 2) & 255
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    cur[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        elif f == 2:
            cur = (line + prev) & 255
        out[y], prev = cur, cur
    return out.reshape(h, w, 3).astype(np.float64)


def srgb_to_linear(v):
    v = v / 255.0
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def main():
    size = int(sys.argv[1]) if len(sys.argv) > 1 else 512
    model = nephele.fit(str(SAMPLES / "global_clouds_xplanetclouds_2048x1024.png"), projection="equirectangular",
                        max_metaballs=8000)
    ground = str(SAMPLES / "background_nasa_bmng_august_2048x1024.png")
    view = dict(view="globe", eye_latlon=(10, -40), ground=ground, size=(size, size))
    noon_sun, low_sun = (10, -40), (10, 40)  # overhead at the view's centre; 80 degrees east of it
    tmp = Path(tempfile.mkdtemp())
    renders = {}
    for label, ambient in (("default", None), ("no sky light", 0.0)):
        for when, sun in (("noon", noon_sun), ("10 deg", low_sun)):
            png = tmp / f"{label}_{when}.png".replace(" ", "_")
            rad = model.render(sun_latlon=sun, ambient=ambient, output=str(png), **view)
            renders[label, when] = (rad, read_png_rgb(png))
    clear = nephele.load(str(_write(model, tmp)))
    clear.metaballs["density"][:] = 0
    cloud_free = clear.render(sun_latlon=noon_sun, **view)

    def luminance(a):
        return a @ np.array([0.2126, 0.7152, 0.0722])

    y, x = np.mgrid[0:size, 0:size]
    near = (x - size / 2) ** 2 + (y - size / 2) ** 2 < (60 * size / 512) ** 2
    cloud = near & (luminance(renders["default", "noon"][0]) - luminance(cloud_free) > 0.15)
    for label in ("default", "no sky light"):
        low = renders[label, "10 deg"][0]
        lit = cloud & (luminance(low) > np.median(luminance(low)[cloud]))

        def rb(a):
            return a[lit][:, 0].mean() / a[lit][:, 2].mean()

        (noon_rad, noon_png), (low_rad, low_png) = renders[label, "noon"], renders[label, "10 deg"]
        print(f"{label}: {lit.sum()} lit cloud pixels of {cloud.sum()}; red/blue at 10 deg over noon: "
              f"linear radiance {rb(low_rad) / rb(noon_rad):.3f}, PNG 8-bit values {rb(low_png) / rb(noon_png):.3f}, "
              f"PNG decoded to linear {rb(srgb_to_linear(low_png)) / rb(srgb_to_linear(noon_png)):.3f}")
    print(f"PNGs in {tmp}")


def _write(model, folder):
    path = folder / "earth.json"
    model.to_json(str(path))
    return path


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "2")
    main()
