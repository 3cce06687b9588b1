#!/usr/bin/env bash
# Writes the committed seed corpus of each fuzz target (fuzz/corpus/TARGET/) from the real data:
# small crops of the satellite images in each format nephele reads, a real fitted model, and
# flow curves in JSON and SVG. Needs gdal-bin and a built nephele (NEPHELE=path, default build/).
set -euo pipefail
cd "$(dirname "$0")/.."
nephele=${NEPHELE:-build/apps/nephele/nephele}
c=fuzz/corpus
rm -rf "$c" && mkdir -p "$c"/{fuzz_model,fuzz_flow_json,fuzz_svg,fuzz_image}
irma=data/samples/irma_goes13_ir_20170907_1215Z.png
q="-q"
# Images: a palette PNG crop of Irma, the GeoTIFF (Himawari-8) and NetCDF (GOES-16) cropped
# with their georeferencing, and JPEG and GIF versions.
gdal_translate $q -srcwin 300 200 48 32 "$irma" "$c/fuzz_image/irma_crop.png"
gdal_translate $q -srcwin 400 400 32 32 tests/data/real/harold_himawari8_ahi_wv_20200405_0000Z.tif "$c/fuzz_image/harold_crop.tif"
nc=$(gdalinfo tests/data/real/goes16_abi_ir_bt_latlon_20200918_1950Z.nc | sed -n 's/^ *SUBDATASET_1_NAME=//p')
gdal_translate $q -srcwin 10 10 24 24 "${nc:-tests/data/real/goes16_abi_ir_bt_latlon_20200918_1950Z.nc}" "$c/fuzz_image/goes_crop.nc" -of netCDF
gdal_translate $q -of JPEG -srcwin 300 200 32 32 "$irma" "$c/fuzz_image/irma_crop.jpg"
gdal_translate $q -of GIF -srcwin 300 200 32 32 "$irma" "$c/fuzz_image/irma_crop.gif"
rm -f "$c"/fuzz_image/*.aux.xml
# A real model: Irma fitted with 12 metaballs.
"$nephele" fit "$irma" -o "$c/fuzz_model/irma_12.json" --max-metaballs 12 --pixel-size 8 --quiet
cp tests/data/bad/model_good.json "$c/fuzz_model/"
# Flow curves.
cat > "$c/fuzz_flow_json/two_curves.json" <<'JSON'
{"format": "nephele.flow", "version": 1,
 "curves": [[[100, 400], [200, 300], [300, 300], [400, 200]], [[500, 100], [520, 160], [560, 200], [600, 260], [640, 320], [660, 380], [700, 420]]]}
JSON
cat > "$c/fuzz_svg/curves.svg" <<'SVG'
<svg xmlns="http://www.w3.org/2000/svg" width="720" height="480" viewBox="0 0 1440 960">
  <g transform="translate(10, 20) scale(2)">
    <path d="M 100 400 C 200 300 300 300 400 200 S 500 100 600 120"/>
    <path transform="rotate(15 300 200)" d="m 50 50 c 10 10 20 10 30 0 q 20 -20 40 0 t 40 0 l 30 30 h 20 v 20 z"/>
  </g>
  <path d="M10,10L20,20Q30,5 40,10T60,10C70,20,80,20,90,10"/>
</svg>
SVG
printf 'M 10 10 C 20 20 30 30 40 40 s 10 10 20 0 Q 1 2 3 4 T 5 6 L 7 8 H 9 V 10 Z' > "$c/fuzz_svg/path_only.txt"
ls -la "$c"/*
