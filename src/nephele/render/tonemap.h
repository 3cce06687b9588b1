// tonemap.h: from linear radiance to the pictures people look at: exposure, the ACES filmic
// curve (Narkowicz 2015) and the sRGB encoding; and the one writer of renders (PNG or EXR).
#pragma once

#include "nephele/core/image.h"

#include <cstdint>
#include <string>
#include <vector>

namespace nephele {

// The sRGB transfer function and its inverse, on [0, 1].
float srgbToLinear(float v);
float linearToSrgb(float v);

// Exposure 2^ev, the ACES filmic curve (Narkowicz 2015) and the sRGB encoding, to 8 bits.
std::vector<uint8_t> toneMap(const RgbImage& radiance, float exposureEv);

// Writes the render: .png tone-mapped, .exr linear (half-float RGBA). Atomic; Error on failure.
void writeRender(const std::string& path, const RgbImage& radiance, float exposureEv);

}  // namespace nephele
