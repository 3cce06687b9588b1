#!/usr/bin/env python3
"""Writes a small GOES-R ABI L2 Cloud and Moisture Imagery file (NetCDF-4) laid out as NOAA's are.

The layout is that of OR_ABI-L2-CMIPF-M6C13_G16_*.nc (and of the L1b OR_ABI-L1b-RadF files for
--variable Rad), from the GOES-R Product User Guide (PUG) volumes 3 and 5:

- dimensions y, x; int16 coordinate variables x(x) and y(y), the fixed grid's scan angles in
  radians, packed: x = scale_factor * i + add_offset (GOES-East 2 km full disk: 5.6e-05 and
  -0.151844, 5424 columns; y: -5.6e-05 and 0.151844, north first);
- the scalar int goes_imager_projection: grid_mapping_name "geostationary",
  perspective_point_height 35786023, semi_major_axis 6378137, semi_minor_axis 6356752.31414,
  inverse_flattening 298.2572221, latitude_of_projection_origin 0,
  longitude_of_projection_origin -75 (GOES-East), sweep_angle_axis "x";
- CMI(y, x) (or Rad): int16 with _Unsigned "true", 12-bit valid_range 0..4095 and _FillValue -1
  (Rad: 0..4094 and 4095), scale_factor/add_offset (CMI band 13: 0.06145332 K and 89.62 K),
  units "K", grid_mapping "goes_imager_projection"; a DQF beside it.

The grid is the 2 km full disk coarsened by --coarsen N (N divides 5424: the pixel centres are
those of N x N blocks of 2 km pixels, so scale_factor is N x 5.6e-05) or a window of it
(--window COL,ROW,WIDTH,HEIGHT, in pixels of that grid, as the CONUS and mesoscale sectors are
windows of the full disk with the full disk's scale_factor and their own add_offset).

The Earth is clear ground at --surface-k (default 313.15 K, 40 C: an intensity of 0 under
nephele's infrared rule) off which the fixed grid's space pixels are _FillValue. Each --marker
LAT,LON,T_K[,SIZE] is a cloud: a SIZE x SIZE square of pixels (default 5) at T_K, centred where
the satellite sees the point at latitude LAT, longitude LON and height (surface - T) / 6.5 K/km,
the cloud top nephele's --heights ir gives it (the square's edge pixels blended by the part they
hold, so that its centre is sub-pixel). Where the satellite
sees a point is nephele's fixed grid (PROJ's +proj=geos +sweep=x on WGS84, the satellite the
file's perspective_point_height above its equator, heights above the ellipsoid of semi-axes
a + h, b + h; src/nephele/core/geo.cpp), so that the test can ask nephele's answer to be exact;
--navigation ellipsoid uses the PUG's formulas on the file's GRS80 ellipsoid at the ground
instead (the file's own meaning; GRS80 and WGS84 differ by 0.1 mm in b).

--omit ATTR (repeatable) leaves an attribute of goes_imager_projection, x or y out (written
VAR:ATTR, e.g. goes_imager_projection:perspective_point_height), for the bad-input cases.
--set VAR:ATTR=VALUE overrides one (a number, or a string). --bad-set DIR writes the files of the
bad-input catalogue (BAD_SET below) into DIR.

Also: --compare LAT,LON prints the scan angles of that ground point in nephele's grid and on the
ellipsoid and how far apart they put it (docs/geostationary.md).
"""
import argparse
import math
import sys

import numpy as np

try:
    import netCDF4
except ImportError:  # the caller decides (the ctest skips)
    netCDF4 = None

R_KM = 6371.0  # nephele's sphere (core/geo.h)
H_M = 35786023.0
A_M = 6378137.0
B_M = 6356752.31414
INV_F = 298.2572221
SUB_LON = -75.0
STEP_2KM = 5.6e-05
OFFSET_2KM = 0.151844
N_2KM = 5424
LAPSE_K_PER_KM = 6.5  # nephele's --lapse-rate default (docs/infrared.md)
CMI_SCALE, CMI_OFFSET = 0.06145332, 89.62  # band 13 (10.3 um) CMI, K


def f32(v):
    return float(np.float32(v))


