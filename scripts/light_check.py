#!/usr/bin/env python3
"""nephele's light against a path tracer (docs/light-check.md).

    python3 scripts/light_check.py [--nephele build/apps/nephele] [--out light-check] [--samples-scale S]
        [--cases NAME,...] [--reference-out tests/data/light [--merge]] [--models-from DIR] [--skip-cycles]

Real crops are fitted (800 metaballs), exported to OpenVDB (extinction in 1/km, the renderer's
lattice) and rendered by nephele (linear EXR, no ground, no sky light, no air:
`--ground none --ambient 0 --no-atmosphere`) and by Blender Cycles through scripts/blender_render_vdb.py with
the scene nephele writes (`--scene`): single scattering (nephele `--octaves 1`, Cycles with 0
volume bounces) and multiple scattering (nephele's default, Cycles path tracing with 128 volume
bounces), sun elevations 10, 30, 60 and 90 degrees, from above (the satellite view) and oblique.
The comparison is on 4x4 blocks of pixels that are all cloud (the reference's radiance
> 0.01 in every pixel of the block): mean of the blocks' ratios nephele / Cycles, and relative
RMS sqrt(mean(((nephele - Cycles) / Cycles)^2)); the Cycles reference is rendered twice with
different seeds and the RMS of their blocks' relative difference / 2 is reported as its Monte
Carlo noise. Writes OUT/table.md, OUT/results.json and, with --reference-out, the models and the
Cycles block averages for the ctest `light_reference` (tests/nephele/render/light_reference_test.cpp);
--merge replaces only this run's cases there (each case records its own samples_scale), and
--models-from DIR renders the models DIR holds (DIR/CROP_model.json, such as tests/data/light)
instead of fitting the crops again, so that merged cases share the stored cases' models.
Needs numpy, gdal_translate (gdal-bin) and blender (3.4, Cycles).
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.environ.get("NEPHELE_SHARED_DATA", os.path.join(os.path.dirname(ROOT), "shared", "data", "real"))
BLOCK = 4
CLOUD = 0.01  # radiance (a white Lambertian under an overhead sun is 1) above which a pixel is cloud
ELEVATIONS = [10, 30, 60, 90]

# name: (image, crop x, y, size, fit flags, extinction as a multiple of the default, sun elevations
# from above, sun elevations oblique). The default extinction gives the densest column an optical
# depth of 8 (thin to moderate cloud); "teddy_thick" is the same model at 4x (up to 32).
IRMA = "data/samples/irma_goes13_ir_20170907_1215Z.png"
TEDDY = os.path.join(SHARED, "teddy_goes16_abi_visible_20200918_1950Z.png")
CROPS = {
    "irma": (IRMA, 335, 217, 160, ["--pixel-size", "8"], 1, ELEVATIONS, [30]),
    "teddy": (TEDDY, 620, 620, 160, ["--pixel-size", "1"], 1, ELEVATIONS, []),
    "teddy_thick": (TEDDY, 620, 620, 160, ["--pixel-size", "1"], 4, [60], []),
}
# view: nephele render flags (the camera and the size), Cycles samples per pixel and seed
VIEWS = {
    "above": (["--view", "satellite", "--size", "32x32"], 128),
    "oblique": (["--view", "oblique", "--size", "48x32", "--elevation", "35"], 96),
}


def run(cmd, **kw):
    t = time.time()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)
    if r.returncode != 0:
        print(r.stdout)
        raise SystemExit(f"failed ({r.returncode}): {' '.join(cmd)}")
    return r.stdout, time.time() - t


def exr_to_npy(pairs):
    """Reads linear EXRs through Blender (numpy there) and saves their RGB as .npy."""
    if not pairs:
        return
    code = ("import bpy, numpy, json, sys\n"
            f"pairs = json.loads({json.dumps(json.dumps(pairs))})\n"
            "for exr, npy in pairs:\n"
            "    im = bpy.data.images.load(exr)\n"
            "    w, h = im.size\n"
            "    a = numpy.array(im.pixels[:], dtype=numpy.float32).reshape(h, w, 4)[::-1, :, :3]\n"
            "    numpy.save(npy, a)\n"
            "    bpy.data.images.remove(im)\n")
    run(["blender", "-b", "--factory-startup", "--python-expr", code])


def blocks(img):
    """Mean luminance-free (RGB mean) radiance over BLOCK x BLOCK blocks; also the blocks' minimum."""
    g = img.mean(axis=2)
    h, w = g.shape[0] // BLOCK * BLOCK, g.shape[1] // BLOCK * BLOCK
    g = g[:h, :w].reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK)
    return g.mean(axis=(1, 3)), g.min(axis=(1, 3))


