// tonemap.h: from linear radiance to the pictures people look at: exposure, the ACES filmic
// curve (Narkowicz 2015) applied so that each pixel keeps its colour, and the sRGB encoding; and
// the one writer of renders (PNG or EXR).
#pragma once

#include "nephele/core/image.h"

#include <cstdint>
#include <string>
#include <vector>

namespace nephele {

// The sRGB transfer function and its inverse, on [0, 1].
float srgbToLinear(float v);
float linearToSrgb(float v);

// The ACES filmic curve (Narkowicz 2015), x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14), on
// [0, 1].
float acesFilmic(float x);

// Exposure 2^ev, then the ACES curve on each pixel's luminance Y (Rec. 709) with its three
// channels scaled by the same factor f(Y) / Y, then the sRGB encoding, to 8 bits. A pixel keeps
// its linear ratios of red, green and blue (its hue and saturation) however bright it is; where
// a channel would pass 1, the colour moves toward the grey of the same luminance just enough to
// bring it to 1 (its hue and luminance kept). The curve applied to each channel on its own
// pushed every bright channel toward 1, so a cloud lit gold by a low sun came out nearly white
// (docs/rendering.md, "Tone mapping"). A grey is mapped as before, within float rounding.
std::vector<uint8_t> toneMap(const RgbImage& radiance, float exposureEv);

// Writes the render: .png tone-mapped, .exr linear (half-float RGBA). Atomic; Error on failure.
void writeRender(const std::string& path, const RgbImage& radiance, float exposureEv);

}  // namespace nephele
