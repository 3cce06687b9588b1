#include "nephele/io/png.h"

#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <vector>

#include <fmt/format.h>
#include <png.h>
#include <zlib.h>

namespace nephele {

namespace {

void pngError(png_structp png, png_const_charp msg) {
    auto* text = static_cast<std::string*>(png_get_error_ptr(png));
    if (text) *text = msg;
    png_longjmp(png, 1);
}

// libpng with in-memory output; rows are given as pointers into data.
std::string encodePng(int width, int height, int colorType, int bitDepth, const uint8_t* data, size_t rowBytes) {
    if (width <= 0 || height <= 0) throw Error(fmt::format("cannot write a {}x{} PNG", width, height));
    std::string out, errorText;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &errorText, pngError, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!png || !info) {
        png_destroy_write_struct(&png, &info);
        throw Error("PNG encoder: out of memory");
    }
    std::vector<png_bytep> rows(static_cast<size_t>(height));
    for (int y = 0; y < height; ++y) rows[y] = const_cast<png_bytep>(data + size_t(y) * rowBytes);
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        throw Error("PNG encoder: " + errorText);
    }
    png_set_write_fn(
        png, &out,
        [](png_structp p, png_bytep bytes, png_size_t len) {
            static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<char*>(bytes), len);
        },
        nullptr);
    png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), bitDepth, colorType, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_compression_level(png, 6);
    if (bitDepth == 8) {
        // 8-bit images (renders, frames) are written on every render: the Paeth filter alone and
        // zlib's run-length strategy encode them 4-5x faster than libpng's default (all five
        // filters tried per row, full deflate) for 5-7% more bytes (a 1024 x 1024 globe: 34 ms
        // and 755 KB against 169 ms and 719 KB; README, "The user's wait").
        png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_PAETH);
        png_set_compression_strategy(png, Z_RLE);
    }
    png_write_info(png, info);
    if (bitDepth == 16) png_set_swap(png);  // our uint16 are little-endian; PNG is big-endian
    png_write_image(png, rows.data());
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return out;
}

}  // namespace

std::string encodePng8(int width, int height, int channels, std::span<const uint8_t> data) {
    if (channels != 1 && channels != 3) throw Error("PNG encoder: channels must be 1 or 3");
    if (data.size() != size_t(width) * height * channels) throw Error("PNG encoder: pixel buffer has the wrong size");
    return encodePng(width, height, channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, 8, data.data(),
                     size_t(width) * channels);
}

std::string encodePng16(int width, int height, std::span<const uint16_t> grey) {
    if (grey.size() != size_t(width) * height) throw Error("PNG encoder: pixel buffer has the wrong size");
    return encodePng(width, height, PNG_COLOR_TYPE_GRAY, 16, reinterpret_cast<const uint8_t*>(grey.data()),
                     size_t(width) * 2);
}

float quantize16(float v) { return float(std::lround(std::clamp(v, 0.0f, 1.0f) * 65535.0f)) / 65535.0f; }

void writePng(const std::string& path, const Image& image) {
    std::vector<uint8_t> bytes(image.size());
    for (size_t i = 0; i < image.size(); ++i)
        bytes[i] = uint8_t(std::lround(std::clamp(image.pixels[i], 0.0f, 1.0f) * 255.0f));
    std::string png;
    try {
        png = encodePng8(image.width, image.height, 1, bytes);
    } catch (const Error& e) {
        throw fileError(path, e.what());
    }
    writeFileAtomic(path, png);
}

void writePng16(const std::string& path, const Image& image) {
    std::vector<uint16_t> grey(image.size());
    for (size_t i = 0; i < image.size(); ++i)
        grey[i] = uint16_t(std::lround(std::clamp(image.pixels[i], 0.0f, 1.0f) * 65535.0f));
    std::string png;
    try {
        png = encodePng16(image.width, image.height, grey);
    } catch (const Error& e) {
        throw fileError(path, e.what());
    }
    writeFileAtomic(path, png);
}

void writePngRgb(const std::string& path, int width, int height, std::span<const uint8_t> rgb) {
    std::string png;
    try {
        png = encodePng8(width, height, 3, rgb);
    } catch (const Error& e) {
        throw fileError(path, e.what());
    }
    writeFileAtomic(path, png);
}

}  // namespace nephele
