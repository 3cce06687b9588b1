// test_util.h: fixtures for the tests: temporary folders and small images written by GDAL.
#pragma once

#include "nephele/fit/fit.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace nephele::test {

// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
public:
    TempDir();
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    std::string file(const std::string& name) const { return (path_ / name).string(); }
    const std::filesystem::path& path() const { return path_; }

private:
    std::filesystem::path path_;
};

struct PaletteEntry {
    short r, g, b, a;
};

// Writes an image through GDAL's driver for the file's extension (.png, .tif, ...).
// data holds bands * width * height values, band after band. type: "Byte" or "UInt16".
void writeRaster(const std::string& path, int width, int height, int bands, const std::string& type,
                 const std::vector<double>& data, const std::vector<PaletteEntry>& palette = {});

// A GeoTIFF with a geographic (EPSG:4326) geotransform of degPerPixel at the given corner.
void writeGeoTiff(const std::string& path, int width, int height, double lon0, double lat0, double degPerPixel);

// A NetCDF-4 file (GDAL's multidimensional API) with a variable "rgb" of 3 x height x width
// bytes (planes: 3 planes of width * height, row 0 first as stored) and a 2D "lat" of
// height x width (latRows: one latitude a stored row). GDAL's raster view of it is
// NETCDF:"path":rgb, 3 bands; without a 1D y coordinate GDAL shows the stored rows bottom-up.
void writeNetcdfRgb(const std::string& path, int width, int height, const std::vector<uint8_t>& planes,
                    const std::vector<double>& latRows);

// The bundled Irma frame 1215Z as the demo fits it: overlays (palette 0-9, the 13-row label
// bar) masked, 8 km pixels.
FitInputs maskedIrmaFrame();

// A size x size model of 1 km pixels over a constant background of 0.3, with these metaballs.
CloudModel squareModel(int size, float verticalScale, std::vector<Metaball> balls);

std::string testData(const std::string& name);  // tests/data/NAME
std::string sample(const std::string& name);    // data/samples/NAME
void writeText(const std::string& path, const std::string& text);

}  // namespace nephele::test
