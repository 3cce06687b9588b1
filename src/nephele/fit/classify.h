// classify.h: cloud/background classification (Sect. 2, step 1) and the estimates used when
// the user gives no threshold or background.
#pragma once

#include "nephele/core/image.h"

#include <vector>

namespace nephele {

// The defaults of a fit (docs/fitting.md, "Threshold and background"): thin cloud is cloud.
// Clouds only add light to what lies under them (visible) or are colder than it (infrared,
// cold = bright), so the clear sky is the histogram's peak at its dark end:
// - mode, the constant background Ib: the clear-sky peak, the fullest bin (256 bins, 3-bin
//   smoothing) between the floor and the median (a cloudy image's clear pixels still lie below
//   its median); its value is the mean of the pixels in those 3 bins (exact for a flat image);
// - w: the peak's half width at half maximum on its lower side (clouds widen only the upper);
// - threshold: the peak's upper edge, mode + 2 w (about 2.4 sigma of a Gaussian peak), at least
//   floor + 2/255 and below 1: brighter than that is cloud;
// - floor: the 1st percentile of the valid pixels, bounded below by mode - 3 w (3.5 sigma of a
//   Gaussian peak: only dark outliers or an image with dark clouds reach past it); informative,
//   and the bound of the mode's search.
struct ClearSky {
    float floor = 0, mode = 0, threshold = 0.5f;
};
// For an image without valid pixels: floor 0, threshold 0.5.
ClearSky estimateClearSky(const Image& image);

// Otsu's threshold on the valid pixels (256 bins over [0, 1]): the split that maximises the
// between-class variance. Returns 0.5 when there is no valid pixel.
float estimateThreshold(const Image& image);  // the default before issue 15

// The median intensity of the valid pixels at or below threshold: the typical cloud-free
// value (the default background before issue 15; kept for comparison). Returns 0 when there
// is none.
float estimateBackgroundValue(const Image& image, float threshold);

// 1 where a valid pixel is brighter than threshold (the cloud regions), else 0.
std::vector<uint8_t> classifyClouds(const Image& image, float threshold);

}  // namespace nephele
