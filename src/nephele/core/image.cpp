#include "nephele/core/image.h"

#include "nephele/util/error.h"

#include <algorithm>

#include <fmt/format.h>

namespace nephele {

std::string fileOfImageName(const std::string& name) {
    for (const char* prefix : {"NETCDF:", "HDF5:", "HDF4_SDS:", "GTIFF_DIR:"}) {
        if (name.rfind(prefix, 0) == 0) {
            size_t open = name.find('"');
            size_t close = open == std::string::npos ? open : name.find('"', open + 1);
            if (close != std::string::npos) return name.substr(open + 1, close - open - 1);
        }
    }
    return name;
}

size_t Image::validCount() const { return size_t(std::count(valid.begin(), valid.end(), uint8_t(1))); }

Image wrapColumns(const Image& src, int pad) {
    Image out = makeImage(src.width + 2 * pad, src.height, 0.0f);
    out.geo = src.geo;
    out.conversion = src.conversion;
    for (int y = 0; y < src.height; ++y)
        for (int x = 0; x < out.width; ++x) {
            int sx = ((x - pad) % src.width + src.width) % src.width;
            size_t to = size_t(y) * size_t(out.width) + size_t(x), from = size_t(y) * size_t(src.width) + size_t(sx);
            out.pixels[to] = src.pixels[from];
            out.valid[to] = src.valid[from];
        }
    return out;
}

Image makeImage(int width, int height, float value) {
    Image img;
    img.width = width;
    img.height = height;
    img.pixels.assign(size_t(width) * size_t(height), value);
    img.valid.assign(img.pixels.size(), 1);
    return img;
}

void applyMask(Image& image, const Image& mask, const std::string& maskName) {
    if (mask.width != image.width || mask.height != image.height)
        throw fileError(maskName, fmt::format("mask is {}x{} pixels but the image is {}x{}", mask.width, mask.height,
                                              image.width, image.height));
    for (size_t i = 0; i < image.size(); ++i)
        if (mask.pixels[i] > 0.0f) image.valid[i] = 0;
}

std::vector<uint8_t> dilatedSquare(const std::vector<uint8_t>& mask, int width, int height, int radius) {
    // Running counts of set pixels, so each pixel costs the same whatever the radius: along each
    // row a window of 2 radius + 1 columns, then down the columns a window of as many rows.
    const size_t W = size_t(std::max(0, width));
    const int r = std::max(0, radius);
    std::vector<uint8_t> rows(mask.size(), 0), out(mask.size(), 0);
    for (int y = 0; y < height; ++y) {
        const uint8_t* in = mask.data() + size_t(y) * W;
        int count = 0;
        for (int x = 0; x < std::min(width, r); ++x) count += in[x] != 0;
        for (int x = 0; x < width; ++x) {
            if (x + r < width) count += in[x + r] != 0;
            if (x - r - 1 >= 0) count -= in[x - r - 1] != 0;
            rows[size_t(y) * W + size_t(x)] = count > 0;
        }
    }
    std::vector<int> count(W, 0);
    for (int y = 0; y < std::min(height, r); ++y)
        for (size_t x = 0; x < W; ++x) count[x] += rows[size_t(y) * W + x];
    for (int y = 0; y < height; ++y) {
        if (y + r < height)
            for (size_t x = 0; x < W; ++x) count[x] += rows[size_t(y + r) * W + x];
        if (y - r - 1 >= 0)
            for (size_t x = 0; x < W; ++x) count[x] -= rows[size_t(y - r - 1) * W + x];
        for (size_t x = 0; x < W; ++x) out[size_t(y) * W + x] = count[x] > 0;
    }
    return out;
}

}  // namespace nephele
