#include "nephele/core/geo.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <fmt/format.h>

namespace nephele {

namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
}  // namespace

Vec3 ecefFromLatLon(LatLon p, double r) {
    const double lat = p.latDeg * kDeg, lon = p.lonDeg * kDeg;
    return {float(r * std::cos(lat) * std::cos(lon)), float(r * std::cos(lat) * std::sin(lon)),
            float(r * std::sin(lat))};
}

LatLon latLonFromEcef(Vec3 p) {
    const double r = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    return {std::asin(std::clamp(double(p.z) / r, -1.0, 1.0)) / kDeg, std::atan2(double(p.y), double(p.x)) / kDeg};
}

Vec3 sunFromSubsolar(LatLon p) { return ecefFromLatLon(p, 1.0); }

LatLon latLonFromMap(const MapProjection& projection, int width, int height, double x, double y) {
    return {90.0 - 180.0 * y / height, projection.lonWestDeg + 360.0 * x / width};
}

void mapFromLatLon(const MapProjection& projection, int width, int height, LatLon p, double& x, double& y) {
    double u = (p.lonDeg - projection.lonWestDeg) / 360.0;
    u -= std::floor(u);
    x = u * width;
    y = (90.0 - p.latDeg) / 180.0 * height;
}

double mapPixelSizeKm(int width) { return 2.0 * kPi * kEarthRadiusKm / width; }

void footprintExtentKm(int width, int height, double y, double radiusPx, double& eastWestKm, double& northSouthKm) {
    const double lat = (90.0 - 180.0 * y / height) * kDeg;
    northSouthKm = 2.0 * radiusPx * mapPixelSizeKm(width);
    eastWestKm = northSouthKm * std::cos(lat);
}

LatLon parseLatLon(const std::string& text, const std::string& what) {
    double lat = 0, lon = 0;
    char tail = 0;
    if (std::sscanf(text.c_str(), "%lf,%lf%c", &lat, &lon, &tail) != 2 || !std::isfinite(lat) || !std::isfinite(lon) ||
        std::abs(lat) > 90 || std::abs(lon) > 720)
        throw Error(fmt::format("{} must be LAT,LON in degrees (-90 <= LAT <= 90), got '{}'", what, text));
    return {lat, lon};
}

double greatCircleKm(LatLon p, LatLon q) {
    const double d2r = std::numbers::pi / 180.0;
    const double lat0 = p.latDeg, lon0 = p.lonDeg, lat1 = q.latDeg, lon1 = q.lonDeg;
    double dlat = (lat1 - lat0) * d2r, dlon = (lon1 - lon0) * d2r;
    double a = std::sin(dlat / 2) * std::sin(dlat / 2) +
               std::cos(lat0 * d2r) * std::cos(lat1 * d2r) * std::sin(dlon / 2) * std::sin(dlon / 2);
    return 2 * kEarthRadiusKm * std::asin(std::min(1.0, std::sqrt(a)));
}

}  // namespace nephele
