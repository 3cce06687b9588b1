// overlay_mask.h: masks of burnt-in map overlays (coastlines, grid lines, label bars), which
// real satellite images often carry and which must not be fitted as clouds.
#pragma once

#include "nephele/core/image.h"
#include "nephele/io/image_io.h"

#include <string>
#include <vector>

namespace nephele {

struct OverlayMaskOptions {
    std::vector<int> paletteIndices;  // palette entries that are overlay colours (e.g. 0-9)
    int bottomRows = 0;               // a label bar: this many rows at the bottom
    int topRows = 0;                  // and at the top
    int grow = 0;                     // widen the mask by this many pixels (anti-aliased lines)
};

// The overlays NOAA burns into its GOES-East sector images (the bundled Irma frames): palette
// entries 0-9 (coastlines, grid, logo) and the label bar in the bottom 13 rows.
OverlayMaskOptions noaaSectorOverlays();

// A mask image (1 = overlay, to be ignored) from one or more palette images of the same
// sector: the union of their overlay pixels. Throws Error naming a file that is not a
// one-band palette image or whose size differs from the first.
Image makeOverlayMask(const std::vector<std::string>& paths, const OverlayMaskOptions& options);

// Parses "0-9,12" into indices. Throws Error on a malformed list.
std::vector<int> parseIndexList(const std::string& text);

}  // namespace nephele
