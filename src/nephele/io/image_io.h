// image_io.h: satellite images in: one GDAL reader for every format (PNG, JPEG, GIF,
// TIFF/GeoTIFF, NetCDF, ...), with the rules of docs/input.md.
#pragma once

#include "nephele/core/image.h"

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace nephele {

struct LoadOptions {
    // Refuse larger images before allocating anything (the header's size is checked).
    int64_t maxPixels = int64_t(8192) * 8192;
    // Resample (bilinear, through GDAL) to this size instead of the file's own.
    std::optional<std::pair<int, int>> resampleTo;
    // For float or calibrated data: the values that map to 0 and 1 (default: the data's range).
    std::optional<std::pair<double, double>> valueRange;
};

// Reads any raster GDAL can open (PNG, JPEG, GIF, TIFF/GeoTIFF, NetCDF as NETCDF:"f.nc":var,
// ...) into intensities. Rules (docs/input.md): palette expanded; colour to Rec. 709 luma
// Y = 0.2126 R + 0.7152 G + 0.0722 B of the stored values; 8-bit v/255, 16-bit v/65535;
// float and scaled data mapped linearly from their valid range; alpha 0, NoData, NaN and Inf
// masked. Throws Error naming the file.
Image loadImage(const std::string& path, const LoadOptions& options = {});
// The same from bytes in memory; name is used in messages and for the format hint.
Image loadImageFromMemory(std::span<const uint8_t> bytes, const std::string& name, const LoadOptions& options = {});

// A one-band raster in memory, row-major and packed (the Python module's arrays).
enum class SampleType { u8, u16, i16, u32, i32, f32, f64 };
struct RasterView {
    int width = 0, height = 0;
    SampleType type = SampleType::f64;
    const void* data = nullptr;  // width * height samples of type
};
// Reads raster by the rules loadImage applies to a file of the same sample type (8- and 16-bit
// integers v / 255, v / 65535, (v + 32768) / 65535; other types mapped linearly from their
// valid range; NaN and Inf masked), through the same code. No georeferencing. name is used in
// messages. Throws Error naming it.
Image loadImageFromRaster(const RasterView& raster, const std::string& name, const LoadOptions& options = {});
// The red, green and blue channels of an image under the same rules (palette entries'
// colours; grey replicated; 8-bit v/255, 16-bit v/65535; float data mapped as loadImage does).
// Used for colour ground textures. Throws Error naming the file.
std::array<Image, 3> loadImageChannels(const std::string& path, const LoadOptions& options = {});
// The same for an 8-bit RGB file without a palette, a mask (alpha, NoData), a scale or an offset,
// kept as its 8-bit values (loadImageChannels would give v / 255): three planes of width x
// height, and true. False, having read no pixel, for any other file or with options.resampleTo
// (then loadImageChannels). The file is checked as loadImage checks it. A ground texture is
// 8-bit RGB; its values then take a quarter of the memory (each MB touched for the first time
// is slow on a virtual machine). Throws Error naming the file.
bool loadImageRgb8(const std::string& path, const LoadOptions& options, int& width, int& height,
                   std::array<std::vector<uint8_t>, 3>& rgb);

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

}  // namespace nephele
