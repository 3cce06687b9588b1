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

std::optional<LatLon> latLonOfPixel(const MapProjection& projection, int width, int height, double x, double y) {
    if (projection.isGeostationary()) {
        double p[3];
        if (!geoPointFromPixel(projection, x, y, 0.0, p)) return std::nullopt;
        return latLonFromEcef({float(p[0]), float(p[1]), float(p[2])});
    }
    if (projection.wraps()) return latLonFromMap(projection, width, height, x, y);
    return std::nullopt;
}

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

// The satellite's distance from the Earth's centre: its height above the equator of WGS84.
double satelliteDistance(const MapProjection& g) { return kWgs84EquatorialKm + g.satHeightKm; }

// The surface heightKm above WGS84: the ellipsoid of semi-axes a + h and b + h (within 0.05 km of
// the geodetic height for clouds), on which a point is named by its normal's (geodetic) latitude.
void ellipsoidPoint(double latDeg, double lonDeg, double heightKm, double q[3]) {
    const double A = kWgs84EquatorialKm + heightKm, B = kWgs84PolarKm + heightKm;
    const double lat = latDeg * kDeg, lon = lonDeg * kDeg;
    const double c = std::cos(lat), s = std::sin(lat), n = std::sqrt(A * A * c * c + B * B * s * s);
    q[0] = A * A * c / n * std::cos(lon);
    q[1] = A * A * c / n * std::sin(lon);
    q[2] = B * B * s / n;
}

// The real point of nephele's sphere point p: the point of the same latitude, longitude and
// height on WGS84, in the satellite frame (longitude from lon_0); its height in heightKm.
void realPoint(const MapProjection& g, const double p[3], double q[3], double& heightKm) {
    const double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    const double lat = std::asin(std::clamp(p[2] / r, -1.0, 1.0)) / kDeg, lon = std::atan2(p[1], p[0]) / kDeg;
    heightKm = r - kEarthRadiusKm;
    ellipsoidPoint(lat, lon - g.subLonDeg, heightKm, q);
}

// nephele's sphere point of the same latitude, longitude and height.
void spherePoint(double latDeg, double lonDeg, double heightKm, double p[3]) {
    const double r = kEarthRadiusKm + heightKm, lat = latDeg * kDeg, lon = lonDeg * kDeg;
    p[0] = r * std::cos(lat) * std::cos(lon);
    p[1] = r * std::cos(lat) * std::sin(lon);
    p[2] = r * std::sin(lat);
}

// The point on the satellite's ray through pixel (x, y) at heightKm above WGS84 (nearer the
// satellite), in the satellite frame (x toward the satellite, y east, z north); false where the
// ray misses that surface.
bool rayPoint(const MapProjection& g, double x, double y, double heightKm, double q[3]) {
    const double a = geoScanAnglePerPixel(g);
    const double ax = (x - g.diskCx) * a, ay = (g.diskCy - y) * a;
    // The ray's direction in the satellite frame (toward the Earth), from PROJ's forward formulas.
    double d[3] = {-1.0, g.sweepX ? std::tan(ax) / std::cos(ay) : std::tan(ax),
                   g.sweepX ? std::tan(ay) : std::tan(ay) / std::cos(ax)};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (double& v : d) v /= n;
    const double D = satelliteDistance(g);
    const double A2 = std::pow(kWgs84EquatorialKm + heightKm, 2), B2 = std::pow(kWgs84PolarKm + heightKm, 2);
    // ((D + t d0)^2 + (t d1)^2) / A^2 + (t d2)^2 / B^2 = 1, the nearer root.
    const double qa = (d[0] * d[0] + d[1] * d[1]) / A2 + d[2] * d[2] / B2, qb = D * d[0] / A2, qc = D * D / A2 - 1;
    const double disc = qb * qb - qa * qc;
    if (disc < 0) return false;
    const double t = (-qb - std::sqrt(disc)) / qa;
    q[0] = D + t * d[0], q[1] = t * d[1], q[2] = t * d[2];
    return true;
}

