// image.h: the images every stage passes on: grey intensities with a validity mask (what is
// fitted), and linear RGB (grounds and renders). Files in: io/image_io.h; out: io/png.h.
#pragma once

#include "nephele/util/bilinear.h"
#include "nephele/util/vec3.h"

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace nephele {

// Where the file's georeferencing put the pixels on the Earth, when it has any.
struct GeoInfo {
    std::optional<double> pixelSizeKm;  // ground size of one pixel (mean of x and y)
    std::string source;                 // how it was found, for reports ("EPSG:4326 geotransform")
};

// One grey channel of intensities in [0, 1], row-major, x right and y down, with a mask:
// valid[i] == 0 marks a pixel that is neither fitted nor counted in the error.
struct Image {
    int width = 0;
    int height = 0;
    std::vector<float> pixels;
    std::vector<uint8_t> valid;
    GeoInfo geo;
    std::string conversion;  // the rule that turned the file's values into intensities

    size_t size() const { return pixels.size(); }
    float at(int x, int y) const { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
    size_t validCount() const;
};

// A width x height image filled with value, every pixel valid.
Image makeImage(int width, int height, float value = 0.0f);

// The image with `pad` columns of the opposite edge added on each side, for maps that wrap at
// their left and right edges (whole-Earth maps): column x of the result is column
// (x - pad) mod width of src.
Image wrapColumns(const Image& src, int pad);

// The file a GDAL raster name refers to: NETCDF:"f.nc":var and HDF5:"f.h5"://var name the
// file inside the quotes; any other name is a file name as it is.
std::string fileOfImageName(const std::string& name);

// Marks as invalid every pixel where mask is non-zero (the --mask rule). Throws Error naming
// maskName when the sizes differ.
void applyMask(Image& image, const Image& mask, const std::string& maskName);

// A width x height mask (non-zero: set) dilated by a square of side 2 radius + 1: a pixel is set
// where any pixel within radius of it (in x and in y) is; clamped at the edges, no wrap. Separable:
// rows, then columns.
std::vector<uint8_t> dilatedSquare(const std::vector<uint8_t>& mask, int width, int height, int radius);

// A linear RGB image, 3 floats a pixel, row-major.
struct RgbImage {
    int width = 0, height = 0;
    std::vector<float> rgb;
};

// The image's colour between the four pixels of t (bilinear.h).
inline Vec3 sampleRgb(const RgbImage& image, const BilinearTaps& t) {
    auto px = [&](int a, int b, int c) {
        return image.rgb[(size_t(b) * size_t(image.width) + size_t(a)) * 3 + size_t(c)];
    };
    float out[3];
    for (int c = 0; c < 3; ++c)
        out[c] = bilinear(t, px(t.x0, t.y0, c), px(t.x1, t.y0, c), px(t.x0, t.y1, c), px(t.x1, t.y1, c));
    return {out[0], out[1], out[2]};
}

}  // namespace nephele
