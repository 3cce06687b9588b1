// geo.h: the Earth as a sphere: latitude and longitude, Earth-centred coordinates, and the
// map projections a model can have (MapProjection).
#pragma once

#include "nephele/util/vec3.h"

#include <string>

namespace nephele {

inline constexpr double kEarthRadiusKm = 6371.0;  // mean radius (IUGG)

struct LatLon {
    double latDeg = 0, lonDeg = 0;
};

// How the image maps onto the Earth. planar: a flat field, x east and y south (regional images).
// equirectangular: a whole-Earth map, 2:1, longitude lonWest .. lonWest + 360 from left to
// right and latitude 90 .. -90 from top to bottom; x wraps around (the date line, or wherever
// the map's edges are), and the renderer puts metaballs on the sphere (docs/globe.md).
struct MapProjection {
    enum class Kind { planar, equirectangular };
    Kind kind = Kind::planar;
    double lonWestDeg = -180;  // longitude of the map's left edge (equirectangular)
    bool wraps() const { return kind == Kind::equirectangular; }
    bool operator==(const MapProjection&) const = default;
};

// Great-circle distance between a and b on the sphere of radius kEarthRadiusKm (haversine).
double greatCircleKm(LatLon a, LatLon b);

// Earth-centred, Earth-fixed frame (km): x toward (0 N, 0 E), y toward (0 N, 90 E), z north.
Vec3 ecefFromLatLon(LatLon p, double radiusKm);
LatLon latLonFromEcef(Vec3 p);
// The unit vector toward the sun at infinity whose sub-solar point is p.
Vec3 sunFromSubsolar(LatLon p);

// Equirectangular map of width x height pixels (pixel coordinates, (0,0) the top-left corner).
LatLon latLonFromMap(const MapProjection& projection, int width, int height, double x, double y);
// Pixel coordinates of p; x in [0, width).
void mapFromLatLon(const MapProjection& projection, int width, int height, LatLon p, double& x, double& y);
// Ground size of a map pixel along the meridian (and along the equator), km: 2 pi R / width.
double mapPixelSizeKm(int width);
// Ground extent (km) east-west and north-south of a footprint of radius R pixels at row y:
// 2 R px cos(lat) and 2 R px. Footprints are round in the map, so they narrow toward the poles.
void footprintExtentKm(int width, int height, double y, double radiusPx, double& eastWestKm, double& northSouthKm);

// Parses "LAT,LON" in degrees (|lat| <= 90); throws Error naming what.
LatLon parseLatLon(const std::string& text, const std::string& what);

}  // namespace nephele
