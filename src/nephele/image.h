// image.h: satellite images in (one GDAL reader for every format), PNG images out.
#pragma once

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

struct LoadOptions {
    // Refuse larger images before allocating anything (the header's size is checked).
    int64_t maxPixels = int64_t(8192) * 8192;
    // Resample (bilinear, through GDAL) to this size instead of the file's own.
    std::optional<std::pair<int, int>> resampleTo;
    // For float or calibrated data: the values that map to 0 and 1 (default: the data's range).
    std::optional<std::pair<double, double>> valueRange;
};

// The file a GDAL raster name refers to: NETCDF:"f.nc":var and HDF5:"f.h5"://var name the
// file inside the quotes; any other name is a file name as it is.
std::string fileOfImageName(const std::string& name);

// Reads any raster GDAL can open (PNG, JPEG, GIF, TIFF/GeoTIFF, NetCDF as NETCDF:"f.nc":var,
// ...) into intensities. Rules (docs/input.md): palette expanded; colour to Rec. 709 luma
// Y = 0.2126 R + 0.7152 G + 0.0722 B of the stored values; 8-bit v/255, 16-bit v/65535;
// float and scaled data mapped linearly from their valid range; alpha 0, NoData, NaN and Inf
// masked. Throws Error naming the file.
Image loadImage(const std::string& path, const LoadOptions& options = {});
// The same from bytes in memory; name is used in messages and for the format hint.
Image loadImageFromMemory(std::span<const uint8_t> bytes, const std::string& name,
                          const LoadOptions& options = {});

// The red, green and blue channels of an image under the same rules (palette entries'
// colours; grey replicated; 8-bit v/255, 16-bit v/65535; float data mapped as loadImage does).
// Used for colour ground textures. Throws Error naming the file.
std::array<Image, 3> loadImageChannels(const std::string& path, const LoadOptions& options = {});

// One band's physical values (scale and offset applied) with NaN, Inf and NoData masked, and
// its units from the file's metadata ("" when it states none). For calibrated data such as
// brightness temperatures. Throws Error naming the file.
struct PhysicalBand {
    int width = 0, height = 0;
    std::vector<double> values;
    std::vector<uint8_t> valid;
    std::string units;
    GeoInfo geo;
};
PhysicalBand loadPhysicalBand(const std::string& path, const LoadOptions& options = {});

// The raw indices of a one-band palette image (for masks of overlay colours).
struct PaletteImage {
    int width = 0;
    int height = 0;
    std::vector<uint16_t> indices;
};
// Throws Error naming the file when it is not a one-band palette image.
PaletteImage loadPaletteIndices(const std::string& path, const LoadOptions& options = {});

// Marks as invalid every pixel where mask is non-zero (the --mask rule). Throws Error naming
// maskName when the sizes differ.
void applyMask(Image& image, const Image& mask, const std::string& maskName);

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
