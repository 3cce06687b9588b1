// ground.h: the ground under the clouds, as linear RGB reflectance: a colour image (a Blue
// Marble crop, ...) or the model's own background.
#pragma once

#include "nephele/core/image.h"
#include "nephele/io/image_io.h"

#include <string>

namespace nephele {

// The ground's reflectance (linear RGB in [0, 1]) stretched over the model's image extent.
// PNG/JPEG values are sRGB-encoded and decoded here; a grey image gives grey ground.
RgbImage loadGround(const std::string& path, const LoadOptions& options = {});
// The model's own background (Ib of Eq. 6) as grey ground, read as sRGB-encoded reflectance.
RgbImage groundFromBackground(const Image& background);

}  // namespace nephele
