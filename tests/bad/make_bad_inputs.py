#!/usr/bin/env python3
"""Writes the catalogue of bad inputs (tests/data/bad/) from the real samples.

Each file is small and broken in one way; tests/bad/catalogue.txt says what nephele must answer.
Run it again after changing it: python3 tests/bad/make_bad_inputs.py.
With --large DIR it writes the one large case (a model of a million metaballs, ~90 MB) into DIR
at test time instead of the repository.
"""
import json
import math
import os
import random
import struct
import sys
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "tests", "data", "bad")
SAMPLE = os.path.join(ROOT, "data", "samples", "irma_goes13_ir_20170907_1215Z.png")
NETCDF = os.path.join(ROOT, "tests", "data", "real")


def write(name, data):
    mode = "w" if isinstance(data, str) else "wb"
    os.makedirs(os.path.dirname(os.path.join(OUT, name)), exist_ok=True)
    with open(os.path.join(OUT, name), mode) as f:
        f.write(data)


def png_chunk(kind, payload):
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload) & 0xFFFFFFFF)


def png(width, height, rows):
    """A grey 8-bit PNG; rows is the raw scanlines (filter byte + pixels) or None for no data."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    idat = zlib.compress(rows) if rows is not None else zlib.compress(b"\0" * 64)
    return b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + png_chunk(b"IDAT", idat) + png_chunk(b"IEND", b"")


def tiff_float(width, height, values):
    """A baseline little-endian TIFF of one float32 band, uncompressed, one strip."""
    data = struct.pack("<%df" % len(values), *values)
    entries = [  # tag, type, count, value
        (256, 4, 1, width), (257, 4, 1, height), (258, 3, 1, 32), (259, 3, 1, 1), (262, 3, 1, 1),
        (273, 4, 1, 8), (277, 3, 1, 1), (278, 4, 1, height), (279, 4, 1, len(data)), (339, 3, 1, 3),
    ]
    ifd_offset = 8 + len(data)
    ifd = struct.pack("<H", len(entries))
    for tag, kind, count, value in entries:
        ifd += struct.pack("<HHI", tag, kind, count) + (struct.pack("<HH", value, 0) if kind == 3 else struct.pack("<I", value))
    ifd += struct.pack("<I", 0)
    return b"II*\0" + struct.pack("<I", ifd_offset) + data + ifd


def model(balls, **overrides):
    m = {"format": "nephele.clouds", "version": 1, "width": 64, "height": 48, "pixel_size_km": 4.0,
         "base_height": 0.5, "vertical_scale": 0.5,
         "synthesis": {"kappa1": 1.0, "gain": 1.0, "background": {"value": 0.2}}, "metaballs": balls}
    m.update(overrides)
    return json.dumps(m, indent=1)


GOOD_BALL = {"center": [32, 24, 2], "radius": 6, "density": 0.3}


def large(folder, count=1_000_000):
    random.seed(1)
    w = h = 2000
    balls = ",".join('{"center":[%.2f,%.2f,5],"radius":%.2f,"density":0.01}' % (random.uniform(0, w), random.uniform(0, h),
                                                                                random.uniform(1, 4)) for _ in range(count))
    text = model([], width=w, height=h, pixel_size_km=2.0).replace('"metaballs": []', '"metaballs": [' + balls + "]")
    with open(os.path.join(folder, "million_metaballs.json"), "w") as f:
        f.write(text)


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--large":
        large(sys.argv[2])
        return
    os.makedirs(OUT, exist_ok=True)
    sample = open(SAMPLE, "rb").read()

    # Images.
    write("empty.png", b"")
    write("truncated.png", sample[: len(sample) // 3])
    write("text_named.png", "this is not an image\n")
    write("garbage.tif", bytes(random.Random(7).getrandbits(8) for _ in range(4096)))
    write("zero_width.tif", tiff_float(0, 8, []))
    write("one_pixel.png", png(1, 1, b"\0\xff"))
    write("huge_declared.png", png(200_000, 200_000, None))
    write("flat.png", png(16, 16, b"".join(b"\0" + b"\x80" * 16 for _ in range(16))))
    nan_inf = [float("nan") if (i * 7) % 11 == 0 else float("inf") if i % 13 == 0 else 200.0 + (i % 64)
               for i in range(64 * 48)]
    write("nan_inf.tif", tiff_float(64, 48, nan_inf))
    write("all_nan.tif", tiff_float(16, 16, [float("nan")] * 256))
    write("mask_wrong_size.png", png(5, 3, b"".join(b"\0" + b"\0" * 5 for _ in range(3))))
    # A classic NetCDF header declaring 2^31 - 1 variables in a 64-byte file: libnetcdf would
    # allocate tables for them first (and crash when that fails; netcdf_header.h).
    write("huge_count.nc", b"CDF\x01" + struct.pack(">I", 0) + struct.pack(">II", 10, 1) + struct.pack(">I", 1) + b"x\0\0\0"
          + struct.pack(">I", 3) + struct.pack(">II", 0, 0) + struct.pack(">II", 11, 0x7FFFFFFF) + b"\0" * 20)
    nc = [f for f in os.listdir(NETCDF) if f.endswith(".nc")]
    if nc:
        write("truncated.nc", open(os.path.join(NETCDF, nc[0]), "rb").read()[:2048])

    # Models.
    write("model_empty.json", "")
    write("model_malformed.json", '{"format": "nephele.clouds", "version": 1, "metaballs": [')
    write("model_not_object.json", "[1, 2, 3]\n")
    write("model_wrong_format.json", model([GOOD_BALL], format="something.else"))
    write("model_wrong_version.json", model([GOOD_BALL], version=99))
    # Model version 2's detail field (64 x 48 uint16 codes, base64).
    import base64
    codes = base64.b64encode(struct.pack("<%dH" % (64 * 48), *([8192] * (64 * 48)))).decode()
    detail = {"type": "column_factor", "encoding": "uint16le-base64", "step": 8 / 65535, "data": codes}
    write("model_detail_in_v1.json", model([GOOD_BALL], detail=detail))
    write("model_detail_short.json", model([GOOD_BALL], version=2, detail=dict(detail, data=codes[:-8])))
    write("model_detail_not_base64.json", model([GOOD_BALL], version=2, detail=dict(detail, data="*" * len(codes))))
    write("model_detail_bad_step.json", model([GOOD_BALL], version=2, detail=dict(detail, step=0)))
    noise = {"amount": 0.5, "scale_km": 2, "seed": 1}
    write("model_noise_in_v1.json", model([GOOD_BALL], detail_noise=noise))
    write("model_noise_amount.json", model([GOOD_BALL], version=2, detail_noise=dict(noise, amount=3)))
    write("model_noise_seed.json", model([GOOD_BALL], version=2, detail_noise=dict(noise, seed=-1)))
    write("model_negative_radius.json", model([{"center": [32, 24, 2], "radius": -3, "density": 0.3}]))
    write("model_negative_density.json", model([{"center": [32, 24, 2], "radius": 3, "density": -0.3}]))
    write("model_string_radius.json", model([{"center": [32, 24, 2], "radius": "NaN", "density": 0.3}]))
    write("model_infinite_density.json", model([{"center": [32, 24, 2], "radius": 3, "density": 0.3}]).replace("0.3", "1e999"))
    write("model_float_overflow.json", model([{"center": [32, 24, 2], "radius": 3, "density": 1e300}]))
    write("model_far_outside.json", model([GOOD_BALL, {"center": [1e7, 24, 2], "radius": 6, "density": 0.3}]))
    write("model_huge_radius.json", model([{"center": [32, 24, 2], "radius": 1e6, "density": 0.3}]))
    write("model_bad_center.json", model([{"center": [32, 24], "radius": 3, "density": 0.3}]))
    write("model_zero_size.json", model([GOOD_BALL], width=0))
    write("model_huge_size.json", model([GOOD_BALL], width=2_000_000_000, height=2_000_000_000))
    write("model_missing_key.json", model([GOOD_BALL]).replace('"pixel_size_km": 4.0,', ""))
    write("model_good.json", model([GOOD_BALL]))
    # A model whose background is an image beside it, and a good flow file: the inputs of the
    # "never overwrite an input" cases (run_case.sh's "inputs" option copies them).
    write("m.json", model([GOOD_BALL], synthesis={"kappa1": 1.0, "gain": 1.0, "background": {"image": "m.background.png"}}))
    write("m.background.png", png(64, 48, b"".join(b"\0" + bytes([40 + x for x in range(64)]) for _ in range(48))))
    write("flow_good.json", json.dumps({"format": "nephele.flow", "version": 1,
                                        "curves": [[[10, 10], [20, 10], [30, 10], [40, 10]]]}))
    # One 64x32 frame, planar and as a whole-Earth map: an animation may not mix them.
    write("model_planar_64x32.json", model([GOOD_BALL], height=32))
    write("model_map_projection.json", model([GOOD_BALL], height=32, projection={"type": "equirectangular", "lon_west": -180}))
    # model_good.json with 2 km pixels instead of 4: another frame, which an animation may not mix.
    write("model_pixel_size_2km.json", model([GOOD_BALL], pixel_size_km=2.0))

    # Colour tables (--colour-table) and geostationary disks (--projection geostationary).
    write("colour_table_bad.csv", "r,g,b,value\n0,0,0,1\n0,300,0,2\n")
    write("colour_table_red.csv", "# only red\n255,0,0,1\n")
    # A square of opaque grey on a transparent 32 x 32 image: its valid pixels are no disk.
    rows = b"".join(b"\0" + b"".join(b"\x80\xff" if 4 <= x < 28 and 4 <= y < 28 else b"\0\0" for x in range(32))
                    for y in range(32))
    ihdr = struct.pack(">IIBBBBB", 32, 32, 8, 4, 0, 0, 0)
    write("square_not_disk.png", b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + png_chunk(b"IDAT", zlib.compress(rows))
          + png_chunk(b"IEND", b""))
    geos = {"type": "geostationary", "sub_lon": 0.0, "satellite_height_km": 35786.0, "disk": [32, 24, 20]}
    write("model_geos_bad_disk.json", model([GOOD_BALL], projection=dict(geos, disk=[32, 24])))
    write("model_geos_good.json", model([GOOD_BALL], projection=geos))

    # Animation folders for nephele view (nephele animate -o DIR --models writes animation.json and
    # frame_NNNN.json): a report that is not nephele's (a flow file), a frame without its model,
    # a frame model that is not a model.
    report = {"format": "nephele.animation", "version": 1, "inputs": ["a.json", "b.json"], "flow": "auto",
              "frames_per_interval": 1, "frames": {"first": 0, "last": 1, "total": 2, "kept": 0}}
    write("animation_not_nephele/animation.json", json.dumps({"format": "nephele.flow", "version": 1, "curves": []}))
    write("animation_frame_missing/animation.json", json.dumps(report, indent=1))
    write("animation_frame_missing/frame_0000.json", model([GOOD_BALL]))
    write("animation_frame_not_model/animation.json", json.dumps(report, indent=1))
    write("animation_frame_not_model/frame_0000.json", model([GOOD_BALL]))
    write("animation_frame_not_model/frame_0001.json", model([GOOD_BALL], format="something.else"))

    # Flow fields.
    write("flow_malformed.json", '{"curves": [[[0, 0], [1, 1]')
    flow = {"format": "nephele.flow", "version": 1}
    write("flow_short_curve.json", json.dumps(dict(flow, curves=[[[0, 0], [10, 10], [20, 20]]])))
    write("flow_not_numbers.json", json.dumps(dict(flow, curves=[[[0, 0], ["a", 1], [2, 2], [3, 3]]])))
    write("flow_overflow.json", json.dumps(dict(flow, curves=[[[0, 0], [1e300, 1], [2, 2], [3, 3]]])))
    write("flow_wrong_format.json", json.dumps({"curves": [[[0, 0], [1, 1], [2, 2], [3, 3]]]}))
    write("flow_bad_path.svg", '<svg xmlns="http://www.w3.org/2000/svg"><path d="M 10 10 C 20 20 30"/></svg>\n')
    write("flow_no_paths.svg", '<svg xmlns="http://www.w3.org/2000/svg"><rect width="5" height="5"/></svg>\n')
    write("flow_not_xml.svg", "<svg><path d='M 0 0 C 1 1 2 2 3 3'></svg\n")


if __name__ == "__main__":
    main()
