// exr.h: linear radiance out as OpenEXR (half-float RGBA, alpha 1), written atomically.
#pragma once

#include "nephele/core/image.h"

#include <string>

namespace nephele {

// Throws Error naming path on failure; no partial file is left.
void writeExr(const std::string& path, const RgbImage& radiance);

}  // namespace nephele
