#!/usr/bin/env bash
# nephele view in a real browser (docs/viewer.md): fits the Irma frame as the demo does (and the
# global map for the globe), writes the viewers and `nephele render` references, then tests/viewer/viewer_test.cjs opens the
# page from disk in headless Chromium (SwiftShader's WebGL2) through playwright-core and compares.
# Usage: viewer_test.sh NEPHELE SAMPLES_DIR NODE_MODULES_DIR [views|load] (load: only the page's
# load time against the goal). Exit 77 (skipped) without Chromium, node or playwright-core.
# NEPHELE_VIEWER_TEST_KEEP=DIR keeps the screenshots and renders there.
set -euo pipefail
nephele=$1 samples=$2 modules=$3 mode=${4:-views}
here=$(cd "$(dirname "$0")" && pwd)
command -v node >/dev/null || { echo "viewer_test: no node: skipped"; exit 77; }
[ -x /usr/bin/chromium ] || { echo "viewer_test: no /usr/bin/chromium (scripts/install-deps.sh): skipped"; exit 77; }
[ -d "$modules/playwright-core" ] || { echo "viewer_test: no playwright-core in $modules (npm ci): skipped"; exit 77; }

work=${NEPHELE_VIEWER_TEST_KEEP:-}
if [ -z "$work" ]; then
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
mkdir -p "$work"
frame=$samples/irma_goes13_ir_20170907_1215Z.png
"$nephele" mask "$frame" -o "$work/mask.png" --palette-indices 0-9 --bottom-rows 13 --quiet
"$nephele" fit "$frame" -o "$work/irma.json" --mask "$work/mask.png" --pixel-size 8 --max-metaballs 6000 \
  --max-radius 32 --tolerance 1e-6 --quiet
rm -rf "$work/viewer"
"$nephele" view "$work/irma.json" -o "$work/viewer"
if [ "$mode" = load ]; then
  echo '{"views": [], "broken": []}' > "$work/cases.json"
  NODE_PATH=$modules exec node "$here/viewer_test.cjs" "$work" load
fi

# The views compared: each as the page's flags and as `nephele render`'s. The page draws the
# columns (`column`), not render's default lit faces (`faces`): its flags line names them.
ms="--multiple-scattering column"
satellite="--view satellite --size 480x320 --sun-azimuth 135 --sun-elevation 60 $ms"
oblique="--view oblique --size 640x360 --sun-azimuth 110 --sun-elevation 10 --vertical-exaggeration 3 --exposure 1 $ms"
# A camera found by dragging in the page, as its render-flags line gave it.
lookat="--eye 5217.601,6000.632,1694.631 --target 3430.736,1987.268,8.25 --size 640x360 --sun-azimuth 135 --sun-elevation 15 $ms"
# The other paths of the shading: the octaves, the sun below the horizon, and (a folder without a
# ground) an albedo below 1 (the column moments' non-conservative branch) with another phase.
octaves="--view oblique --size 480x270 --multiple-scattering octaves --sun-elevation 25"
night="--view oblique --size 480x270 --sun-elevation -3 --exposure 3 $ms"
no_ground="--view satellite --size 360x240 --sun-elevation 45 --albedo 0.9 --phase hg:0.6 $ms"
rm -rf "$work/viewer_no_ground"
"$nephele" view "$work/irma.json" -o "$work/viewer_no_ground" --ground none --quiet
"$nephele" render "$work/irma.json" -o "$work/render_octaves.png" $octaves --quiet
"$nephele" render "$work/irma.json" -o "$work/render_night.png" $night --quiet
"$nephele" render "$work/irma.json" -o "$work/render_no_ground.png" $no_ground --ground none --quiet
"$nephele" render "$work/irma.json" -o "$work/render_satellite.png" $satellite --quiet
"$nephele" render "$work/irma.json" -o "$work/render_oblique_low_sun.png" $oblique --quiet
"$nephele" render "$work/irma.json" -o "$work/render_lookat.png" $lookat --quiet
# The globe (a whole-Earth model): the bundled global map fitted with few metaballs, over the Blue
# Marble, at noon and across the terminator; the page's flags line must be render's command.
bmng=$samples/background_nasa_bmng_august_2048x1024.png
"$nephele" fit "$samples/global_clouds_xplanetclouds_2048x1024.png" --projection equirectangular \
  --max-metaballs 2000 -o "$work/earth.json" --quiet