WGS84_A_KM, WGS84_B_KM = 6378.137, 6356.752314245  # nephele's fixed grid (core/geo.h)


def _surface(height_km):
    """nephele's surface height_km above WGS84: the ellipsoid of semi-axes a + h, b + h."""
    return WGS84_A_KM + height_km, WGS84_B_KM + height_km


def nephele_scan_angles(lat, lon, height_km=0.0, sub_lon=SUB_LON, h_km=H_M / 1000.0):
    """nephele's fixed grid (src/nephele/core/geo.cpp): PROJ's geos forward, sweep x, on WGS84
    with the satellite h_km above its equator, of the point of geodetic latitude lat and
    longitude lon on the surface height_km above it."""
    big_a, big_b = _surface(height_km)
    la, dl = math.radians(lat), math.radians(lon - sub_lon)
    c, s = math.cos(la), math.sin(la)
    n = math.sqrt(big_a * big_a * c * c + big_b * big_b * s * s)
    q = (big_a * big_a * c / n * math.cos(dl), big_a * big_a * c / n * math.sin(dl), big_b * big_b * s / n)
    dx = WGS84_A_KM + h_km - q[0]
    return math.atan(q[1] / math.hypot(q[2], dx)), math.atan(q[2] / dx)


def nephele_lat_lon(ax, ay, sub_lon=SUB_LON, h_km=H_M / 1000.0, height_km=0.0):
    """The inverse: the geodetic latitude and longitude of the point height_km above WGS84 on
    the line of sight of scan angles (sweep x); None where the ray misses."""
    d = np.array([-1.0, math.tan(ax) / math.cos(ay), math.tan(ay)])
    d /= np.linalg.norm(d)
    big_a, big_b = _surface(height_km)
    dist = WGS84_A_KM + h_km
    qa = (d[0] ** 2 + d[1] ** 2) / big_a ** 2 + d[2] ** 2 / big_b ** 2
    qb, qc = dist * d[0] / big_a ** 2, dist * dist / big_a ** 2 - 1
    disc = qb * qb - qa * qc
    if disc < 0:
        return None
    t = (-qb - math.sqrt(disc)) / qa
    q = (dist + t * d[0], t * d[1], t * d[2])
    lat = math.atan2(q[2] * big_a ** 2 / big_b ** 2, math.hypot(q[0], q[1]))
    return math.degrees(lat), sub_lon + math.degrees(math.atan2(q[1], q[0]))


def limb_scan_angle(h_km=H_M / 1000.0):
    """nephele's equatorial limb: asin(a / (a + h))."""
    return math.asin(WGS84_A_KM / (WGS84_A_KM + h_km))


def ellipsoid_scan_angles(lat, lon, sub_lon=SUB_LON):
    """The PUG's (vol. 3, 5.1.2.8.1) scan angles of a geodetic latitude/longitude on GRS80."""
    e2 = 1.0 - (B_M / A_M) ** 2
    phi_c = math.atan((B_M / A_M) ** 2 * math.tan(math.radians(lat)))
    rc = B_M / math.sqrt(1.0 - e2 * math.cos(phi_c) ** 2)
    dl = math.radians(lon - sub_lon)
    big_h = H_M + A_M
    sx = big_h - rc * math.cos(phi_c) * math.cos(dl)
    sy = -rc * math.cos(phi_c) * math.sin(dl)
    sz = rc * math.sin(phi_c)
    return math.asin(-sy / math.sqrt(sx * sx + sy * sy + sz * sz)), math.atan(sz / sx)


def ellipsoid_lat_lon(ax, ay, sub_lon=SUB_LON):
    """The PUG's inverse: geodetic latitude/longitude of scan angles on GRS80."""
    big_h = H_M + A_M
    a = math.sin(ax) ** 2 + math.cos(ax) ** 2 * (math.cos(ay) ** 2 + (A_M / B_M) ** 2 * math.sin(ay) ** 2)
    b = -2.0 * big_h * math.cos(ax) * math.cos(ay)
    c = big_h * big_h - A_M * A_M
    disc = b * b - 4 * a * c
    if disc < 0:
        return None
    rs = (-b - math.sqrt(disc)) / (2 * a)
    sx, sy, sz = rs * math.cos(ax) * math.cos(ay), -rs * math.sin(ax), rs * math.cos(ax) * math.sin(ay)
    lat = math.atan((A_M / B_M) ** 2 * sz / math.hypot(big_h - sx, sy))
    return math.degrees(lat), sub_lon - math.degrees(math.atan(sy / (big_h - sx)))


