#!/usr/bin/python3
"""The user's wait: CLI wall times of the issue-20 cases, medians of N runs (default 5).

Usage: /usr/bin/python3 bench/wall.py [--nephele build/apps/nephele/nephele] [--runs 5]
                                      [--work /tmp/nephele-wall] [--json out.json]

Cases (each a whole `nephele` process, start-up, reading, writing included):
- render: an oblique view (sun 20 deg elevation, 110 deg azimuth) of a 6000-metaball model of an
  Irma frame (../shared's 0615Z frame when present, else the bundled 1015Z one), at 16x9,
  640x360 and 1280x720;
- globe: a 1024x1024 globe of the demo's Earth model (the bundled global cloud map fitted on the
  sphere with 8000 metaballs) over the Blue Marble ground, noon over 10 N 40 W;
- animation: 17 frames at 640x360 between two fitted Irma models (seconds per frame from the
  difference of a 17-frame and a 1-frame run over 16: the frames after the first).
The models are fitted once into --work (not timed). Prints a table and writes --json.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(cmd, quiet=True):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL if quiet else None)
    return time.perf_counter() - t0


def median_of(cmd, runs):
    times = [run(cmd) for _ in range(runs)]
    return statistics.median(times), times


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nephele", default=os.path.join(ROOT, "build/apps/nephele/nephele"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--work", default="/tmp/nephele-wall")
    ap.add_argument("--json", default="")
    ap.add_argument("--only", default="", help="comma-separated case names to run (default: all)")
    a = ap.parse_args()
    n = a.nephele
    os.makedirs(a.work, exist_ok=True)
    w = lambda name: os.path.join(a.work, name)
    shared = os.path.join(ROOT, "../shared/data/real/seq_irma_ir_20170907")
    frames = [os.path.join(shared, f"irma_goes13_ir_20170907_{t}.png") for t in ("0615Z", "0645Z")]
    if not all(os.path.exists(f) for f in frames):
        frames = [os.path.join(ROOT, f"data/samples/irma_goes13_ir_20170907_{t}.png") for t in ("1015Z", "1115Z")]
    fit = [n, "fit", "--pixel-size", "8", "--max-metaballs", "6000", "--tolerance", "1e-9", "-q"]
    if not os.path.exists(w("irma_a.json")):
        subprocess.run(fit + [frames[0], "-o", w("irma_a.json")], check=True)
        subprocess.run(fit + [frames[1], "-o", w("irma_b.json")], check=True)
    earth = w("earth.json")
    if not os.path.exists(earth):
        subprocess.run([n, "fit", os.path.join(ROOT, "data/samples/global_clouds_xplanetclouds_2048x1024.png"),
                        "--projection", "equirectangular", "--max-metaballs", "8000", "-q", "-o", earth], check=True)
    sun = ["--sun-elevation", "20", "--sun-azimuth", "110", "-q"]
    cases = {}
    for size in ("16x9", "640x360", "1280x720"):
        cases[f"render {size}"] = [n, "render", w("irma_a.json"), "--size", size, "-o", w(f"r_{size}.png")] + sun
    cases["globe 1024x1024"] = [n, "render", earth, "--view", "globe", "--size", "1024x1024", "--eye-latlon",
                                "10,-40", "--sun-latlon", "10,-40", "--ground",
                                os.path.join(ROOT, "data/samples/background_nasa_bmng_august_2048x1024.png"), "-q",
                                "-o", w("globe.png")]
    anim = [n, "animate", w("irma_a.json"), w("irma_b.json"), "--size", "640x360", "--force", "-q",
            "--sun-elevation", "20", "--sun-azimuth", "110"]
    only = set(filter(None, a.only.split(",")))
    results = {}
    for name, cmd in cases.items():
        if only and name not in only:
            continue
        med, times = median_of(cmd, a.runs)
        results[name] = {"median_s": med, "runs_s": times}
        print(f"{name:24s} {med:7.3f} s   runs {' '.join(f'{t:.3f}' for t in times)}", flush=True)
    if not only or "animation" in only:
        # 16 frames per interval gives frames 0..16: 17 frames; one frame alone is the fixed part.
        many = anim + ["--frames-per-interval", "16", "-o", w("anim17")]
        one = anim + ["--frames-per-interval", "16", "--frames", "0:0", "-o", w("anim1")]
        per = []
        for _ in range(a.runs):
            t17, t1 = run(many), run(one)
            per.append((t17 - t1) / 16)
        med = statistics.median(per)
        with open(w("anim17/animation.json")) as f:
            stages = json.load(f).get("stage_seconds", {})
        results["animation 640x360 per frame after the first"] = {"median_s": med, "runs_s": per,
                                                                   "stage_seconds_17_frames": stages}
        print(f"{'animation per frame':24s} {med:7.3f} s   runs {' '.join(f'{t:.3f}' for t in per)}", flush=True)
    out = {"machine": os.uname().nodename, "cpus": os.cpu_count(), "runs": a.runs, "nephele": n, "results": results}
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
