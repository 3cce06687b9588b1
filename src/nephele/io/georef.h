// georef.h: the ground size of a pixel from a file's georeferencing: a GDAL geotransform with
// its spatial reference (GeoTIFF), or CF latitude/longitude variables beside a NetCDF variable.
#pragma once

#include "nephele/core/image.h"

#include <string>

class GDALDataset;

namespace nephele {

// Pixel size from a geotransform and its spatial reference (geographic: degrees to km on the
// sphere at the image centre's latitude; projected: the linear unit). Empty when there is none.
GeoInfo geoFromTransform(GDALDataset& dataset);

// Pixel size from latitude/longitude variables beside a NetCDF variable (CF 2-D coordinates):
// the median great-circle spacing of neighbouring pixels. Empty for other files.
GeoInfo geoFromLatLonVariables(const std::string& gdalName, int width, int height);

}  // namespace nephele
