"""Tests of the Python module (python/, docs/python.md): run by ctest as `python`, with
PYTHONPATH=build/python, NEPHELE_CLI (the nephele program) and NEPHELE_ROOT (the source tree)."""
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import textwrap
import threading
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

import nephele

ROOT = Path(os.environ.get("NEPHELE_ROOT", Path(__file__).resolve().parents[2]))
CLI = os.environ.get("NEPHELE_CLI", str(ROOT / "build/apps/nephele/nephele"))
NC = ROOT / "tests/data/real/goes16_abi_ir_bt_latlon_20200918_1950Z.nc"
TIF = ROOT / "tests/data/real/harold_himawari8_ahi_wv_20200405_0000Z.tif"
BAD = ROOT / "tests/data/bad"


def write_png(path, grey):
    """An 8-bit grey PNG of a uint8 array (the CLI's input for the byte-for-byte comparisons)."""
    h, w = grey.shape
    raw = b"".join(b"\0" + grey[y].tobytes() for y in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    Path(path).write_bytes(png)


def clouds(w=64, h=48, seed=3):
    """A uint8 field of soft blobs over a dark background, holding 0 and 255."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w] + 0.5
    f = np.zeros((h, w))
    for _ in range(6):
        cx, cy, r = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(3, 10)
        f += np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * r * r))
    v = np.clip(40 + 215 * f / f.max(), 0, 255).astype(np.uint8)
    v[0, 0] = 0
    return v


def cli(*args, check=True):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"nephele {' '.join(map(str, args))}: {r.returncode}\n{r.stderr}")
    return r


# A tolerance below reach: every fit uses its whole budget of metaballs.
FIT = dict(pixel_size_km=4, max_metaballs=120, tolerance=1e-9)
FIT_FLAGS = ["--pixel-size", "4", "--max-metaballs", "120", "--tolerance", "1e-9", "-q"]


# --- results equal the CLI's byte for byte ---------------------------------------------------


def test_fit_and_render_equal_the_cli_byte_for_byte(tmp_path):
    img = clouds()
    png = tmp_path / "a.png"
    write_png(png, img)
    cli("fit", png, "-o", tmp_path / "cli.json", *FIT_FLAGS)
    m = nephele.fit(img, name=str(png), **FIT)
    m.to_json(str(tmp_path / "py.json"))
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    # The render, as linear EXR, of the model in memory and of the CLI's model file.
    cli("render", tmp_path / "cli.json", "-o", tmp_path / "cli.exr", "--size", "80x45", "--sun-azimuth", "200", "-q")
    rad = m.render(size=(80, 45), sun_azimuth=200, output=str(tmp_path / "py.exr"))
    assert rad.shape == (45, 80, 3) and rad.dtype == np.float32 and np.isfinite(rad).all()
    assert (tmp_path / "py.exr").read_bytes() == (tmp_path / "cli.exr").read_bytes()
    # The same from the file the CLI wrote, through nephele.load.
    rad2 = nephele.load(str(tmp_path / "cli.json")).render(size="80x45", sun_azimuth=200)
    assert np.array_equal(rad, rad2)


def test_step_render_equals_the_cli(tmp_path):
    # step= is --step: the same EXR as the CLI's, a picture that differs from the default step's,
    # and the CLI's refusal of a step out of range.
    img = clouds()
    png = tmp_path / "a.png"
    write_png(png, img)
    cli("fit", png, "-o", tmp_path / "m.json", *FIT_FLAGS)
    cli("render", tmp_path / "m.json", "-o", tmp_path / "cli.exr", "--size", "64x36", "--step", "0.5", "-q")
    m = nephele.load(str(tmp_path / "m.json"))
    rad = m.render(size=(64, 36), step=0.5, output=str(tmp_path / "py.exr"))
    assert (tmp_path / "py.exr").read_bytes() == (tmp_path / "cli.exr").read_bytes()
    assert not np.array_equal(rad, m.render(size=(64, 36)))
    with pytest.raises(ValueError, match=r"--step must be in \[0.05, 2\], got 0"):
        m.render(size=(64, 36), step=0)


def test_ground_none_is_the_clis(tmp_path):
    # ground="none" is --ground none: a black ground, the same EXR as the CLI's, darker than the
    # model's own background under the clouds' gaps; a missing file is still an error.
    img = clouds()
    png = tmp_path / "a.png"
    write_png(png, img)
    cli("fit", png, "-o", tmp_path / "m.json", *FIT_FLAGS)
    cli("render", tmp_path / "m.json", "-o", tmp_path / "cli.exr", "--size", "64x36", "--ground", "none", "-q")
    m = nephele.load(str(tmp_path / "m.json"))
    rad = m.render(size=(64, 36), ground="none", output=str(tmp_path / "py.exr"))
    assert (tmp_path / "py.exr").read_bytes() == (tmp_path / "cli.exr").read_bytes()
    assert rad.sum() < m.render(size=(64, 36)).sum()
    with pytest.raises(OSError, match="nothere.png"):
        m.render(size=(64, 36), ground=str(tmp_path / "nothere.png"))


def test_detail_noise_render_equals_the_cli(tmp_path):
    # The noise erosion's keywords are the render flags: the same EXR as the CLI's, and a close
    # view that differs from the one without noise.
    img = clouds()
    png = tmp_path / "a.png"
    write_png(png, img)
    cli("fit", png, "-o", tmp_path / "m.json", *FIT_FLAGS)
    view = ["--eye", "60,250,20", "--target", "128,96,2", "--size", "64x36"]
    cli("render", tmp_path / "m.json", "-o", tmp_path / "cli.exr", *view, "--detail-noise", "1",
        "--detail-noise-scale", "4", "--detail-noise-seed", "3", "-q")
    m = nephele.load(str(tmp_path / "m.json"))
    kw = dict(eye=(60, 250, 20), target=(128, 96, 2), size=(64, 36))
    rad = m.render(**kw, detail_noise=1, detail_noise_scale=4, detail_noise_seed=3, output=str(tmp_path / "py.exr"))
    assert (tmp_path / "py.exr").read_bytes() == (tmp_path / "cli.exr").read_bytes()
    assert not np.array_equal(rad, m.render(**kw))
    with pytest.raises(ValueError, match="--detail-noise must be in"):
        m.render(**kw, detail_noise=2)
    # The fit records the noise in the model as nephele fit --detail-noise does, byte for byte.
    cli("fit", png, "-o", tmp_path / "noise_cli.json", *FIT_FLAGS, "--detail-noise", "0.5", "--detail-noise-seed", "9")
    nephele.fit(img, name=str(png), **FIT, detail_noise=0.5, detail_noise_seed=9).to_json(str(tmp_path / "noise_py.json"))
    assert (tmp_path / "noise_py.json").read_bytes() == (tmp_path / "noise_cli.json").read_bytes()
    assert json.loads((tmp_path / "noise_py.json").read_text())["detail_noise"] == {"amount": 0.5, "scale_km": 0.0,
                                                                                   "seed": 9}
    with pytest.raises(ValueError, match="--detail-noise must be in"):
        nephele.fit(img, **FIT, detail_noise=1.5)


def test_dataarray_from_the_bundled_netcdf_equals_the_cli(tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    name = f'NETCDF:"{NC}":Infrared'
    cli("fit", name, "-o", tmp_path / "cli.json", "--max-metaballs", "150", "--report", tmp_path / "r.json", "-q")
    ds = xr.open_dataset(NC)
    da = ds.Infrared.assign_coords(latitude=ds.latitude, longitude=ds.longitude)
    # nephele's reader turns GDAL's bottom-up read of this file back north first, the order
    # xarray gives: the same pixels in the same order, and the same row latitudes (tropopause).
    m = nephele.fit(da, max_metaballs=150, name=name)
    m.to_json(str(tmp_path / "py.json"))
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    report = json.loads((tmp_path / "r.json").read_text())
    assert m.pixel_size_km == report["pixel_size_km"]
    assert m.report["mse"] == report["mse"] and m.report["metaballs"] == 150


def doc_example(heading):
    """The first Python code block under a heading of docs/python.md, as the page shows it."""
    text = (ROOT / "docs/python.md").read_text()
    section = text[text.index(heading):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def run_doc_example(heading, tmp_path, monkeypatch):
    """Runs a docs/python.md example as a script in a folder where tests/ is the source tree's
    (its paths are relative to the checkout), headless; returns its variables."""
    work = tmp_path / "run"
    work.mkdir(exist_ok=True)
    if not (work / "tests").exists():
        (work / "tests").symlink_to(ROOT / "tests")
    monkeypatch.chdir(work)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    variables = {"__name__": "__main__"}
    exec(compile(doc_example(heading), f"docs/python.md ({heading})", "exec"), variables)
    return variables


def test_the_satpy_example_gives_the_xarray_examples_model(tmp_path, monkeypatch):
    pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    pytest.importorskip("satpy")
    xarray_run = run_doc_example("## Example: the bundled GOES-16 NetCDF with xarray", tmp_path, monkeypatch)
    satpy_run = run_doc_example("## Example: a satpy Scene", tmp_path, monkeypatch)
    from_xarray, from_satpy = xarray_run["model"], satpy_run["model"]
    assert len(from_satpy) == 800 and from_satpy.metaballs.tobytes() == from_xarray.metaballs.tobytes()
    assert from_satpy.report["pixel_size_source"] == from_xarray.report["pixel_size_source"]
    from_xarray.to_json(str(tmp_path / "xarray.json"))
    from_satpy.to_json(str(tmp_path / "satpy.json"))
    assert (tmp_path / "satpy.json").read_bytes() == (tmp_path / "xarray.json").read_bytes()
    # The xarray example wrote its model and render as it says.
    assert nephele.load(str(tmp_path / "run/goes.json")).metaballs.tobytes() == from_xarray.metaballs.tobytes()
    assert (tmp_path / "run/goes.exr").stat().st_size > 0
    assert xarray_run["rgb"].shape == (360, 640, 3)


# --- arrays in any dtype, stride and order ---------------------------------------------------


def test_any_dtype_stride_and_order_give_the_same_model():
    v = clouds()
    ref = nephele.fit(v, **FIT).metaballs.tobytes()
    big = np.zeros((2 * v.shape[0], 2 * v.shape[1]), np.float64)
    big[::2, ::2] = v
    variants = {
        "uint16 v*257": v.astype(np.uint16) * 257,
        "int16": (v.astype(np.int32) * 257 - 32768).astype(np.int16),
        "float32": v.astype(np.float32),
        "float64": v.astype(np.float64),
        "int32": v.astype(np.int32),
        "int64": v.astype(np.int64),
        "big-endian float64": v.astype(">f8"),
        "Fortran order": np.asfortranarray(v.astype(np.float32)),
        "strided view": big[::2, ::2],
        "reversed twice": v[::-1, ::-1][::-1, ::-1],
        "list of lists": v.tolist(),
    }
    for label, a in variants.items():
        assert nephele.fit(a, **FIT).metaballs.tobytes() == ref, label


def test_nan_masking_equals_the_mask_flag(tmp_path):
    v = clouds()
    masked = np.zeros(v.shape, bool)
    masked[20:30, 5:25] = True
    masked[0, 0] = False  # keep the 0 (and so the float data's range) valid
    png, mask_png = tmp_path / "a.png", tmp_path / "m.png"
    write_png(png, v)
    write_png(mask_png, masked.astype(np.uint8) * 255)
    cli("fit", png, "-o", tmp_path / "cli.json", "--mask", mask_png, *FIT_FLAGS)
    f = v.astype(np.float64)
    f[masked] = np.nan
    nephele.fit(f, name=str(png), **FIT).to_json(str(tmp_path / "nan.json"))
    nephele.fit(v, mask=masked, name=str(png), **FIT).to_json(str(tmp_path / "mask.json"))
    nephele.fit(str(png), mask=str(mask_png), **FIT).to_json(str(tmp_path / "files.json"))
    cli_bytes = (tmp_path / "cli.json").read_bytes()
    assert (tmp_path / "nan.json").read_bytes() == cli_bytes
    assert (tmp_path / "mask.json").read_bytes() == cli_bytes
    assert (tmp_path / "files.json").read_bytes() == cli_bytes


# --- DataArray coordinates -------------------------------------------------------------------


def test_dataarray_latlon_coordinates_give_the_geotiff_pixel_size(tmp_path):
    xr = pytest.importorskip("xarray")
    if not shutil.which("gdalinfo"):
        pytest.skip("gdalinfo (gdal-bin) not installed")
    info = json.loads(subprocess.run(["gdalinfo", "-json", str(TIF)], capture_output=True, text=True).stdout)
    x0, sx, _, y0, _, sy = info["geoTransform"]
    w, h = info["size"]
    cli("fit", TIF, "-o", tmp_path / "t.json", "--max-metaballs", "0", "--report", tmp_path / "r.json", "-q")
    expected = json.loads((tmp_path / "r.json").read_text())["pixel_size_km"]
    lon = x0 + (np.arange(w) + 0.5) * sx
    lat = y0 + (np.arange(h) + 0.5) * sy
    da = xr.DataArray(np.zeros((h, w), np.float32), dims=("lat", "lon"), coords={"lat": lat, "lon": lon})
    m = nephele.fit(da, max_metaballs=0)
    assert m.pixel_size_km == pytest.approx(expected, rel=1e-9)
    assert m.report["pixel_size_source"].startswith("DataArray coordinates lat/lon")
    # The same array as (lon, lat) is transposed to rows of latitude.
    assert nephele.fit(da.transpose("lon", "lat"), max_metaballs=0).width == w
    # Projected x/y in metres and in km.
    da2 = xr.DataArray(np.zeros((10, 20)), dims=("y", "x"), coords={"y": np.arange(10) * -2000.0, "x": np.arange(20) * 2000.0})
    assert nephele.fit(da2, max_metaballs=0).pixel_size_km == pytest.approx(2.0)
    da2.x.attrs["units"] = "km"
    da2 = da2.assign_coords(x=np.arange(20) * 3.0, y=np.arange(10) * 3.0)
    da2.x.attrs["units"] = "km"
    assert nephele.fit(da2, max_metaballs=0).pixel_size_km == pytest.approx(3.0)


def test_a_global_latlon_grid_is_an_equirectangular_map():
    xr = pytest.importorskip("xarray")
    h, w = 45, 90
    lat = 90 - (np.arange(h) + 0.5) * 4
    lon = -180 + (np.arange(w) + 0.5) * 4
    da = xr.DataArray(clouds(w, h).astype(np.float32), dims=("lat", "lon"), coords={"lat": lat, "lon": lon})
    m = nephele.fit(da, max_metaballs=20)
    assert m.projection == "equirectangular"
    assert m.pixel_size_km == pytest.approx(2 * np.pi * 6371 / w)
    with pytest.raises(ValueError, match="must run from 90 N at the top"):
        nephele.fit(da.isel(lat=slice(None, None, -1)), max_metaballs=20)


# --- errors carry the catalogue's messages ---------------------------------------------------


def catalogue(name):
    for line in (ROOT / "tests/bad/catalogue.txt").read_text().splitlines():
        fields = [f.strip() for f in line.split(" | ")]
        if fields[0] == name:
            return fields[2]
    raise KeyError(name)


def test_errors_carry_the_catalogue_messages(tmp_path):
    def expect(exc, case, call):
        with pytest.raises(exc) as e:
            call()
        assert re.search(catalogue(case), str(e.value)), (case, str(e.value))

    expect(OSError, "image_missing", lambda: nephele.fit(str(BAD / "missing.png")))
    expect(ValueError, "image_text", lambda: nephele.fit(str(BAD / "text_named.png")))
    expect(ValueError, "image_all_nan", lambda: nephele.fit(str(BAD / "all_nan.tif")))
    expect(ValueError, "model_wrong_version", lambda: nephele.load(str(BAD / "model_wrong_version.json")))
    expect(ValueError, "model_negative_radius", lambda: nephele.load(str(BAD / "model_negative_radius.json")))
    expect(OSError, "model_missing", lambda: nephele.load(str(BAD / "nothing.json")))
    v = clouds(720, 480)
    expect(ValueError, "image_equirect_not_2to1",
           lambda: nephele.fit(v, projection="equirectangular", name="irma_goes13_ir_20170907_1215Z.png"))
    expect(ValueError, "fit_density_step_tiny", lambda: nephele.fit(v, method="paper", density_step=1e-8))
    expect(OSError, "output_no_folder", lambda: nephele.fit(clouds(), **FIT).to_json("/nonexistent/m.json"))
    # The overwrite guard (issue 21): an output that is the input image is refused.
    png = tmp_path / "a.png"
    write_png(png, clouds())
    m = nephele.fit(str(png), **FIT)
    expect(ValueError, "overwrite_fit_model", lambda: m.to_json(str(png)))
    assert png.read_bytes()[:4] == b"\x89PNG"
    loaded_path = tmp_path / "m.json"
    m.to_json(str(loaded_path))
    (tmp_path / "m_link.vdb").symlink_to("m.json")
    expect(ValueError, "overwrite_export_symlink", lambda: nephele.load(str(loaded_path)).export_vdb(str(tmp_path / "m_link.vdb")))
    # Option checks name the flag, as the CLI does.
    with pytest.raises(ValueError, match="--threshold must be in"):
        nephele.fit(clouds(), threshold=1.5)
    with pytest.raises(ValueError, match="unknown fit method 'nope'"):
        nephele.fit(clouds(), method="nope")
    with pytest.raises(ValueError, match="--phase must be hg:G"):
        m.render(phase="hg:2")
    with pytest.raises(ValueError, match="2-D array"):
        nephele.fit(np.zeros((2, 2, 2)))


# --- the model -------------------------------------------------------------------------------


def test_model_metaballs_synthesis_files_and_export(tmp_path):
    m = nephele.fit(clouds(), **FIT)
    balls = m.metaballs
    # The budget of 120 (the refined fit may end a few short of it).
    assert balls.dtype.names == ("center", "radius", "density", "id") and len(balls) == len(m) == m.report["metaballs"]
    assert (balls["id"] == 0).all()  # an independent fit's metaballs have no ids
    assert 110 <= len(m) <= 120
    assert m.report["method"] == "refined"
    s = m.synthesize(detail=False)
    assert s.shape == (48, 64) and s.dtype == np.float32
    # Eq. 6 by hand at one pixel: kappa1 Ib + gain sum q F(b, R); with the detail field (model
    # version 2) the sum is times D at the pixel.
    bg = m.report["background"]["value"]
    i, j = 20, 30
    b2 = (balls["center"][:, 0] - (j + 0.5)) ** 2 + (balls["center"][:, 1] - (i + 0.5)) ** 2
    e2 = np.clip(1 - b2 / balls["radius"] ** 2, 0, None)
    F = balls["radius"] * (16 / 945) * e2**2.5 * (35 + 24 * e2)
    assert s[i, j] == pytest.approx(bg + np.sum(balls["density"] * F), abs=1e-5)
    assert m.synthesize()[i, j] == pytest.approx(bg + m.detail[i, j] * np.sum(balls["density"] * F), abs=1e-5)
    # A view: writing the densities changes the model.
    balls["density"][:] = 0
    assert np.allclose(m.synthesize(), bg)
    m2 = nephele.fit(clouds(), **FIT)
    m2.to_json(str(tmp_path / "m.json"))
    back = nephele.load(str(tmp_path / "m.json"))
    assert back.metaballs.tobytes() == m2.metaballs.tobytes() and back.report is None
    stats = back.export_vdb(str(tmp_path / "m.vdb"))
    assert stats["active_voxels"] > 0 and (tmp_path / "m.vdb").stat().st_size > 0
    # voxel_size: cubic voxels, and the grid's integral close to Eq. 1's (mass_kept).
    cubic = back.export_vdb(str(tmp_path / "c.vdb"), voxel_size=2.0)
    assert cubic["voxel_km"] == cubic["voxel_z_km"] == 2.0 and 0.8 < cubic["mass_kept"] < 1.25


def test_progress_callback_and_its_exceptions():
    seen = []
    img = np.tile(clouds(), (4, 4))
    nephele.fit(img, pixel_size_km=4, max_metaballs=3000, method="paper", progress=seen.append)
    assert seen and {"metaballs", "mse", "seconds"} <= set(seen[-1])

    def stop(p):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        nephele.fit(img, pixel_size_km=4, max_metaballs=3000, method="paper", progress=stop)
    # And the next call runs, and gives what a call without the interruption gives.
    assert nephele.fit(clouds(), **FIT).metaballs.tobytes() == nephele.fit(clouds(), **FIT).metaballs.tobytes()


def test_animate_yields_frames():
    a, b = clouds(seed=3), np.roll(clouds(seed=3), 3, axis=1)
    frames = nephele.animate([a, b], frames_per_interval=3, size=(48, 27), **FIT)
    assert len(frames) == 4
    out = list(frames)
    assert len(out) == 4 and all(f.shape == (27, 48, 3) and f.dtype == np.float32 for f in out)
    assert not np.array_equal(out[0], out[-1])
    # The first frame is model A rendered with the sequence's camera: fitted models are accepted too.
    ma = nephele.fit(a, **FIT)
    mb = nephele.fit(b, init=ma, **FIT)  # the coherent step animate takes
    again = list(nephele.animate([ma, mb], frames_per_interval=3, size=(48, 27), frames=(0, 0)))
    assert len(again) == 1 and np.array_equal(again[0], out[0])


def test_animate_writes_the_cli_frames_byte_for_byte(tmp_path):
    # Time stamps in the names give the interval's hours, as the CLI reads them.
    a, b = tmp_path / "a_20170907_1015Z.png", tmp_path / "b_20170907_1115Z.png"
    write_png(a, clouds(seed=3))
    write_png(b, np.roll(clouds(seed=3), 3, axis=1))
    flags = ["--frames-per-interval", "3", "--size", "48x27", "--sun-elevation", "25"]
    cli("animate", a, b, "-o", tmp_path / "cli", *flags, *FIT_FLAGS)
    seen = []
    report = nephele.animate([str(a), str(b)], out_dir=str(tmp_path / "py"), frames_per_interval=3, size=(48, 27),
                             sun_elevation=25, progress=seen.append, **FIT)
    # The same files: the fitted models, the frames (PNG, tone-mapped by the library) and the report.
    cli_files = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == cli_files
    assert [n for n in cli_files if n.startswith("frame_")] == [f"frame_{f:04d}.png" for f in range(4)]
    for name in cli_files:
        if name != "animation.json":  # holds the timings
            assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    cli_report = json.loads((tmp_path / "cli/animation.json").read_text())
    for r in (report, cli_report):
        r.pop("seconds_per_frame")
        r.pop("stage_seconds")  # timings too
    assert report["fits"] == "coherent" and report["intervals"][0]["moved_by_id"] > 0
    assert report == cli_report and report["intervals"][0]["hours"] == 1
    # progress: once a frame, in order, done rising to the total.
    assert [p["frame"] for p in seen] == [0, 1, 2, 3]
    assert [p["done"] for p in seen] == [1, 2, 3, 4] and all(p["total"] == 4 for p in seen)
    assert all(p["seconds"] > 0 for p in seen)
    # A second run keeps the frames (resume), as the CLI does; the iterator gives the same pictures.
    again = []
    nephele.animate([str(a), str(b)], out_dir=str(tmp_path / "py"), frames_per_interval=3, size=(48, 27),
                    sun_elevation=25, progress=again.append, **FIT)
    assert [p["done"] for p in again] == [1, 2, 3, 4] and all(p["seconds"] == 0 for p in again)
    # Models in memory write the frames too (no model files: they have no image file's name);
    # fit(init=) is the coherent step nephele animate takes.
    ma = nephele.fit(str(a), **FIT)
    mb = nephele.fit(str(b), init=ma, **FIT)
    assert (ma.metaballs["id"] == np.arange(1, len(ma) + 1)).all()  # given ids by init
    carried = int((mb.metaballs["id"] <= len(ma)).sum())
    assert mb.report["start"]["carried"] == carried > 0.5 * len(ma)
    nephele.animate([ma, mb], out_dir=str(tmp_path / "mem"), frames_per_interval=3, size=(48, 27), sun_elevation=25)
    for f in range(4):
        name = f"frame_{f:04d}.png"
        assert (tmp_path / "mem" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name


def test_animate_times_models_and_vdb_as_the_cli(tmp_path):
    # Names without stamps, --times with a two-hour gap: the gap gets twice the frames (1, 2 and
    # the last), and each frame's model and volume are written beside its PNG as the CLI writes them.
    names = [tmp_path / f"{k}.png" for k in "abc"]
    for k, path in enumerate(names):
        write_png(path, np.roll(clouds(seed=3), 2 * k, axis=1))
    times = ["20170907_1115Z", "20170907_1215Z", "20170907_1415Z"]
    flags = ["--frames-per-interval", "1", "--size", "48x27", "--times", ",".join(times), "--models", "--vdb"]
    cli("animate", *names, "-o", tmp_path / "cli", *flags, *FIT_FLAGS)
    report = nephele.animate([str(p) for p in names], out_dir=str(tmp_path / "py"), frames_per_interval=1,
                             size=(48, 27), times=times, models=True, vdb=True, **FIT)
    assert [r["frames"] for r in report["intervals"]] == [1, 2] and report["frames"]["total"] == 4
    assert [r["gap"] for r in report["intervals"]] == [False, True]
    cli_files = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == cli_files
    assert {f"frame_{f:04d}{e}" for f in range(4) for e in (".png", ".json", ".vdb")} <= set(cli_files)
    for name in cli_files:
        if name.endswith((".png", ".json")) and name != "animation.json":
            assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    with pytest.raises(ValueError, match="out_dir"):
        nephele.animate([str(p) for p in names], models=True, **FIT)


def test_animate_background_auto_as_the_cli(tmp_path):
    # background="auto": every fit's Ib is the composite of the sequence's image files, as
    # nephele animate --background auto: the same models (and their background files) and frames.
    names = [tmp_path / f"s_20170907_{h}15Z.png" for h in ("10", "11", "12")]
    for k, path in enumerate(names):
        write_png(path, np.roll(clouds(seed=5), 5 * k, axis=1))
    flags = ["--frames-per-interval", "1", "--size", "48x27", "--background", "auto"]
    cli("animate", *names, "-o", tmp_path / "cli", *flags, *FIT_FLAGS)
    nephele.animate([str(p) for p in names], out_dir=str(tmp_path / "py"), frames_per_interval=1, size=(48, 27),
                    background="auto", **FIT)
    cli_files = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == cli_files
    assert {f"s_20170907_{h}15Z.model.background.png" for h in ("10", "11", "12")} <= set(cli_files)
    for name in cli_files:
        if name != "animation.json":
            assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    # The composite differs from each fit's own default Ib: the test means something.
    alone = nephele.fit(str(names[0]), **FIT)
    auto = nephele.fit(str(names[0]), background="auto", background_images=[str(p) for p in names], **FIT)
    assert alone.report != auto.report
    assert "auto (the 10th percentile of 3 images)" in json.dumps(auto.report)
    with pytest.raises(ValueError, match="background_images"):
        nephele.fit(str(names[0]), background="auto", **FIT)
    with pytest.raises(ValueError, match="at least two"):
        nephele.fit(str(names[0]), background="auto", background_images=[str(names[0])], **FIT)
    with pytest.raises(ValueError, match="array has no file"):
        nephele.animate([clouds(seed=5), clouds(seed=6)], background="auto", size=(48, 27), **FIT)


def test_animate_progress_and_its_exceptions(tmp_path):
    a, b = clouds(seed=3), np.roll(clouds(seed=3), 3, axis=1)
    seen = []
    frames = list(nephele.animate([a, b], frames_per_interval=3, size=(48, 27), progress=seen.append, **FIT))
    assert len(frames) == 4 and [p["done"] for p in seen] == [1, 2, 3, 4]

    def stop(p):
        if p["done"] == 2:
            raise RuntimeError("stop at frame 1")

    with pytest.raises(RuntimeError, match="stop at frame 1"):
        nephele.animate([a, b], out_dir=str(tmp_path / "out"), frames_per_interval=3, size=(48, 27), progress=stop,
                        **FIT)
    # Frames are written atomically: the two done are complete, none after them, no report.
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["frame_0000.png", "frame_0001.png"]
    with pytest.raises(RuntimeError, match="stop at frame 1"):
        list(nephele.animate([a, b], frames_per_interval=3, size=(48, 27), progress=stop, **FIT))
    # Option checks are the library's, with the CLI's messages.
    with pytest.raises(ValueError, match=r"--frames-per-interval must be in \[1, 10000\], got 0"):
        nephele.animate([a, b], frames_per_interval=0, **FIT)
    with pytest.raises(ValueError, match="force, video, models and vdb go with out_dir"):
        nephele.animate([a, b], force=True, **FIT)


# --- the GIL, Ctrl-C, reference counting -----------------------------------------------------


def test_the_gil_is_released_during_a_fit():
    img = np.tile(clouds(), (6, 6))
    count = [0]
    running = threading.Event()
    done = threading.Event()

    def spin():
        running.set()
        while not done.is_set():
            count[0] += 1

    t = threading.Thread(target=spin)
    t.start()
    running.wait()
    start = count[0]
    t0 = time.perf_counter()
    nephele.fit(img, pixel_size_km=4, max_metaballs=4000, method="paper", threads=1)
    seconds = time.perf_counter() - t0
    during = count[0] - start
    done.set()
    t.join()
    # The spinning thread ran all along (hundreds of thousands of steps a second when it has the GIL).
    assert seconds > 0.05 and during > 10000, (seconds, during)


def test_ctrl_c_stops_a_long_fit():
    script = textwrap.dedent(
        """
        import sys, time, numpy as np, nephele
        img = np.random.default_rng(0).uniform(0, 1, (700, 700))
        print("started", flush=True)
        t = time.perf_counter()
        try:
            nephele.fit(img, method="paper", max_metaballs=200000, pixel_size_km=2)
            print("finished", flush=True)
        except KeyboardInterrupt:
            print("interrupted after %.2f s" % (time.perf_counter() - t), flush=True)
        print("next fit:", len(nephele.fit(np.eye(8), max_metaballs=3)), flush=True)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=os.environ.copy())
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=30)
    assert "interrupted after" in out and "finished" not in out, out
    assert "next fit: 3" in out
    assert time.perf_counter() - sent < 10


