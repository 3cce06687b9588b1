#!/usr/bin/python3
"""nephele against its peers on one exported model: wall times, medians, ratios (issue 20).

    /usr/bin/python3 bench/peers.py [--nephele BUILD/apps/nephele/nephele] [--model M.json]
        [--size 640x360] [--reps 5] [--voxel-size 2] [--samples 64] [--out bench-peers]
        [--no-cycles] [--no-vdb-render]

Runs, each --reps times, at the same size and from the same camera, and times each whole
command (the user's wait, start-up and file reading included):
  nephele        `nephele render M.json --view oblique --size WxH`: the default render (multiple
                 scattering by columns with lit faces and the exact-slab table, sky light,
                 ground, air's tint);
  nephele single the same with --octaves 1 --ambient 0 --no-atmosphere --ground none: single
                 scattering of white sunlight over a black ground, the physics of the two peers;
  vdb_render     OpenVDB's renderer (libopenvdb-tools) on `nephele export --voxel-size KM` (it
                 takes only cubic voxels), camera and sun from nephele's --scene file;
  cycles         Blender Cycles (when `blender` is installed) on the default export through
                 scripts/blender_render_vdb.py --scene (nephele's camera, sun and optics),
                 --samples 64 --bounces 0 (single scattering), on the CPU.
The renders alternate (one of each per round, --reps rounds), so that a changing load on a busy
machine falls on all of them alike. It writes OUT/peers.json (every time, medians, ratios, commands, machine) and prints a table.
Without --model it fits the 6000-metaball model of issue 20 (the Irma frame of 06:15Z):
  nephele fit .../seq_irma_ir_20170907/irma_goes13_ir_20170907_0615Z.png --pixel-size 8
      --max-metaballs 6000 --tolerance 1e-9 -o OUT/M.json

What differs between the three renders (the timings compare the work, not identical pictures):
- vdb_render has no phase function: its light colour stands for E_sun times an isotropic phase
  function, (pi / 4 pi) x the sun's colour = 0.25 x colour; nephele and Cycles use
  Henyey-Greenstein g = 0.8. It marches its own step (-step 1 voxel, -shadowstep 3 voxels, its
  defaults) through the cubic KM-km voxels, where nephele and Cycles step through the default
  flat voxels (8.8 x 8.8 x 0.3 km for this model); -scatter is the voxel size in km because
  vdb_render multiplies the value by its step in voxels; -gain 0 keeps shadows exact; its
  -cutoff (0.005) ends rays at transmittance ~4%. The camera is the same (eye, look-at point,
  up = z, horizontal field of view via -aperture/-focal); pixels are sampled at their centres.
- Cycles samples 64 paths a pixel (nephele one ray at the pixel centre, no noise).
- Neither peer draws a ground, the sky light or the air's tint: compare them with "nephele single".
"""
import argparse
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
IRMA = "seq_irma_ir_20170907/irma_goes13_ir_20170907_0615Z.png"


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--nephele", default=os.path.join(ROOT, "build/apps/nephele/nephele"))
    p.add_argument("--model", help="model file (default: fit issue 20's Irma model into OUT)")
    p.add_argument("--data", default=os.environ.get("NEPHELE_SHARED_DATA", os.path.join(ROOT, "../shared/data/real")),
                   help="the shared real data (for the default model)")
    p.add_argument("--size", default="640x360")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--voxel-size", type=float, default=2.0, help="vdb_render's cubic voxels, km")
    p.add_argument("--samples", type=int, default=64, help="Cycles samples per pixel")
    p.add_argument("--out", default="bench-peers")
    p.add_argument("--no-cycles", action="store_true")
    p.add_argument("--no-vdb-render", action="store_true")
    return p.parse_args()


def run(cmd, cwd=None):
    """Runs cmd, returns its wall time in seconds; exits with its output if it fails."""
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"peers: {' '.join(cmd)} failed (exit {r.returncode}):\n{r.stdout[-3000:]}")
    return t


def timed_rounds(jobs, reps):
    """Runs every job once per round, reps rounds, so that each sees the same changing load;
    jobs: name -> (command, cwd, output to delete before each run)."""
    runs = {name: {"command": cmd, "seconds": []} for name, (cmd, _, _) in jobs.items()}
    for i in range(reps):
        for name, (cmd, cwd, output) in jobs.items():
            if output and os.path.exists(output):
                os.remove(output)
            runs[name]["seconds"].append(run(cmd, cwd))
            print(f"  round {i + 1}/{reps}: {name} {runs[name]['seconds'][-1]:.2f} s", flush=True)
    for r in runs.values():
        r["median_s"] = statistics.median(r["seconds"])
    return runs


def vdb_render_flags(scene, voxel_km):
    """vdb_render's camera and light from nephele's --scene file (nephele's y runs south, the
    export's north: y is negated)."""
    cam, sun = scene["camera"], scene["sun"]
    flip = lambda v: (v[0], -v[1], v[2])
    eye, fwd = flip(cam["eye"]), flip(cam["forward"])
    look = tuple(e + 1000.0 * f for e, f in zip(eye, fwd))
    # vdb_render's frame width is the aperture (mm) at the focal length: tan(fov_x / 2) = a / 2f.
    aperture = 41.2136
    tan_x = cam["tan_half_fov_y"] * cam["width"] / cam["height"]
    focal = aperture / (2.0 * tan_x)
    light = flip(sun["direction"])
    colour = [0.25 * sun["irradiance"] / math.pi * c for c in sun["colour"]]
    fmt = lambda v: ",".join(f"{x:.6g}" for x in v)
    return ["-res", f"{cam['width']}x{cam['height']}", "-camera", "perspective", "-translate", fmt(eye), "-lookat",
            fmt(look), "-up", "0,0,1", "-aperture", f"{aperture}", "-focal", f"{focal:.6g}", "-absorb", "0,0,0",
            "-scatter", fmt([voxel_km] * 3), "-gain", "0", "-light", fmt(list(light) + colour), "-cpus", "0"]


