#!/usr/bin/env python3
"""Writes data/colour_tables/geoips-infrared.csv: the GeoIPS `Infrared` colour table.

Source: NRLMMD-GEOIPS/geoips, geoips/plugins/classes/colormappers/visir/Infrared.py and
geoips/image_utils/colormap_utils.py (create_linear_segmented_colormap), snapshot
2d3d2aa7d81a1b077b5f8a4706ef2b8d4a16e166 (2026-07-23), NRL Open License Agreement.
The table is matplotlib's LinearSegmentedColormap of those segments with its default 256
entries over -90 .. 30 deg C (Normalize), each entry as 8-bit RGB (matplotlib's bytes=True:
truncation of value * 255), written with the centre of the value bin it stands for.
No matplotlib needed: the lookup table is rebuilt with the same arithmetic.
"""
import sys

# The segments of Infrared.py: (value range in deg C) -> (start colour, end colour).
SEGMENTS = [
    ((-90, -80), ("darkorange", "yellow")),
    ((-80, -70), ("darkred", "red")),
    ((-70, -50), ("green", "palegreen")),
    ((-50, -40), ("navy", "royalblue")),
    ((-40, -30), ("royalblue", "deepskyblue")),
    ((-30, -15), ("whitesmoke", "silver")),
    ((-15, 0), ("silver", "grey")),
    ((0, 15), ("grey", "dimgrey")),
    ((15, 30), ("dimgrey", "black")),
]
# matplotlib's CSS4 colours used above.
CSS4 = {
    "darkorange": "#FF8C00", "yellow": "#FFFF00", "darkred": "#8B0000", "red": "#FF0000",
    "green": "#008000", "palegreen": "#98FB98", "navy": "#000080", "royalblue": "#4169E1",
    "deepskyblue": "#00BFFF", "whitesmoke": "#F5F5F5", "silver": "#C0C0C0", "grey": "#808080",
    "dimgrey": "#696969", "black": "#000000",
}
VMIN, VMAX, N = -90.0, 30.0, 256


def rgb(name):
    h = CSS4[name]
    return [int(h[i:i + 2], 16) / 255.0 for i in (1, 3, 5)]


def segment_data():
    """create_linear_segmented_colormap's (x, y0, y1) rows per channel."""
    rows, old_end = [], [0.0, 0.0, 0.0]
    for (start_val, end_val), (c0, c1) in SEGMENTS:
        start, end = rgb(c0), rgb(c1)
        rows.append(((start_val - VMIN) / (VMAX - VMIN), old_end, start))
        old_end = end
    rows.append(((SEGMENTS[-1][0][1] - VMIN) / (VMAX - VMIN), old_end, start))
    return rows


def lookup_table():
    """matplotlib.colors._create_lookup_table for each channel, N entries at linspace(0, 1, N)."""
    rows = segment_data()
    xs = [r[0] for r in rows]
    lut = []
    for i in range(N):
        x = i / (N - 1)
        colour = []
        for ch in range(3):
            y0 = [r[1][ch] for r in rows]
            y1 = [r[2][ch] for r in rows]
            if i == 0:
                v = y1[0]
            elif i == N - 1:
                v = y0[-1]
            else:
                ind = next(k for k in range(len(xs)) if xs[k] >= x)  # searchsorted(xs, x), side left
                d = (x - xs[ind - 1]) / (xs[ind] - xs[ind - 1])
                v = d * (y0[ind] - y1[ind - 1]) + y1[ind - 1]
            colour.append(min(1.0, max(0.0, v)))
        lut.append(colour)
    return lut


def main(out):
    lines = [
        "# GeoIPS 'Infrared' colour table (11 um brightness temperature, deg C), 256 entries over -90 .. 30 C.",
        "# Source: github.com/NRLMMD-GEOIPS/geoips, geoips/plugins/classes/colormappers/visir/Infrared.py",
        "# (segments) and geoips/image_utils/colormap_utils.py (create_linear_segmented_colormap),",
        "# snapshot 2d3d2aa7d81a1b077b5f8a4706ef2b8d4a16e166 (2026-07-23); NRL Open License Agreement.",
        "# Rebuilt as matplotlib's 256-entry lookup table (8-bit: truncation of value x 255) by",
        "# scripts/make-geoips-infrared-table.py; value = the centre of the bin each entry stands for.",
        "# units: C",
        "r,g,b,value",
    ]
    for i, c in enumerate(lookup_table()):
        value = VMIN + (i + 0.5) * (VMAX - VMIN) / N
        r, g, b = (int(v * 255) for v in c)
        lines.append(f"{r},{g},{b},{value:.4f}")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "data/colour_tables/geoips-infrared.csv")