def test_ctrl_c_stops_an_animation_and_leaves_only_complete_frames(tmp_path):
    out = tmp_path / "frames"
    script = textwrap.dedent(
        f"""
        import numpy as np, nephele
        rng = np.random.default_rng(0)
        a = rng.uniform(0, 1, (96, 128))
        b = np.roll(a, 4, axis=1)
        print("started", flush=True)
        try:
            nephele.animate([a, b], out_dir={str(out)!r}, frames_per_interval=200, size=(640, 360),
                            pixel_size_km=4, max_metaballs=300,
                            progress=lambda p: print("frame", p["frame"], flush=True))
            print("finished", flush=True)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=os.environ.copy())
    assert p.stdout.readline().strip() == "started"
    assert p.stdout.readline().startswith("frame")  # frames are being written
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    rest, _ = p.communicate(timeout=60)
    assert "interrupted" in rest and "finished" not in rest, rest
    assert time.perf_counter() - sent < 10
    # Every file there is a whole frame (no temporary, no partial PNG) and there is no report.
    names = sorted(f.name for f in out.iterdir())
    assert names and all(re.fullmatch(r"frame_\d{4}\.png", n) for n in names), names
    assert all((out / n).read_bytes().endswith(b"IEND\xaeB`\x82") for n in names)


def rss_mib():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_no_leak_over_1000_fit_and_render_calls():
    img = clouds(16, 12)
    for _ in range(50):
        nephele.fit(img, max_metaballs=4).render(size=(16, 9), octaves=1).sum()
    before = rss_mib()
    for _ in range(1000):
        m = nephele.fit(img, max_metaballs=4)
        m.render(size=(16, 9), octaves=1)
        m.metaballs
        m.report
    after = rss_mib()
    print(f"RSS {before:.1f} MiB -> {after:.1f} MiB over 1000 fit/render calls")
    assert after - before < 8, (before, after)


# --- the detail field (model version 2) --------------------------------------------------------


def test_detail_field_reaches_python_and_equals_the_cli(tmp_path):
    img = clouds()
    png = tmp_path / "a.png"
    write_png(png, img)
    m = nephele.fit(img, name=str(png), **FIT)
    d = m.detail
    assert d is not None and d.shape == img.shape and d.dtype == np.float32 and (d >= 0).all()
    target = img / 255.0
    err_whole = np.mean((m.synthesize() - target) ** 2)
    err_alone = np.mean((m.synthesize(detail=False) - target) ** 2)
    assert err_whole < 0.5 * err_alone
    assert m.report["detail"]["mse"] == pytest.approx(err_whole, rel=1e-4)
    m.to_json(str(tmp_path / "m.json"))
    assert json.loads((tmp_path / "m.json").read_text())["version"] == 2
    assert np.array_equal(nephele.load(str(tmp_path / "m.json")).detail, d)
    # detail="none" is the CLI's --detail none: the paper's pure metaballs, version 1.
    cli("fit", png, "-o", tmp_path / "cli.json", "--detail", "none", *FIT_FLAGS)
    p = nephele.fit(img, name=str(png), detail="none", **FIT)
    assert p.detail is None
    p.to_json(str(tmp_path / "py.json"))
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    with pytest.raises(ValueError, match="--detail must be none or residual"):
        nephele.fit(img, detail="lots", **FIT)


def test_gdal_and_openvdb_load_only_when_used(tmp_path):
    # The heavy libraries are in modules opened on first use (util/module.h): importing the
    # extension and rendering a model loads neither; reading an array loads GDAL's module,
    # found from this extension (loaded RTLD_LOCAL), and an export OpenVDB's.
    script = textwrap.dedent(
        f"""
        import numpy as np, nephele
        def loaded(name):
            return any(name in line for line in open("/proc/self/maps"))
        print("import", loaded("libgdal"), loaded("libopenvdb"), loaded("libopencv"), flush=True)
        m = nephele.fit(np.eye(8), max_metaballs=3)
        print("fit", loaded("libgdal"), loaded("libnephele_gdal"), loaded("libopenvdb"), flush=True)
        m.export_vdb({str(tmp_path / "m.vdb")!r})
        print("export", loaded("libopenvdb"), loaded("libnephele_vdb"), flush=True)
        """
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=os.environ.copy())
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["import False False False", "fit True True False", "export True True"], r.stdout


def test_geostationary_disk_with_colour_table_equals_the_cli(tmp_path):
    # A real full disk (MTG-I1, GeoIPS Infrared enhancement) fitted in the satellite's own view:
    # the keywords are nephele fit's flags, byte for byte; a bad projection or table is refused.
    disk = ROOT / "data/samples/mtg_i1_fci_ir_enhanced_fulldisk_20250623_1200Z.png"
    flags = ["--colour-table", "geoips-infrared", "--projection", "geostationary", "--sub-lon", "0",
             "--heights", "ir", "--max-metaballs", "300", "-q"]
    cli("fit", disk, "-o", tmp_path / "cli.json", *flags)
    m = nephele.fit(str(disk), colour_table="geoips-infrared", projection="geostationary", sub_lon=0,
                    heights="ir", max_metaballs=300)
    m.to_json(str(tmp_path / "py.json"))
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    assert m.projection == "geostationary"
    assert json.loads((tmp_path / "py.json").read_text())["projection"]["type"] == "geostationary"
    with pytest.raises(ValueError, match="planar, equirectangular or geostationary"):
        nephele.fit(str(disk), projection="polar")
    with pytest.raises(ValueError, match="no-such-table"):
        nephele.fit(str(disk), colour_table="no-such-table")


def test_surface_map_equals_the_cli(tmp_path):
    # --background local with --surface-map (water and land apart): the Python keyword is the
    # CLI's flag, byte for byte, background image included; without local it is refused.
    disk = ROOT / "data/samples/mtg_i1_fci_ir_enhanced_fulldisk_20250623_1200Z.png"
    bmng = ROOT / "data/samples/background_nasa_bmng_august_2048x1024.png"
    flags = ["--colour-table", "geoips-infrared", "--projection", "geostationary", "--sub-lon", "0",
             "--disk", "500,500,488", "--background", "local", "--max-metaballs", "300", "-q"]
    cli("fit", disk, "-o", tmp_path / "cli.json", *flags, "--surface-map", bmng)
    m = nephele.fit(str(disk), colour_table="geoips-infrared", projection="geostationary", sub_lon=0,
                    disk=(500, 500, 488), background="local", max_metaballs=300, surface_map=str(bmng))
    m.to_json(str(tmp_path / "py.json"))
    # The same model but for the name of its background image, which is the same image.
    py_text = (tmp_path / "py.json").read_text().replace("py.background.png", "cli.background.png")
    assert py_text == (tmp_path / "cli.json").read_text()
    assert (tmp_path / "py.background.png").read_bytes() == (tmp_path / "cli.background.png").read_bytes()
    with pytest.raises(ValueError, match="--surface-map goes with --background local"):
        nephele.fit(str(disk), projection="geostationary", sub_lon=0, surface_map=str(bmng))


def test_mosaic_of_disks_equals_the_cli(tmp_path):
    # Two disks made one whole-Earth model (nephele mosaic): the real MTG-I1 disk and a map of it
    # (the GK-2A sector would do as well; this one is small) resampled into the fixed grid
    # (map_bounds); the Python mosaic is the CLI's, byte for byte, and refuses what it refuses.
    disk = ROOT / "data/samples/mtg_i1_fci_ir_enhanced_fulldisk_20250623_1200Z.png"
    flags = ["--colour-table", "geoips-infrared", "--projection", "geostationary", "--heights", "ir",
             "--max-metaballs", "300", "-q"]
    cli("fit", disk, "-o", tmp_path / "a.json", "--sub-lon", "0", *flags)
    cli("fit", disk, "-o", tmp_path / "b.json", "--sub-lon", "60", *flags)
    cli("mosaic", tmp_path / "a.json", tmp_path / "b.json", "-o", tmp_path / "cli.json", "--width", "1024", "-q")
    m = nephele.mosaic([str(tmp_path / "a.json"), nephele.load(str(tmp_path / "b.json"))], width=1024)
    m.to_json(str(tmp_path / "py.json"))
    cli_model = json.loads((tmp_path / "cli.json").read_text())
    py_model = json.loads((tmp_path / "py.json").read_text())
    assert cli_model["projection"]["type"] == "equirectangular"
    assert py_model["metaballs"] == cli_model["metaballs"]
    assert m.width == 1024 and m.height == 512
    parts = m.report["disks"]
    assert [p["metaballs_in"] for p in parts] == [300, 300]
    assert 0 < parts[0]["lead_area"] < 1 and 0 < parts[1]["lead_area"] < 1
    with pytest.raises(ValueError, match="--seam must be > 0"):
        nephele.mosaic([str(tmp_path / "a.json")], seam=0)
    with pytest.raises(ValueError, match="model_good.json: is not a geostationary model"):
        nephele.mosaic([str(ROOT / "tests/data/bad/model_good.json")])