rm -rf "$work/earth_viewer"
"$nephele" view "$work/earth.json" -o "$work/earth_viewer" --ground "$bmng" --quiet
globe_day="--view globe --eye-latlon 10,-40 --altitude 35786 --size 384x384 --sun-latlon 10,-40 $ms"
globe_terminator="--view globe --eye-latlon 20,-30 --altitude 20000 --size 384x384 --sun-latlon 15,50 $ms"
# The globe's other multiple scattering.
globe_octaves="--view globe --eye-latlon 10,-40 --altitude 35786 --size 384x384 --sun-latlon 20,-10 --multiple-scattering octaves"
"$nephele" render "$work/earth.json" -o "$work/render_globe_day.png" $globe_day --ground "$bmng" --quiet
"$nephele" render "$work/earth.json" -o "$work/render_globe_terminator.png" $globe_terminator --ground "$bmng" --quiet
"$nephele" render "$work/earth.json" -o "$work/render_globe_octaves.png" $globe_octaves --ground "$bmng" --quiet
to_json() {  # "--a 1 --b 2" -> {"a": "1", "b": "2"}
  local out="" key=""
  for w in $1; do
    if [ -z "$key" ]; then key=${w#--}; else out+="${out:+, }\"$key\": \"$w\""; key=""; fi
  done
  echo "{$out}"
}

# An animation (nephele animate --models, docs/viewer.md): two Irma frames an hour apart, few
# metaballs, two frames an interval; viewer_test.cjs moves its time slider and compares a frame
# with `nephele render` of that frame's model through the page's own flags line.
rm -rf "$work/anim" "$work/viewer_anim"
anim_frames=("$samples/irma_goes13_ir_20170907_1115Z.png" "$samples/irma_goes13_ir_20170907_1215Z.png")
"$nephele" mask "${anim_frames[@]}" -o "$work/anim_mask.png" --palette-indices 0-9 --bottom-rows 13 --quiet
"$nephele" animate "${anim_frames[@]}" -o "$work/anim" --mask "$work/anim_mask.png" --pixel-size 8 \
  --max-metaballs 600 --frames-per-interval 2 --models --size 160x90 --quiet
"$nephele" view "$work/anim" -o "$work/viewer_anim"
du -sb "$work/viewer_anim"
anim_view="--view oblique --size 480x270 --sun-azimuth 120 --sun-elevation 25"

# A scene that is not nephele's, and a folder without one.
rm -rf "$work/not_a_scene" "$work/no_scene"
mkdir -p "$work/not_a_scene" "$work/no_scene"
for d in not_a_scene no_scene; do cp "$work/viewer/index.html" "$work/viewer/viewer.js" "$work/$d/"; done
echo 'window.nepheleScene = {"meta": {"format": "something.else", "version": 3}};' > "$work/not_a_scene/scene.js"

cat > "$work/cases.json" <<JSON
{"views": [{"name": "satellite", "flags": $(to_json "$satellite")},
           {"name": "oblique_low_sun", "flags": $(to_json "$oblique")},
           {"name": "lookat", "flags": $(to_json "$lookat")},
           {"name": "octaves", "flags": $(to_json "$octaves")},
           {"name": "night", "flags": $(to_json "$night")},
           {"name": "no_ground", "dir": "viewer_no_ground", "flags": $(to_json "$no_ground")},
           {"name": "globe_day", "dir": "earth_viewer", "fragment": "size=384x384", "flags": $(to_json "$globe_day"),
            "command": "$globe_day"},
           {"name": "globe_terminator", "dir": "earth_viewer", "flags": $(to_json "$globe_terminator"),
            "command": "$globe_terminator"},
           {"name": "globe_octaves", "dir": "earth_viewer", "flags": $(to_json "$globe_octaves"),
            "command": "$globe_octaves"}],
 "broken": [["not_a_scene", "is not a nephele viewer scene"], ["no_scene", "scene.js is missing"]],
 "animation": {"dir": "viewer_anim", "models": "anim", "nephele": "$nephele", "frames": [0, 2], "compare": 1,
               "flags": $(to_json "$anim_view")}}
JSON
NODE_PATH=$modules node "$here/viewer_test.cjs" "$work" views
