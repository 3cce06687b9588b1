// viewer_streams.h: what the scene writers of `nephele view` (viewer_export.h, viewer_globe.h)
// share: the binary streams of scene.js, which a page opened from disk reads from a script.
#pragma once

#include "nephele/core/image.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace nephele {

// bytes zlib-compressed, then base64 (the page inflates them with DecompressionStream).
std::string deflateBase64(std::span<const uint8_t> bytes);
// image as sRGB bytes, RGBA (WebGL's sRGB textures have four channels).
std::vector<uint8_t> srgbaBytes(const RgbImage& image);

}  // namespace nephele
