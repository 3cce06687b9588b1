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

namespace {

// The satellite frame: x from the Earth's centre toward the satellite (the sub-satellite
// point), y east, z north.
void toSatelliteFrame(const MapProjection& g, const double p[3], double q[3]) {
    const double c = std::cos(g.subLonDeg * kDeg), s = std::sin(g.subLonDeg * kDeg);
    q[0] = c * p[0] + s * p[1];
    q[1] = -s * p[0] + c * p[1];
    q[2] = p[2];
}
void fromSatelliteFrame(const MapProjection& g, const double q[3], double p[3]) {
    const double c = std::cos(g.subLonDeg * kDeg), s = std::sin(g.subLonDeg * kDeg);
    p[0] = c * q[0] - s * q[1];
    p[1] = s * q[0] + c * q[1];
    p[2] = q[2];
}

}  // namespace

double geoScanAnglePerPixel(const MapProjection& g) {
    return std::asin(kEarthRadiusKm / (kEarthRadiusKm + g.satHeightKm)) / g.diskRadiusPx;
}

double geoPixelSizeKm(const MapProjection& g) { return g.satHeightKm * geoScanAnglePerPixel(g); }

Vec3 geoSatellitePosition(const MapProjection& g) {
    return ecefFromLatLon({0.0, g.subLonDeg}, kEarthRadiusKm + g.satHeightKm);
}

bool geoPixelFromPoint(const MapProjection& g, const double p[3], double& x, double& y) {
    double q[3];
    toSatelliteFrame(g, p, q);
    const double H = kEarthRadiusKm + g.satHeightKm;
    // Hidden: the satellite below the horizon of p, (S - p) . p <= 0.
    if ((H - q[0]) * q[0] - q[1] * q[1] - q[2] * q[2] <= 0) return false;
    // PROJ's geos forward: sweep y, x = atan(dy / dx) and y = atan(dz / hypot(dy, dx)); sweep x,
    // x = atan(dy / hypot(dz, dx)) and y = atan(dz / dx).
    const double dx = H - q[0];
    const double ax = g.sweepX ? std::atan(q[1] / std::hypot(q[2], dx)) : std::atan(q[1] / dx);
    const double ay = g.sweepX ? std::atan(q[2] / dx) : std::atan(q[2] / std::hypot(q[1], dx));
    const double a = geoScanAnglePerPixel(g);
    x = g.diskCx + ax / a;
    y = g.diskCy - ay / a;
    return true;
}

bool geoPointFromPixel(const MapProjection& g, double x, double y, double heightKm, double p[3]) {
    const double a = geoScanAnglePerPixel(g);
    const double ax = (x - g.diskCx) * a, ay = (g.diskCy - y) * a;
    // The ray's direction in the satellite frame (toward the Earth), from the forward formulas.
    double d[3] = {-1.0, g.sweepX ? std::tan(ax) / std::cos(ay) : std::tan(ax),
                   g.sweepX ? std::tan(ay) : std::tan(ay) / std::cos(ax)};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (double& v : d) v /= n;
    const double H = kEarthRadiusKm + g.satHeightKm, r = kEarthRadiusKm + heightKm;
    // |S + t d|^2 = r^2 with S = (H, 0, 0): t^2 + 2 t H d0 + H^2 - r^2 = 0, the nearer root.
    const double b = H * d[0], c = H * H - r * r, disc = b * b - c;
    if (disc < 0) return false;
    const double t = -b - std::sqrt(disc);
    const double q[3] = {H + t * d[0], t * d[1], t * d[2]};
    fromSatelliteFrame(g, q, p);
    return true;
}

double geoCosZenith(const MapProjection& g, double x, double y) {
    double p[3];
    if (!geoPointFromPixel(g, x, y, 0.0, p)) return 0.0;
    const Vec3 s = geoSatellitePosition(g);
    const double v[3] = {s.x - p[0], s.y - p[1], s.z - p[2]};
    const double nv = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    return std::max(0.0, (v[0] * p[0] + v[1] * p[1] + v[2] * p[2]) / (nv * kEarthRadiusKm));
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
