// background.h: a cloud-free background from a sequence of images of one region (beyond the
// paper, which assembled it by hand): the per-pixel low percentile over time.
#pragma once

#include "nephele/core/image.h"

#include <string>
#include <vector>

namespace nephele {

// Clouds are brighter than what lies under them (visible and infrared alike), and they move:
// a low percentile over time sees through them wherever the pixel was clear in enough frames.
// The 10th percentile (default) needs one clear frame in ten and, unlike the minimum, ignores
// the darkest outliers (noise, cloud shadows) once there are more than ten frames.
struct BackgroundOptions {
    float percentile = 10;  // 0 = minimum, 50 = median
};

// The composite: per pixel, the nearest-rank percentile of the valid values (masked pixels are
// ignored); a pixel masked in every image stays masked. Throws Error naming an image whose size
// differs from the first's.
Image compositeBackground(const std::vector<Image>& images, const std::vector<std::string>& names,
                          const BackgroundOptions& options = {});

// One image's own clear-sky surface, pixel by pixel (--background local; issue 15 item 1): a
// constant Ib makes warm land under-fitted and cool land or bright ground into cloud, because the
// cloud-free surface is not one value. Around each of a grid of block centres, the clear-sky peak
// (estimateClearSky) of the valid pixels within a window of 2 blocks a side, so each window finds
// its own surface. A window with too few valid pixels, or whose peak lies more than guardWidths
// times (threshold - mode) above the whole image's clear-sky threshold (cloud covers it), takes
// the mean of its known neighbours (then the image's clear-sky mode). Values are read bilinearly
// between the block centres and quantised
// to 16 bits (as the model's background PNG holds them). Defined on masked pixels too.
struct LocalBackgroundOptions {
    int blockPixels = 0;       // 0: a sixteenth of the image's smaller side, at least 16
    float guardWidths = 2.0f;  // the highest surface: threshold + 2 (threshold - mode)
    float minValidShare = 0.25f;
};
Image localBackground(const Image& image, const LocalBackgroundOptions& options = {});

}  // namespace nephele