def compare(neph, ref_mean, ref_min):
    m = ref_min > CLOUD
    if m.sum() == 0:
        return {"blocks": 0}
    ratio = neph[m] / ref_mean[m]
    return {"blocks": int(m.sum()), "mean_ratio": float(ratio.mean()),
            "rel_rms": float(np.sqrt(np.mean((ratio - 1) ** 2))),
            "p10": float(np.percentile(ratio, 10)), "p90": float(np.percentile(ratio, 90)),
            "overall": float(neph[m].sum() / ref_mean[m].sum())}


def prepare(name, out, nephele):
    image, x, y, size, fit_flags, factor = CROPS[name][:6]
    image = image if os.path.isabs(image) else os.path.join(ROOT, image)
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    model, vdb = os.path.join(d, "model.json"), os.path.join(d, "clouds.vdb")
    if not os.path.exists(model):
        crop = os.path.join(d, "crop.png")
        run(["gdal_translate", "-q", "-of", "PNG", "-srcwin", str(x), str(y), str(size), str(size), image, crop])
        flags = []
        if name == "irma":  # the frame's burnt-in coastlines and grid (palette indices 0-9)
            run([nephele, "mask", crop, "-o", os.path.join(d, "mask.png"), "--palette-indices", "0-9", "--quiet"])
            flags = ["--mask", os.path.join(d, "mask.png")]
        run([nephele, "fit", crop, "-o", model, "--max-metaballs", "800", "--quiet"] + fit_flags + flags)
    # The renderer's default extinction for the model, times the crop's factor.
    probe = os.path.join(d, "probe.json")
    run([nephele, "render", model, "--size", "4x4", "-o", os.path.join(d, "probe.exr"), "--scene", probe, "--quiet"])
    with open(probe) as f:
        extinction = "%.9g" % (json.load(f)["extinction_per_density"] * factor)
    if not os.path.exists(vdb):
        run([nephele, "export", model, "-o", vdb, "--extinction", extinction, "--quiet"])
    return d, model, vdb, extinction


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--nephele", default=os.path.join(ROOT, "build", "apps", "nephele", "nephele"))
    ap.add_argument("--out", default="light-check")
    ap.add_argument("--samples-scale", type=float, default=1.0,
                    help="Cycles samples (per pixel and seed, 2 seeds) times this")
    ap.add_argument("--cases", default="", help="comma-separated crop:view:elevation to run (default all)")
    ap.add_argument("--reference-out", default="", help="write the models and Cycles blocks for the ctest here")
    ap.add_argument("--skip-cycles", action="store_true", help="reuse the Cycles renders already in --out")
    ap.add_argument("--merge", action="store_true", help="with --reference-out: keep the stored cases not run here")
    ap.add_argument("--models-from", default="", help="render DIR/CROP_model.json instead of fitting the crops")
    ap.add_argument("--nephele-flags", default="", help="extra flags for nephele's multiple-scattering renders")
    args = ap.parse_args()
    nephele = os.path.abspath(args.nephele)
    out = os.path.abspath(args.out)
    script = os.path.join(ROOT, "scripts", "blender_render_vdb.py")
    wanted = set(args.cases.split(",")) if args.cases else None
    results, refs, to_convert, jobs = [], {}, [], []
    for crop in CROPS:
        d, model, vdb, extinction = None, None, None, None
        for view in VIEWS:
            for el in CROPS[crop][6] if view == "above" else CROPS[crop][7]:
                key = f"{crop}:{view}:{el}"
                if wanted and key not in wanted:
                    continue
                if d is None:
                    if args.models_from:
                        stored = os.path.join(os.path.abspath(args.models_from), f"{crop}_model.json")
                        os.makedirs(os.path.join(out, crop), exist_ok=True)
                        shutil.copyfile(stored, os.path.join(out, crop, "model.json"))
                    d, model, vdb, extinction = prepare(crop, out, nephele)
                stem = os.path.join(d, f"{view}_{el}")
                base = [nephele, "render", model] + VIEWS[view][0] + ["--extinction", extinction,
                    "--sun-elevation", str(el), "--sun-azimuth", "135", "--ambient", "0", "--no-atmosphere", "--ground", "none",
                    "--quiet"]
                run(base + ["--octaves", "1", "-o", stem + "_n1.exr", "--scene", stem + "_scene.json"])
                _, secs = run(base + args.nephele_flags.split() + ["-o", stem + "_nm.exr"])
                cycles = []
                for kind, bounces in (("c1", 0), ("cm", 128)):
                    for seed in (1, 2):
                        exr = f"{stem}_{kind}{seed}.exr"
                        if not (args.skip_cycles and os.path.exists(exr)):
                            samples = int(VIEWS[view][1] * args.samples_scale)
                            samples = samples if bounces else max(16, samples // 4)
                            _, t = run(["blender", "-b", "--factory-startup", "--python", script, "--", vdb, exr,
                                        "--scene", stem + "_scene.json", "--bounces", str(bounces), "--samples",
                                        str(samples), "--seed", str(seed)])
                            print(f"  cycles {key} {kind} seed {seed}: {t:.0f} s", flush=True)
                        cycles.append(exr)
                for exr in [stem + "_n1.exr", stem + "_nm.exr"] + cycles:
                    to_convert.append([exr, exr[:-4] + ".npy"])
                jobs.append((key, crop, view, el, stem, model, secs))
                refs[key] = {"model": f"{crop}_model.json", "view": view, "size": VIEWS[view][0][3],
                             "oblique_elevation": 35 if view == "oblique" else None,
                             "sun_elevation": el, "sun_azimuth": 135, "extinction": float(extinction),
                             "samples_scale": args.samples_scale}
    exr_to_npy(to_convert)
    for key, crop, view, el, stem, model, secs in jobs:
        load = lambda s: np.load(f"{stem}_{s}.npy")
        row = {"case": key, "crop": crop, "view": view, "sun_elevation": el}
        # Cloud blocks: every pixel's path-traced (multiple-scattering) radiance above CLOUD.
        _, cloud_min = blocks((load("cm1") + load("cm2")) / 2)
        for kind, n in (("single", "n1"), ("multiple", "nm")):
            c = "c1" if kind == "single" else "cm"
            r1, r2 = load(c + "1"), load(c + "2")
            ref_mean, _ = blocks((r1 + r2) / 2)
            ref_min = np.where(ref_mean > 0, cloud_min, 0)
            m1, _ = blocks(r1)
            m2, _ = blocks(r2)
            neph, _ = blocks(load(n))
            res = compare(neph, ref_mean, ref_min)
            mask = ref_min > CLOUD
            if mask.any():
                res["noise"] = float(np.sqrt(np.mean(((m1[mask] - m2[mask]) / ref_mean[mask]) ** 2)) / 2)
            row[kind] = res
            refs[key][kind] = {"width": int(ref_mean.shape[1]), "height": int(ref_mean.shape[0]),
                                             "mean": [round(float(v), 6) for v in ref_mean.ravel()],
                                             "min": [round(float(v), 6) for v in ref_min.ravel()]}
        row["nephele_seconds"] = secs
        results.append(row)
        s, m = row["single"], row["multiple"]
        if s.get("blocks"):
            print(f"{key:22s} blocks {s['blocks']:4d}  single {s['mean_ratio']:.3f} rms {s['rel_rms']:.3f} "
                  f"(noise {s['noise']:.3f})  multiple {m.get('mean_ratio', float('nan')):.3f} "
                  f"rms {m.get('rel_rms', float('nan')):.3f} (noise {m.get('noise', float('nan')):.3f})", flush=True)
    with open(os.path.join(out, "results.json"), "w") as f:
        json.dump(results, f, indent=1)
    lines = ["| crop | view | sun elevation | blocks | single: mean ratio | single: rel RMS | multiple: mean ratio "
             "| multiple: rel RMS | multiple: p10-p90 ratio | Cycles noise (multiple) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        s, m = r["single"], r["multiple"]
        if not s.get("blocks"):
            continue
        lines.append(f"| {r['crop']} | {r['view']} | {r['sun_elevation']}° | {s['blocks']} | {s['mean_ratio']:.3f} | "
                     f"{s['rel_rms'] * 100:.1f}% | {m['mean_ratio']:.3f} | {m['rel_rms'] * 100:.1f}% | "
                     f"{m['p10']:.2f}-{m['p90']:.2f} | {m['noise'] * 100:.1f}% |")
    with open(os.path.join(out, "table.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    if args.reference_out:
        ro = os.path.abspath(args.reference_out)
        os.makedirs(ro, exist_ok=True)
        for crop in {r["crop"] for r in results}:
            with open(os.path.join(out, crop, "model.json")) as f:
                model_text = f.read()
            with open(os.path.join(ro, f"{crop}_model.json"), "w") as f:
                f.write(model_text)
        path = os.path.join(ro, "cycles_blocks.json")
        cases = refs
        if args.merge and os.path.exists(path):
            with open(path) as f:
                stored = json.load(f)
            cases = stored["cases"]
            for key, case in cases.items():  # a case stored before cases recorded their own
                case.setdefault("samples_scale", stored.get("samples_scale", 1.0))
            cases.update(refs)
        with open(path, "w") as f:
            json.dump({"format": "nephele.light-reference", "block": BLOCK, "cloud": CLOUD,
                       "seeds": 2, "volume_bounces": 128, "views": VIEWS, "sun_azimuth": 135,
                       "command": "python3 scripts/light_check.py --reference-out tests/data/light "
                                  "(each case's samples_scale: its --samples-scale)",
                       "cases": cases}, f, indent=0)


if __name__ == "__main__":
    main()
