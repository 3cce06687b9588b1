// png.h: PNG images out (libpng): 8-bit grey and RGB, 16-bit grey, each written atomically.
#pragma once

#include "nephele/core/image.h"

#include <cstdint>
#include <span>
#include <string>

namespace nephele {

// PNG encoders (libpng), returning the file's bytes. channels 1 (grey) or 3 (RGB).
std::string encodePng8(int width, int height, int channels, std::span<const uint8_t> data);
std::string encodePng16(int width, int height, std::span<const uint16_t> grey);

// Writes intensities clamped to [0, 1] as an 8-bit grey PNG, atomically.
void writePng(const std::string& path, const Image& image);
// Writes intensities as a 16-bit grey PNG (v * 65535, rounded), atomically.
void writePng16(const std::string& path, const Image& image);
// Writes 8-bit RGB pixels (3 bytes each, row-major) as a PNG, atomically.
void writePngRgb(const std::string& path, int width, int height, std::span<const uint8_t> rgb);

// The 16-bit quantisation writePng16 applies, so a fit can use exactly what a reader gets.
float quantize16(float v);

}  // namespace nephele
