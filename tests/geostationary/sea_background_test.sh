#!/usr/bin/env bash
# The bundled MTG-I1 disk (2025-06-23 12:00Z) fitted with --background local, with and without
# --surface-map (the Blue Marble's water): in the eastern Mediterranean, clear sea 34-38 of 255
# beside the Sahara at the colour table's warm end (20), the windows of mostly land put the sea
# above its surface and the fit models it as wide thin cloud; with water and land apart it is
# not cloud. Measured on a box of clear sea (rows 185-200, columns 600-700 of the 1000 px disk,
# about 33-35 N, 20-30 E): the share of pixels where the model's synthesized image stands more
# than 5/255 above the model's background (docs/fitting.md, "Water and land"). Skipped (77)
# without numpy or ffmpeg.
# shellcheck source=mtg_disk_common.sh
source "$(dirname "$0")/mtg_disk_common.sh"
fit=("$nephele" fit "$disk" --colour-table geoips-infrared --projection geostationary --sub-lon 0 --heights ir
  --disk 500,500,488 --background local --max-metaballs 8000 -q)
"${fit[@]}" -o "$tmp/plain.json" --synth "$tmp/plain_synth.png"
"${fit[@]}" --surface-map "$root/data/samples/background_nasa_bmng_august_2048x1024.png" \
  -o "$tmp/sea.json" --synth "$tmp/sea_synth.png"
for f in plain plain_synth sea sea_synth; do
  png=$tmp/$f.png
  [ "$f" = plain ] || [ "$f" = sea ] && png=$tmp/$f.background.png
  ffmpeg -loglevel error -y -i "$png" -f rawvideo -pix_fmt gray16le "$tmp/$f.raw"
done
$python - "$tmp" <<'PY'
import sys
import numpy as np
tmp = sys.argv[1]
def read(name):
    return np.fromfile(f"{tmp}/{name}.raw", dtype="<u2").reshape(1000, 1000) / 65535.0
box = (slice(185, 200), slice(600, 700))
shares = {}
for run in ("plain", "sea"):
    excess = (read(run + "_synth") - read(run))[box]
    shares[run] = float((excess > 5 / 255).mean())
    print(f"{run}: model above its background by > 5/255 on {100 * shares[run]:.1f}% of the box, "
          f"mean {255 * excess.mean():.2f}/255")
ok = shares["sea"] < 0.05 and shares["plain"] > 0.25
print("PASS" if ok else "FAIL: the clear sea is cloud with --surface-map, or the box shows no defect without it")
sys.exit(0 if ok else 1)
PY
