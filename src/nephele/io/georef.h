// georef.h: the ground size of a pixel from a file's georeferencing: a GDAL geotransform with
// its spatial reference (GeoTIFF), or CF latitude/longitude variables beside a NetCDF variable.
#pragma once

#include "nephele/core/image.h"

#include <span>
#include <string>

class GDALDataset;

namespace nephele {

// Pixel size from a geotransform and its spatial reference (geographic: degrees to km on the
// sphere at the image centre's latitude; projected: the linear unit). Empty when there is none.
GeoInfo geoFromTransform(GDALDataset& dataset);

// Pixel size from latitude/longitude variables beside a NetCDF variable (CF 2-D coordinates):
// the median great-circle spacing of neighbouring pixels. Empty for other files.
GeoInfo geoFromLatLonVariables(const std::string& gdalName, int width, int height);

// The rules the two above apply, for coordinates that come from elsewhere (the Python module's
// DataArray coordinates); `what` starts the GeoInfo's source. Degrees: sx, sy degrees a pixel
// converted at the centre's latitude; linear: sx, sy in units of metresPerUnit metres;
// latitude/longitude grids (width x height each, row-major): the median great-circle spacing
// of neighbouring pixels, empty when no two neighbours have finite coordinates.
GeoInfo geoFromDegreeSpacing(double sxDeg, double syDeg, double centreLatDeg, const std::string& what);
GeoInfo geoFromLinearSpacing(double sx, double sy, double metresPerUnit, const std::string& what);
GeoInfo geoFromLatLonGrids(std::span<const double> lat, std::span<const double> lon, int width, int height,
                           const std::string& what);

}  // namespace nephele
