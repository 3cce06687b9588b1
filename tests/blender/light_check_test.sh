#!/usr/bin/env bash
# The light check live (docs/light-check.md): one case of scripts/light_check.py (the Irma crop
# from above, sun at 60 degrees) rendered by nephele and by Blender Cycles from nephele's export
# and scene file. Single scattering within 2% mean ratio (the goal); the default multiple
# scattering within the bounds the ctest LightReference holds it to from 30 to 90 degrees (mean
# ratio within 16%, relative RMS <= 18% plus twice this run's Monte Carlo noise: it uses half the
# samples of the stored references). Skipped (exit 77) without Blender, numpy or gdal_translate.
set -u
nephele=$1
root=$2
py=/usr/bin/python3
[ -x "$py" ] || py=python3
for tool in blender gdal_translate; do
  command -v "$tool" >/dev/null 2>&1 || { echo "SKIPPED: $tool is not installed"; exit 77; }
done
"$py" -c "import numpy" 2>/dev/null || { echo "SKIPPED: numpy is not installed (python3-numpy)"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$py" "$root/scripts/light_check.py" --nephele "$nephele" --out "$tmp" --cases irma:above:60 --samples-scale 0.5 || exit 1
"$py" - "$tmp/results.json" <<'PY'
import json, math, sys
row = json.load(open(sys.argv[1]))[0]
s, m = row["single"], row["multiple"]
print(f"single {s['mean_ratio']:.3f} (rms {s['rel_rms']:.3f}); multiple {m['mean_ratio']:.3f} "
      f"(rms {m['rel_rms']:.3f}, Cycles noise {m['noise']:.3f}); {s['blocks']} blocks")
ok = s["blocks"] > 10 and abs(s["mean_ratio"] - 1) <= 0.02
ok = ok and abs(m["mean_ratio"] - 1) <= 0.16 and m["rel_rms"] <= math.hypot(0.18, 2 * m["noise"])
print("PASS" if ok else "FAIL: nephele's light differs from Cycles'")
sys.exit(0 if ok else 1)
PY
