// map_sector.h: a map of a satellite's disk (an equidistant-cylindrical sector, as GeoIPS's
// "static" sectors are) resampled back into the satellite's own fixed grid, so that it is
// fitted along the satellite's lines of sight as a native disk is (docs/geostationary.md).
#pragma once

#include "nephele/core/geo.h"
#include "nephele/core/image.h"
#include "nephele/io/image_io.h"

#include <array>
#include <vector>

namespace nephele {

// The fixed grid a map of bounds (west, south, east, north, degrees; longitude west to east
// from the left edge, latitude north to south from the top, uniform) resamples into: the
// satellite of base (sub-satellite longitude, height, sweep), the disk whole and centred in a
// square image, its pixel at the sub-satellite point as large as the map's pixel along the
// equator (2 pi R (east - west) / 360 / mapWidth).
MapProjection fixedGridForMap(const MapProjection& base, int mapWidth, const std::array<double, 4>& bounds);
// The image size of that grid (square).
int fixedGridSize(const MapProjection& grid);

// For each pixel of the fixed grid, where its line of sight meets the ground in the map (map
// pixel coordinates, pixel centres at i + 0.5); NaN off the Earth or outside the map.
struct SectorLookup {
    int width = 0, height = 0;  // the fixed grid's
    std::vector<float> mapX, mapY;
};
SectorLookup sectorLookup(const MapProjection& grid, int mapWidth, int mapHeight, const std::array<double, 4>& bounds);

// The map resampled through lookup: bilinear between the four valid pixels around each point,
// the nearest valid pixel where some of them are masked, invalid where the nearest is or the
// point is off the map. nearest: the nearest pixel only (masks, whose values are codes).
Image resampleSector(const Image& map, const SectorLookup& lookup, bool nearest = false);
PhysicalBand resampleSector(const PhysicalBand& map, const SectorLookup& lookup);

// Checks WEST,SOUTH,EAST,NORTH in degrees (finite, west < east <= west + 360, -90 <= south <
// north <= 90); throws UsageError naming what.
void checkMapBounds(const std::array<double, 4>& bounds, const char* what);

}  // namespace nephele