// Latitude (geodetic) and longitude of q in the satellite frame on the surface heightKm above WGS84.
LatLon ellipsoidLatLon(const MapProjection& g, const double q[3], double heightKm) {
    const double A = kWgs84EquatorialKm + heightKm, B = kWgs84PolarKm + heightKm;
    return {std::atan2(q[2] * A * A / (B * B), std::hypot(q[0], q[1])) / kDeg,
            g.subLonDeg + std::atan2(q[1], q[0]) / kDeg};
}

}  // namespace

double geoLimbScanAngle(double satHeightKm) {
    return std::asin(kWgs84EquatorialKm / (kWgs84EquatorialKm + satHeightKm));
}

double geoScanAnglePerPixel(const MapProjection& g) { return geoLimbScanAngle(g.satHeightKm) / g.diskRadiusPx; }

double geoPixelSizeKm(const MapProjection& g) { return g.satHeightKm * geoScanAnglePerPixel(g); }

Vec3 geoSatellitePosition(const MapProjection& g) {
    return ecefFromLatLon({0.0, g.subLonDeg}, kEarthRadiusKm + g.satHeightKm);
}

bool geoPixelFromPoint(const MapProjection& g, const double p[3], double& x, double& y, double* cosZenith) {
    double q[3], h = 0;
    realPoint(g, p, q, h);
    const double D = satelliteDistance(g);
    // Hidden: the satellite below the horizon of q, (S - q) . normal <= 0 (PROJ's geos test).
    const double A2 = std::pow(kWgs84EquatorialKm + h, 2), B2 = std::pow(kWgs84PolarKm + h, 2);
    if ((D - q[0]) * q[0] / A2 - q[1] * q[1] / A2 - q[2] * q[2] / B2 <= 0) return false;
    // PROJ's geos forward: sweep y, x = atan(dy / dx) and y = atan(dz / hypot(dy, dx)); sweep x,
    // x = atan(dy / hypot(dz, dx)) and y = atan(dz / dx).
    const double dx = D - q[0];
    const double ax = g.sweepX ? std::atan(q[1] / std::hypot(q[2], dx)) : std::atan(q[1] / dx);
    const double ay = g.sweepX ? std::atan(q[2] / dx) : std::atan(q[2] / std::hypot(q[1], dx));
    const double a = geoScanAnglePerPixel(g);
    x = g.diskCx + ax / a;
    y = g.diskCy - ay / a;
    if (cosZenith) {
        const double n[3] = {q[0] / A2, q[1] / A2, q[2] / B2};
        const double v[3] = {dx, -q[1], -q[2]};
        *cosZenith = (v[0] * n[0] + v[1] * n[1] + v[2] * n[2]) / (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) *
                                                                  std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]));
    }
    return true;
}

bool geoPointFromPixel(const MapProjection& g, double x, double y, double heightKm, double p[3]) {
    double q[3];
    if (!rayPoint(g, x, y, heightKm, q)) return false;
    const LatLon ll = ellipsoidLatLon(g, q, heightKm);
    spherePoint(ll.latDeg, ll.lonDeg, heightKm, p);
    return true;
}

double geoCosZenith(const MapProjection& g, double x, double y) {
    double q[3];
    if (!rayPoint(g, x, y, 0.0, q)) return 0.0;
    // The ellipsoid's normal at q and the way to the satellite, in the satellite frame.
    const double a2 = kWgs84EquatorialKm * kWgs84EquatorialKm, b2 = kWgs84PolarKm * kWgs84PolarKm;
    const double nrm[3] = {q[0] / a2, q[1] / a2, q[2] / b2};
    const double v[3] = {satelliteDistance(g) - q[0], -q[1], -q[2]};
    const double nn = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    const double nv = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    return std::max(0.0, (v[0] * nrm[0] + v[1] * nrm[1] + v[2] * nrm[2]) / (nn * nv));
}

double geoRangeKm(const MapProjection& g, const double p[3]) {
    double q[3], h = 0;
    realPoint(g, p, q, h);
    return std::sqrt(std::pow(satelliteDistance(g) - q[0], 2) + q[1] * q[1] + q[2] * q[2]);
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