def machine():
    cpu = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "load_1min_at_start": os.getloadavg()[0],
            "system": platform.platform()}


def main():
    a = parse_args()
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    neph = os.path.abspath(a.nephele)
    if not os.access(neph, os.X_OK):
        sys.exit(f"peers: {neph}: no nephele binary (build first, or give --nephele)")
    result = {"format": "nephele.peers", "size": a.size, "reps": a.reps, "machine": machine(), "runs": {}}

    # The model and its two exports.
    model = os.path.abspath(a.model) if a.model else os.path.join(out, "M.json")
    if not a.model:
        image = os.path.join(a.data, IRMA)
        if not os.path.exists(image):
            sys.exit(f"peers: {image}: not found (give --data or --model)")
        if os.path.exists(model):
            os.remove(model)
        print(f"fitting {image} ...", flush=True)
        run([neph, "fit", image, "--pixel-size", "8", "--max-metaballs", "6000", "--tolerance", "1e-9", "-o", model,
             "-q"])
    result["model"] = model
    flat_vdb, cubic_vdb = os.path.join(out, "flat.vdb"), os.path.join(out, "cubic.vdb")
    for f in (flat_vdb, cubic_vdb):
        if os.path.exists(f):
            os.remove(f)
    result["export_s"] = {"default": run([neph, "export", model, "-o", flat_vdb, "-q"]),
                          f"voxel_size_{a.voxel_size:g}": run(
                              [neph, "export", model, "-o", cubic_vdb, "--voxel-size", f"{a.voxel_size:g}", "-q"])}

    view = ["--view", "oblique", "--size", a.size]
    single = ["--octaves", "1", "--ambient", "0", "--no-atmosphere", "--ground", "none"]
    scene_path = os.path.join(out, "scene.json")
    if os.path.exists(scene_path):
        os.remove(scene_path)
    run([neph, "render", model, "-o", os.path.join(out, "nephele_single.exr"), *view, *single, "--scene", scene_path,
         "-q"])
    scene = json.load(open(scene_path))

    jobs = {}
    png, png1 = os.path.join(out, "nephele.png"), os.path.join(out, "nephele_single.png")
    jobs["nephele"] = ([neph, "render", model, "-o", png, *view, "-q"], None, png)
    jobs["nephele_single"] = ([neph, "render", model, "-o", png1, *view, *single, "-q"], None, png1)
    vdb_render = shutil.which("vdb_render")
    if vdb_render and not a.no_vdb_render:
        # vdb_render takes the file type from the first dot of the whole path: run in OUT.
        cmd = [vdb_render, os.path.basename(cubic_vdb), "vdb_render.ppm", *vdb_render_flags(scene, a.voxel_size)]
        jobs["vdb_render"] = (cmd, out, None)
    else:
        print("vdb_render: skipped (not installed: apt-get install libopenvdb-tools)" if not vdb_render else
              "vdb_render: skipped (--no-vdb-render)")
    blender = shutil.which("blender")
    if blender and not a.no_cycles:
        exr = os.path.join(out, "cycles.exr")
        cmd = [blender, "-b", "--factory-startup", "--python", os.path.join(ROOT, "scripts/blender_render_vdb.py"), "--",
               flat_vdb, exr, "--scene", scene_path, "--samples", str(a.samples), "--bounces", "0"]
        jobs["cycles"] = (cmd, None, exr)
    else:
        print("cycles: skipped (blender not installed)" if not blender else "cycles: skipped (--no-cycles)")
    runs = result["runs"] = timed_rounds(jobs, a.reps)
    if "cycles" in runs:
        runs["cycles"]["samples"] = a.samples

    # Ratios: the peer's median over nephele's.
    ratios = {}
    for peer in ("cycles", "vdb_render"):
        for mine in ("nephele", "nephele_single"):
            if peer in runs:
                ratios[f"{peer}/{mine}"] = runs[peer]["median_s"] / runs[mine]["median_s"]
    result["ratios"] = ratios
    # The same within each round (the load of one round falls on both), and their median.
    result["ratios_median_of_rounds"] = {
        k: statistics.median(p / m for p, m in zip(runs[k.split("/")[0]]["seconds"], runs[k.split("/")[1]]["seconds"]))
        for k in ratios}
    with open(os.path.join(out, "peers.json"), "w") as f:
        json.dump(result, f, indent=1)

    m = result["machine"]
    print(f"\n{a.size} oblique, medians of {a.reps}, {m['cores']} cores ({m['cpu']}), load {m['load_1min_at_start']:.1f}"
          " at start")
    print("| renderer | median s | min s | max s | nephele is faster by |")
    print("|---|---|---|---|---|")
    for name, r in runs.items():
        t = r["seconds"]
        vs = ""
        if name in ("cycles", "vdb_render"):
            vs = f"{ratios[name + '/nephele']:.1f}x (single: {ratios[name + '/nephele_single']:.1f}x)"
        print(f"| {name} | {r['median_s']:.2f} | {min(t):.2f} | {max(t):.2f} | {vs} |")
    rounds = result["ratios_median_of_rounds"]
    if rounds:
        print("ratios within a round (median): " + ", ".join(f"{k} {v:.1f}x" for k, v in rounds.items()))
    print(f"exports: {', '.join(f'{k} {v:.2f} s' for k, v in result['export_s'].items())}")
    print(f"wrote {os.path.join(out, 'peers.json')} and the pictures beside it")


if __name__ == "__main__":
    main()
