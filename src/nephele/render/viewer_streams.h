// viewer_streams.h: what the scene writers of `nephele view` (viewer_export.h, viewer_globe.h)
// share: the binary streams of scene.js (which a page opened from disk reads from a script), the
// density to 8 bits, and the range of the tables by the sun's elevation.
#pragma once

#include "nephele/core/image.h"
#include "nephele/util/vec3.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace nephele {

// bytes zlib-compressed, then base64 (the page inflates them with DecompressionStream).
std::string deflateBase64(std::span<const uint8_t> bytes);
// image as sRGB bytes, RGBA (WebGL's sRGB textures have four channels).
std::vector<uint8_t> srgbaBytes(const RgbImage& image);
// Densities to 8 bits: byte 255 is `scale` (above it clipped; 0 for scale 0).
std::vector<uint8_t> densityBytes(std::span<const float> values, float scale);
// A vector as a JSON array [x, y, z].
nlohmann::json jsonVec(Vec3 v);
// The exact-slab table of the column model (slab_factor.h's slabTable) for the pages' shaders.
nlohmann::json slabTableJson();

// The tables by the sun's elevation both scenes write (sunlight, sky light): from -90 degrees
// every 0.25 degrees to 90.
inline constexpr float kElevationTableFromDeg = -90.0f, kElevationTableStepDeg = 0.25f;
inline constexpr int kElevationTableEntries = 721;

}  // namespace nephele
