#!/usr/bin/python3
"""Sweeps the cloud threshold and the constant background of `nephele fit` on the bundled Irma
frames (overlays masked, 6000 metaballs, refined) and prints the PSNR of the metaballs alone for
every pair next to the defaults' (issue 15, item 1: the defaults within 0.3 dB of the best pair).

    /usr/bin/python3 scripts/threshold_sweep.py [--nephele build/apps/nephele/nephele] [--frames 1215Z,...] [--json OUT]

Thresholds 0.02 .. 0.60 and constant backgrounds 0 .. 0.35, finer near the clear-sky floor.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLES = os.path.join(ROOT, "data", "samples")
THRESHOLDS = [0.02, 0.1, 0.2, 0.26, 0.28, 0.3, 0.32, 0.35, 0.4, 0.5, 0.6]
BACKGROUNDS = [0.0, 0.1, 0.2, 0.22, 0.24, 0.25, 0.26, 0.27, 0.28, 0.3, 0.35]


DETAIL_NONE = []  # ["--detail", "none"] where nephele has a detail field: the metaballs alone


def fit(nephele, image, mask, tmp, extra):
    report = os.path.join(tmp, "r.json")
    cmd = [nephele, "fit", image, "-o", os.path.join(tmp, "m.json"), "--mask", mask, "--pixel-size", "8",
           "--max-metaballs", "6000", "--report", report, "--quiet"] + DETAIL_NONE + extra
    subprocess.run(cmd, check=True)
    with open(report) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nephele", default=os.path.join(ROOT, "build", "apps", "nephele", "nephele"))
    ap.add_argument("--frames", default="1015Z,1115Z,1215Z,1315Z,1415Z")
    ap.add_argument("--json", help="write every result here")
    a = ap.parse_args()
    out = {}
    global DETAIL_NONE
    if "--detail" in subprocess.run([a.nephele, "fit", "--help"], capture_output=True, text=True).stdout:
        DETAIL_NONE = ["--detail", "none"]
    with tempfile.TemporaryDirectory() as tmp:
        for tag in a.frames.split(","):
            image = os.path.join(SAMPLES, f"irma_goes13_ir_20170907_{tag}.png")
            mask = os.path.join(tmp, "mask.png")
            subprocess.run([a.nephele, "mask", image, "-o", mask, "--palette-indices", "0-9", "--bottom-rows", "13",
                            "--quiet"], check=True)
            default = fit(a.nephele, image, mask, tmp, [])
            best = None
            rows = []
            for bg in BACKGROUNDS:
                for t in THRESHOLDS:
                    if t <= bg:
                        continue
                    r = fit(a.nephele, image, mask, tmp, ["--threshold", str(t), "--background-value", f"{bg:.6f}"])
                    rows.append({"threshold": t, "background": bg, "psnr_db": r["psnr_db"]})
                    if best is None or r["psnr_db"] > best["psnr_db"]:
                        best = rows[-1]
            d = {"threshold": default["threshold"], "background": default["background"].get("value"),
                 "psnr_db": default["psnr_db"]}
            out[tag] = {"default": d, "best": best, "sweep": rows}
            print(f"{tag}: default threshold {d['threshold']:.3f} background {d['background']:.3f} "
                  f"-> {d['psnr_db']:.2f} dB; best threshold {best['threshold']:.2f} background "
                  f"{best['background']:.3f} -> {best['psnr_db']:.2f} dB; "
                  f"gap {best['psnr_db'] - d['psnr_db']:.2f} dB", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    gaps = [v["best"]["psnr_db"] - v["default"]["psnr_db"] for v in out.values()]
    print(f"largest gap to the best pair: {max(gaps):.2f} dB; mean default PSNR "
          f"{np.mean([v['default']['psnr_db'] for v in out.values()]):.2f} dB")


if __name__ == "__main__":
    sys.exit(main())
