#!/usr/bin/env python3
"""Checks a model nephele fitted to a file of make_goesr_netcdf.py (same --coarsen, --window,
--marker): exit 0 when it is right, 1 with what is wrong.

- "projection": geostationary, sub_lon -75, satellite_height_km 35786.023 (the file's
  perspective_point_height), sweep "x", and the disk (centre: the pixel of scan angle 0, from
  the packed x/y; radius: the limb's scan angle asin(R / (R + h)) over the scan angle of a
  pixel) within 0.001 pixel; pixel_size_km h x the scan angle of a pixel.
- Each marker: the metaballs within its square (and 3 pixels around), their mass-weighted
  centre put on the sphere at their tops' height along that pixel's line of sight through the
  model's own projection (PROJ's geos, sweep x, on WGS84: src/nephele/core/geo.cpp) lands
  within one pixel's ground size (pixel_size_km) of the marker's latitude and longitude.
- That the check can fail: the same metaballs through a projection with the sub-satellite
  longitude 0.2 degrees off (GOES-East's nominal -75.2 for the file's -75), the other sweep,
  the disk's centre a pixel off or its scale 0.5 % off put some marker further than that.
"""
import argparse
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_goesr_netcdf as g  # noqa: E402


def point_of_pixel(proj, x, y, height_km):
    """geoPointFromPixel of src/nephele/core/geo.cpp, as latitude/longitude; None off the Earth."""
    h = proj["satellite_height_km"]
    cx, cy, radius = proj["disk"]
    a = g.limb_scan_angle(h) / radius
    ax, ay = (x - cx) * a, (cy - y) * a
    if proj["sweep"] != "x":  # the checks below try the other sweep: its direction, then the same ray
        d = [-1.0, math.tan(ax), math.tan(ay) / math.cos(ax)]
        ax, ay = math.atan(d[1] / math.hypot(d[2], 1.0)), math.atan(d[2])
    return g.nephele_lat_lon(ax, ay, proj["sub_lon"], h, height_km)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--coarsen", type=int, default=8)
    ap.add_argument("--window", type=lambda s: tuple(int(v) for v in s.split(",")))
    ap.add_argument("--surface-k", type=float, default=313.15)
    ap.add_argument("--marker", action="append", default=[])
    args = ap.parse_args()
    m = json.load(open(args.model))
    proj = m.get("projection", {})
    step, x_off, y_off, w, h = g.grid(args.coarsen, args.window)
    step, x_off, y_off = g.f32(step), g.f32(x_off), g.f32(y_off)
    h_km = g.H_M / 1000.0
    want_disk = (-x_off / step + 0.5, y_off / step + 0.5, g.limb_scan_angle(h_km) / step)
    problems = []

    def expect(what, got, want, tol):
        ok = got is not None and abs(got - want) <= tol
        print(f"{'ok  ' if ok else 'FAIL'} {what}: {got} (want {want} +- {tol:g})")
        if not ok:
            problems.append(what)

    if proj.get("type") != "geostationary":
        problems.append(f"projection type {proj.get('type')}")
    expect("sub_lon", proj.get("sub_lon"), g.SUB_LON, 1e-9)
    expect("satellite_height_km", proj.get("satellite_height_km"), h_km, 1e-6)
    ok = proj.get("sweep") == "x"
    print(f"{'ok  ' if ok else 'FAIL'} sweep: {proj.get('sweep')} (want x)")
    if not ok:
        problems.append("sweep")
    disk = proj.get("disk", [None] * 3)
    for name, got, want in zip(("disk centre x", "disk centre y", "disk radius"), disk, want_disk):
        expect(name, got, want, 1e-3)
    expect("pixel_size_km", m.get("pixel_size_km"), h_km * step, 1e-6 * h_km * step)
    if problems:
        print("FAIL:", ", ".join(problems))
        return 1

    px_km = m["pixel_size_km"]
    vs = m["vertical_scale"]
    balls = m["metaballs"]
    markers = []
    for spec in args.marker:
        parts = [float(v) for v in spec.split(",")]
        lat, lon, t_k = parts[:3]
        size = parts[3] if len(parts) > 3 else 5.0
        mx, my = g.nephele_scan_angles(lat, lon, (args.surface_k - t_k) / g.LAPSE_K_PER_KM)
        mpx, mpy = (mx - x_off) / step + 0.5, (y_off - my) / step + 0.5
        near = [b for b in balls if abs(b["center"][0] - mpx) <= size / 2 + 3 and abs(b["center"][1] - mpy) <= size / 2 + 3]
        if not near:
            print(f"FAIL marker {lat} {lon}: no metaball within {size / 2 + 3} pixels of pixel {mpx:.2f},{mpy:.2f}")
            problems.append(f"marker {lat},{lon}")
            continue
        mass = [b["density"] * b["radius"] ** 3 for b in near]
        total = sum(mass)
        cx = sum(wt * b["center"][0] for wt, b in zip(mass, near)) / total
        cy = sum(wt * b["center"][1] for wt, b in zip(mass, near)) / total
        top = sum(wt * (b["center"][2] + vs * b["radius"]) for wt, b in zip(mass, near)) / total * px_km
        markers.append((lat, lon, cx, cy, top, len(near)))

    def errors(p):
        out = []
        for lat, lon, cx, cy, top, _ in markers:
            ll = point_of_pixel(p, cx, cy, top)
            out.append(float("inf") if ll is None else g.great_circle_km(lat, lon, *ll))
        return out

    for (lat, lon, cx, cy, top, n), err in zip(markers, errors(proj)):
        ll = point_of_pixel(proj, cx, cy, top)
        ok = err <= px_km
        print(f"{'ok  ' if ok else 'FAIL'} marker {lat} {lon}: {n} metaballs, centre {cx:.2f},{cy:.2f} px, top "
              f"{top:.1f} km -> {ll[0]:.4f} {ll[1]:.4f}, {err:.2f} km from it (pixel {px_km:.2f} km)")
        if not ok:
            problems.append(f"marker {lat},{lon}")

    if markers:
        cx, cy, r = proj["disk"]
        wrong = {
            "sub_lon -75.2": dict(proj, sub_lon=proj["sub_lon"] - 0.2),
            "sweep y": dict(proj, sweep="y"),
            "disk centre x + 1 px": dict(proj, disk=[cx + 1, cy, r]),
            "disk centre y + 1 px": dict(proj, disk=[cx, cy + 1, r]),
            "scale 0.5 % off": dict(proj, disk=[cx, cy, r * 1.005]),
        }
        for name, p in wrong.items():
            worst = max(errors(p))
            caught = worst > px_km
            print(f"{'ok  ' if caught else 'FAIL'} with {name} the worst marker is {worst:.1f} km off "
                  f"({'caught' if caught else 'NOT caught'})")
            if not caught:
                problems.append(f"insensitive to {name}")
    if problems:
        print("FAIL:", ", ".join(problems))
        return 1
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
