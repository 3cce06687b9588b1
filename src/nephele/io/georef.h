// georef.h: the ground size of a pixel from a file's georeferencing: a GDAL geotransform with
// its spatial reference (GeoTIFF), or CF latitude/longitude variables beside a NetCDF variable.
#pragma once

#include "nephele/core/image.h"
#include "nephele/io/gdal_api.h"

#include <optional>
#include <span>
#include <string>
#include <vector>

namespace nephele {

// Pixel size from a width x height raster's geotransform and spatial reference, as the GDAL
// module reports them (geographic: degrees to km on the sphere at the image centre's latitude;
// projected: the linear unit). Empty when there is none.
GeoInfo geoFromTransform(const NepheleGdalGeo& geo, int width, int height);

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

// True for a NetCDF variable whose 2-D latitude variable, as GDAL reads it, runs from south
// (row 0) to north. GDAL's netCDF driver flips files that have no 1-D coordinate variable to
// "bottom-up", so a file stored north first reads south-up; nephele's readers flip such rows back,
// so that row 0 is the north as in every other image (y points south).
bool netcdfRowsSouthUp(const std::string& gdalName, int width, int height);

// Latitude (degrees) at the centre of each row of the image as nephele reads it (row 0 first):
// from a geographic geotransform, or the median of each row of a NetCDF latitude variable.
// Empty for files with neither (PNG, projected GeoTIFF).
std::vector<double> imageRowLatitudes(const std::string& gdalName);
// The latitude of each row of a width x height latitude grid (row-major): the median of the
// row's finite values; empty when a row has none.
std::vector<double> rowLatitudesFromGrid(std::span<const double> lat, int width, int height);

// The geostationary view a file states: a spatial reference with +proj=geos, with lon_0 and h,
// and the disk from the geotransform (x and y are h times the scan angles): a GeoTIFF's, or the
// one GDAL's netCDF driver makes of a CF "geostationary" grid mapping (a GOES-R ABI file's
// goes_imager_projection, with its x/y scan angles in radians, int16 packed by scale_factor and
// add_offset: GDAL unpacks them and multiplies them by perspective_point_height). Empty for
// other files. The ellipsoid is not used: nephele's Earth is the sphere of kEarthRadiusKm, the
// satellite satHeightKm above it and the scan angles as the file states them
// (docs/geostationary.md).
//
// For a NetCDF grid mapping, the attributes GDAL would default when missing are reported in
// noSubLon, noHeight and noSweep (what is missing, for the message; empty when stated): GDAL
// takes lon_0 0, Meteosat's h of 35,785,831 m and sweep y without a word. Throws Error (naming
// the file) for a fixed grid that cannot be one: x and y steps that differ, rows running north
// or columns west, x/y variables without units, or a limb under 1 or over 100,000 pixels from
// the centre (scan angles not in radians, a missing scale_factor).
struct GeostationaryView {
    double subLonDeg = 0, satHeightKm = 0;
    double diskCx = 0, diskCy = 0, diskRadiusPx = 0;  // pixels
    double scanAnglePerPixel = 0;                     // radians
    bool sweepX = false;                              // +sweep=x (GOES-R)
    std::string source;                               // for the report: "+proj=geos in the file"
    std::string noSubLon, noHeight, noSweep;          // NetCDF: an attribute GDAL defaulted
};
std::optional<GeostationaryView> geostationaryFromFile(const std::string& gdalName);

}  // namespace nephele