def great_circle_km(lat0, lon0, lat1, lon1):
    p0, p1 = math.radians(lat0), math.radians(lat1)
    dp, dl = p1 - p0, math.radians(lon1 - lon0)
    h = math.sin(dp / 2) ** 2 + math.cos(p0) * math.cos(p1) * math.sin(dl / 2) ** 2
    return 2 * R_KM * math.asin(min(1.0, math.sqrt(h)))


def grid(coarsen, window):
    """Packing of x and y (scale, offset, count) and the window's first column/row."""
    if N_2KM % coarsen:
        sys.exit(f"--coarsen {coarsen} does not divide {N_2KM}")
    step = STEP_2KM * coarsen
    # The centre of block j is the 2 km grid's pixel coarsen * j + (coarsen - 1) / 2.
    x0 = -OFFSET_2KM + STEP_2KM * (coarsen - 1) / 2.0
    n = N_2KM // coarsen
    col, row, w, h = window if window else (0, 0, n, n)
    if col < 0 or row < 0 or col + w > n or row + h > n:
        sys.exit(f"--window {window} is not inside the {n} x {n} grid")
    return step, x0 + step * col, -x0 - step * row, w, h


# The bad-input files (tests/bad/catalogue.txt, run_case.sh's option "goesr"): a small full disk
# (48 x 48 pixels of 113 x 2 km) with one thing wrong, and the good one.
BAD_SET = {
    "goesr_good.nc": [],
    "goesr_no_height.nc": ["--omit", "goes_imager_projection:perspective_point_height"],
    "goesr_no_sub_lon.nc": ["--omit", "goes_imager_projection:longitude_of_projection_origin"],
    "goesr_no_sweep.nc": ["--omit", "goes_imager_projection:sweep_angle_axis"],
    "goesr_no_grid_mapping_name.nc": ["--omit", "goes_imager_projection:grid_mapping_name"],
    "goesr_x_unscaled.nc": ["--omit", "x:scale_factor"],
    "goesr_no_units.nc": ["--omit", "x:units", "--omit", "y:units"],
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("output", nargs="?")
    ap.add_argument("--coarsen", type=int, default=8)
    ap.add_argument("--window", type=lambda s: tuple(int(v) for v in s.split(",")))
    ap.add_argument("--variable", default="CMI", choices=["CMI", "Rad"])
    ap.add_argument("--surface-k", type=float, default=313.15)
    ap.add_argument("--marker", action="append", default=[])
    ap.add_argument("--navigation", default="nephele", choices=["nephele", "ellipsoid"])
    ap.add_argument("--omit", action="append", default=[])
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--format", default="NETCDF4", choices=["NETCDF4", "NETCDF3_CLASSIC"])
    ap.add_argument("--compare", help="LAT,LON: the sphere's and the ellipsoid's scan angles, and the distance")
    ap.add_argument("--print-markers", action="store_true", help="print each marker's pixel and cloud top")
    ap.add_argument("--bad-set", metavar="DIR", help="write the bad-input files (BAD_SET) into DIR")
    args = ap.parse_args(argv)

    if args.bad_set:
        for name, extra in BAD_SET.items():
            main([f"{args.bad_set}/{name}", "--coarsen", "113", "--marker", "25,-80,220,3"] + extra)
        return

    if args.compare:
        lat, lon = (float(v) for v in args.compare.split(","))
        es = ellipsoid_scan_angles(lat, lon)
        ss = nephele_scan_angles(lat, lon)
        back = nephele_lat_lon(*es)
        print(f"ellipsoid (PUG) scan angles {es[0]:.7f} {es[1]:.7f} rad; nephele {ss[0]:.7f} {ss[1]:.7f} rad; "
              f"difference {abs(es[0] - ss[0]) / STEP_2KM:.2f} x {abs(es[1] - ss[1]) / STEP_2KM:.2f} 2-km pixels; "
              f"the file's scan angles read by nephele: {back[0]:.4f} {back[1]:.4f}, "
              f"{great_circle_km(lat, lon, *back):.1f} km from {lat} {lon}")
        return
    if not args.output:
        ap.error("the output file is required")
    if netCDF4 is None:
        sys.exit("no netCDF4 for python")

    step, x_off, y_off, w, h = grid(args.coarsen, args.window)
    xs = np.array([f32(x_off) + f32(step) * i for i in range(w)])  # as a reader unpacks them (float32 attributes)
    ys = np.array([f32(y_off) - f32(step) * j for j in range(h)])

    # The Earth's disk (nephele's WGS84; the PUG's GRS80 with --navigation ellipsoid).
    ax, ay = np.meshgrid(xs, ys)
    if args.navigation == "nephele":
        dist = WGS84_A_KM + H_M / 1000.0  # the ray meets WGS84 (sweep x directions)
        dy, dz = np.tan(ax) / np.cos(ay), np.tan(ay)
        qa = (1 + dy ** 2) / WGS84_A_KM ** 2 + dz ** 2 / WGS84_B_KM ** 2
        on_earth = (dist / WGS84_A_KM ** 2) ** 2 - qa * (dist ** 2 / WGS84_A_KM ** 2 - 1) >= 0
    else:
        big_h = H_M + A_M
        qa = np.sin(ax) ** 2 + np.cos(ax) ** 2 * (np.cos(ay) ** 2 + (A_M / B_M) ** 2 * np.sin(ay) ** 2)
        qb = -2.0 * big_h * np.cos(ax) * np.cos(ay)
        on_earth = qb * qb - 4 * qa * (big_h * big_h - A_M * A_M) >= 0
    temperature = np.where(on_earth, args.surface_k, np.nan)
    for spec in args.marker:
        parts = [float(v) for v in spec.split(",")]
        lat, lon, t_k = parts[:3]
        size = parts[3] if len(parts) > 3 else 5.0
        top_km = (args.surface_k - t_k) / LAPSE_K_PER_KM
        if args.navigation == "nephele":
            mx, my = nephele_scan_angles(lat, lon, top_km)
        else:
            mx, my = ellipsoid_scan_angles(lat, lon)  # the ground point: a check of the navigation, not of heights
        # The marker's centre in pixels (pixel i's centre at i + 0.5, as GDAL and nephele count).
        # Its edge pixels take the part of the square they hold (the temperature blended by
        # area), so that the centroid of its coldness is the marker's point, not the nearest
        # pixel's centre.
        px = (mx - f32(x_off)) / f32(step) + 0.5
        py = (f32(y_off) - my) / f32(step) + 0.5
        x0, y0 = px - size / 2.0, py - size / 2.0
        if x0 < 0 or y0 < 0 or x0 + size > w or y0 + size > h:
            sys.exit(f"marker {spec} at pixel {px:.1f},{py:.1f} is outside the grid")
        for j in range(int(y0), int(math.ceil(y0 + size))):
            cover_y = min(j + 1, y0 + size) - max(j, y0)
            for i in range(int(x0), int(math.ceil(x0 + size))):
                cover = cover_y * (min(i + 1, x0 + size) - max(i, x0))
                if cover > 0 and np.isfinite(temperature[j, i]):
                    temperature[j, i] += cover * (t_k - args.surface_k)
        if args.print_markers:
            print(f"marker {lat} {lon} top_km {top_km:.3f} pixel {px:.6f} {py:.6f} scan {mx:.7f} {my:.7f}")

    ds = netCDF4.Dataset(args.output, "w", format=args.format)
    omit = set(args.omit)
    overrides = {}
    for s in args.set:
        key, value = s.split("=", 1)
        try:
            overrides[key] = float(value)
        except ValueError:
            overrides[key] = value

    def attrs(var, name, items):
        for key, value in items:
            full = f"{name}:{key}"
            if full in omit:
                continue
            var.setncattr(key, overrides.pop(full, value))
        for full in [k for k in overrides if k.startswith(name + ":")]:
            var.setncattr(full.split(":", 1)[1], overrides.pop(full))

    nc4 = args.format == "NETCDF4"
    ds.setncatts({
        "naming_authority": "gov.nesdis.noaa",
        "Conventions": "CF-1.7",
        "Metadata_Conventions": "Unidata Dataset Discovery v1.0",
        "standard_name_vocabulary": "CF Standard Name Table (v35, 20 July 2016)",
        "institution": "DOC/NOAA/NESDIS > U.S. Department of Commerce, National Oceanic and Atmospheric "
                       "Administration, National Environmental Satellite, Data, and Information Services",
        "project": "GOES",
        "title": "ABI L2 Cloud and Moisture Imagery",
        "summary": "A synthetic file in the layout of NOAA's (nephele tests/geostationary/make_goesr_netcdf.py)",
        "platform_ID": "G16",
        "instrument_type": "GOES R Series Advanced Baseline Imager",
        "scene_id": "Full Disk",
        "instrument_ID": "FM1",
        "dataset_name": "OR_ABI-L2-CMIPF-M6C13_G16_s20232681200207_e20232681209515_c20232681209593.nc",
        "title_band": "13",
        "spatial_resolution": f"{2 * args.coarsen}km at nadir",
        "orbital_slot": "GOES-East",
        "timeline_id": "ABI Mode 6",
        "production_site": "NSOF",
        "production_environment": "OE",
    })
    ds.createDimension("y", h)
    ds.createDimension("x", w)
    ds.createDimension("number_of_time_bounds", 2)
    zlib = {"zlib": True, "complevel": 4} if nc4 else {}

    # _FillValue: CMI -1 (65535 unsigned), L1b Rad 4095 (a 12-bit band's).
    fill = -1 if args.variable == "CMI" else 4095
    data = ds.createVariable(args.variable, "i2", ("y", "x"), fill_value=np.int16(fill), **zlib)
    data.set_auto_maskandscale(False)
    if args.variable == "CMI":
        scale, offset = CMI_SCALE, CMI_OFFSET
        attrs(data, args.variable, [
            ("long_name", "ABI L2+ Cloud and Moisture Imagery brightness temperature at top of atmosphere"),
            ("standard_name", "toa_brightness_temperature"), ("_Unsigned", "true"),
            ("sensor_band_bit_depth", np.int8(12)), ("valid_range", np.array([0, 4095], "i2")),
            ("scale_factor", np.float32(scale)), ("add_offset", np.float32(offset)), ("units", "K"),
            ("resolution", f"y: {step:.6f} rad x: {step:.6f} rad"),
            ("coordinates", "band_id band_wavelength t y x"), ("grid_mapping", "goes_imager_projection"),
            ("cell_methods", "t: point area: point"), ("ancillary_variables", "DQF"),
        ])
        packed = np.round((temperature - f32(offset)) / f32(scale))
    else:
        # L1b band 13 radiance (mW / (m2 sr cm-1)); the temperatures are not converted: the
        # values are only there to be read (the projection is what this file is for).
        scale, offset = 0.04572892, -1.6443
        attrs(data, args.variable, [
            ("long_name", "ABI L1b Radiances"),
            ("standard_name", "toa_outgoing_radiance_per_unit_wavenumber"), ("_Unsigned", "true"),
            ("sensor_band_bit_depth", np.int8(12)), ("valid_range", np.array([0, 4094], "i2")),
            ("scale_factor", np.float32(scale)), ("add_offset", np.float32(offset)),
            ("units", "mW m-2 sr-1 (cm-1)-1"), ("resolution", f"y: {step:.6f} rad x: {step:.6f} rad"),
            ("coordinates", "band_id band_wavelength t y x"), ("grid_mapping", "goes_imager_projection"),
            ("cell_methods", "t: point area: point"), ("ancillary_variables", "DQF"),
        ])
        packed = np.round((400.0 - temperature) / 4.0 / f32(scale))
    packed = np.where(np.isfinite(packed), np.clip(packed, 0, 4094), fill).astype("i2")
    data[:, :] = packed

    dqf = ds.createVariable("DQF", "i1", ("y", "x"), fill_value=np.int8(-1), **zlib)
    dqf.set_auto_maskandscale(False)
    dqf.setncatts({"long_name": "ABI L2+ Cloud and Moisture Imagery data quality flags",
                   "standard_name": "status_flag", "_Unsigned": "true", "valid_range": np.array([0, 3], "i1"),
                   "units": "1", "coordinates": "band_id band_wavelength t y x",
                   "grid_mapping": "goes_imager_projection", "cell_methods": "t: point area: point",
                   "flag_values": np.array([0, 1, 2, 3], "i1"),
                   "flag_meanings": "good_pixel_qf conditionally_usable_pixel_qf out_of_range_pixel_qf "
                                    "no_value_pixel_qf"})
    dqf[:, :] = np.where(np.isfinite(temperature), 0, 3).astype("i1")

    t = ds.createVariable("t", "f8")
    t.setncatts({"long_name": "J2000 epoch mid-point between the start and end image scan in seconds",
                 "standard_name": "time", "units": "seconds since 2000-01-01 12:00:00", "axis": "T",
                 "bounds": "time_bounds"})
    t.assignValue(749001941.0)

    for name, offset_value, scale_value, axis, long_name in (
            ("y", y_off, -step, "Y", "GOES fixed grid projection y-coordinate"),
            ("x", x_off, step, "X", "GOES fixed grid projection x-coordinate")):
        v = ds.createVariable(name, "i2", (name,), **zlib)
        v.set_auto_maskandscale(False)
        attrs(v, name, [("scale_factor", np.float32(scale_value)), ("add_offset", np.float32(offset_value)),
                        ("units", "rad"), ("axis", axis), ("long_name", long_name),
                        ("standard_name", f"projection_{name}_coordinate")])
        v[:] = np.arange(h if name == "y" else w, dtype="i2")

    p = ds.createVariable("goes_imager_projection", "i4")
    attrs(p, "goes_imager_projection", [
        ("long_name", "GOES-R ABI fixed grid projection"), ("grid_mapping_name", "geostationary"),
        ("perspective_point_height", H_M), ("semi_major_axis", A_M), ("semi_minor_axis", B_M),
        ("inverse_flattening", INV_F), ("latitude_of_projection_origin", 0.0),
        ("longitude_of_projection_origin", SUB_LON), ("sweep_angle_axis", "x"),
    ])
    p.assignValue(-2147483647)

    for name, value, units in (("nominal_satellite_subpoint_lat", 0.0, "degrees_north"),
                               ("nominal_satellite_subpoint_lon", SUB_LON, "degrees_east"),
                               ("nominal_satellite_height", H_M / 1000.0, "km")):
        v = ds.createVariable(name, "f4")
        v.setncatts({"long_name": name.replace("_", " "), "units": units})
        v.assignValue(value)
    ds.createDimension("band", 1)
    band = ds.createVariable("band_id", "i1", ("band",))
    band.setncatts({"long_name": "ABI band number", "standard_name": "sensor_band_identifier", "units": "1"})
    band[:] = [13]
    wl = ds.createVariable("band_wavelength", "f4", ("band",))
    wl.setncatts({"long_name": "ABI band central wavelength", "standard_name": "sensor_band_central_radiation_wavelength",
                  "units": "um"})
    wl[:] = [10.33]
    tb = ds.createVariable("time_bounds", "f8", ("number_of_time_bounds",))
    tb.setncatts({"long_name": "Scan start and end times in seconds since epoch (2000-01-01 12:00:00)"})
    tb[:] = [749001720.0, 749002161.0]
    # The image's centre in scan angles, as the files give it.
    for name, value in (("x_image", x_off + step * (w - 1) / 2.0), ("y_image", y_off - step * (h - 1) / 2.0)):
        v = ds.createVariable(name, "f4")
        v.setncatts({"long_name": f"GOES-R fixed grid projection {name[0]}-coordinate center of image",
                     "standard_name": f"projection_{name[0]}_coordinate", "units": "rad", "axis": name[0].upper()})
        v.assignValue(value)
    ds.close()


if __name__ == "__main__":
    main()
