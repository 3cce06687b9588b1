// classify.h: cloud/background classification (Sect. 2, step 1) and the estimates used when
// the user gives no threshold or background.
#pragma once

#include "nephele/core/image.h"

#include <vector>

namespace nephele {

// Otsu's threshold on the valid pixels (256 bins over [0, 1]): the split that maximises the
// between-class variance. Returns 0.5 when there is no valid pixel.
float estimateThreshold(const Image& image);

// The median intensity of the valid pixels at or below threshold: the typical cloud-free
// value, used as a constant background Ib. Returns 0 when there is none.
float estimateBackgroundValue(const Image& image, float threshold);

// 1 where a valid pixel is brighter than threshold (the cloud regions), else 0.
std::vector<uint8_t> classifyClouds(const Image& image, float threshold);

}  // namespace nephele
