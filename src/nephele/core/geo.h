// geo.h: the Earth as a sphere: latitude and longitude, Earth-centred coordinates, and the
// map projections a model can have (MapProjection).
#pragma once

#include "nephele/util/vec3.h"

#include <optional>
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
// geostationary: a satellite's own full disk (docs/geostationary.md). The satellite is
// satHeightKm above the equator at subLonDeg; the image is its fixed grid, uniform in scan angle
// (PROJ's +proj=geos: sweep y as Meteosat, Himawari and GK-2A scan, or sweep x as GOES-R's ABI
// does), with the Earth's disk centred at (diskCx, diskCy) pixels and
// its limb diskRadiusPx from there. A model in this frame lives in the disk's pixels: a
// metaball's column is its pixel's line of sight, its height the height above the sphere along
// that ray (so each lands on the sphere where the satellite saw it: the parallax correction).
struct MapProjection {
    enum class Kind { planar, equirectangular, geostationary };
    Kind kind = Kind::planar;
    double lonWestDeg = -180;                     // longitude of the map's left edge (equirectangular)
    double subLonDeg = 0, satHeightKm = 35786.0;  // geostationary: the satellite
    double diskCx = 0, diskCy = 0, diskRadiusPx = 0;
    bool sweepX = false;  // geostationary: the sweep angle axis is x (GOES-R), else y
    bool wraps() const { return kind == Kind::equirectangular; }
    bool isGeostationary() const { return kind == Kind::geostationary; }
    bool onSphere() const { return kind != Kind::planar; }  // the globe view can show it
    bool operator==(const MapProjection&) const = default;
};

inline constexpr double kGeostationaryHeightKm = 35786.0;
// WGS84's semi-axes (km): the Earth a satellite sees. The fixed grid below is on it, and its
// points are put on nephele's sphere at their geodetic latitude and longitude (where maps,
// such as the Blue Marble, have them) and their height.
inline constexpr double kWgs84EquatorialKm = 6378.137;
inline constexpr double kWgs84PolarKm = 6356.752314245;

// The geostationary fixed grid (projection.kind == geostationary), PROJ's +proj=geos on WGS84
// with the satellite satHeightKm above the equator (a + h from the centre); scan angles in
// radians. A point of nephele's sphere stands for the point of the same geodetic latitude,
// longitude and height on WGS84 (heights above the ellipsoid of semi-axes a + h, b + h).
// The scan angle of one pixel: the equatorial limb's, asin(a / (a + h)), over the disk's radius.
double geoScanAnglePerPixel(const MapProjection& projection);
double geoLimbScanAngle(double satHeightKm);  // asin(a / (a + h))
// Ground size of a pixel at the sub-satellite point, km (h x the scan angle per pixel): the
// model's pixel_size_km; heights and radii in pixels are in these units everywhere.
double geoPixelSizeKm(const MapProjection& projection);
// The satellite's position on nephele's sphere: satHeightKm above its equator at subLonDeg
// (where a camera sees the sphere as the satellite sees the Earth), km.
Vec3 geoSatellitePosition(const MapProjection& projection);
// The distance from the satellite to the real point of nephele's sphere point p, km.
double geoRangeKm(const MapProjection& projection, const double p[3]);
// The pixel (x, y) where the satellite sees the Earth-centred point p (km); false where p is
// hidden from it (the satellite below p's horizon). cosZenith: the cosine of the satellite's
// zenith angle at p (the ellipsoid's normal there).
bool geoPixelFromPoint(const MapProjection& projection, const double p[3], double& x, double& y,
                       double* cosZenith = nullptr);
// The point at heightKm above the sphere on the line of sight of pixel (x, y), nearest to the
// satellite; false where the ray misses that sphere.
bool geoPointFromPixel(const MapProjection& projection, double x, double y, double heightKm, double p[3]);
// The cosine of the satellite's zenith angle seen from the ground point of pixel (x, y) (the
// ellipsoid's normal there); 0 off the disk. A layer dh thick is dh / cos long along the line of sight.
double geoCosZenith(const MapProjection& projection, double x, double y);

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

// The latitude and longitude of the point (x, y) (pixels; a pixel's centre is + 0.5) of a
// width x height image in projection: on a geostationary disk where that line of sight meets the
// ground (none off the disk), on an equirectangular map latLonFromMap; none for a planar image.
std::optional<LatLon> latLonOfPixel(const MapProjection& projection, int width, int height, double x, double y);
// Ground extent (km) east-west and north-south of a footprint of radius R pixels at row y:
// 2 R px cos(lat) and 2 R px. Footprints are round in the map, so they narrow toward the poles.
void footprintExtentKm(int width, int height, double y, double radiusPx, double& eastWestKm, double& northSouthKm);

// Parses "LAT,LON" in degrees (|lat| <= 90); throws Error naming what.
LatLon parseLatLon(const std::string& text, const std::string& what);

}  // namespace nephele
