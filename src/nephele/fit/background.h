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

}  // namespace nephele
