// ground.h: the ground under the clouds, as linear RGB reflectance: a colour image (a Blue
// Marble crop, ...) or the model's own background.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/io/image_io.h"

#include <functional>
#include <string>

namespace nephele {

// The ground's reflectance (linear RGB in [0, 1]) stretched over the model's image extent.
// PNG/JPEG values are sRGB-encoded and decoded here; a grey image gives grey ground.
RgbImage loadGround(const std::string& path, const LoadOptions& options = {});
// The model's own background (Ib of Eq. 6) as grey ground, read as sRGB-encoded reflectance.
RgbImage groundFromBackground(const Image& background);
// The ground a render shows by default, the model's background: one texel of its value when it
// is a constant (the same picture as an image of the model's size in one colour, without its
// 4 MB of fresh pages for the Irma model), else groundFromBackground(background()).
RgbImage modelGround(const CloudModel& model, const std::function<Image()>& background);

}  // namespace nephele
