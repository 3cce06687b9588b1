#include "nephele/render/camera.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace nephele {

namespace {

constexpr float kPiF = std::numbers::pi_v<float>;
constexpr float kDegToRad = kPiF / 180.0f;

// Compass direction (azimuth clockwise from north) as a horizontal unit vector.
Vec3 horizontal(float azimuthDeg) {
    float a = azimuthDeg * kDegToRad;
    return {std::sin(a), -std::cos(a), 0.0f};
}

}  // namespace

Ray generateRay(const Camera& c, float px, float py) {
    float u = 2.0f * px / float(c.width) - 1.0f;   // -1 left, +1 right
    float v = 1.0f - 2.0f * py / float(c.height);  // +1 top, -1 bottom
    if (c.projection == Projection::orthographic)
        return {c.eye + c.right * (u * c.halfWidth) + c.up * (v * c.halfHeight), c.forward};
    float aspect = float(c.width) / float(c.height);
    Vec3 d = c.forward + c.right * (u * c.tanHalfFovY * aspect) + c.up * (v * c.tanHalfFovY);
    return {c.eye, normalize(d)};
}

Camera makeSatelliteCamera(FieldExtent field, int width, int height, float topKm) {
    Camera c;
    c.projection = Projection::orthographic;
    c.width = width;
    c.height = height;
    float W = field.widthKm, H = field.heightKm;
    c.eye = {W / 2, H / 2, topKm + 1.0f};
    c.forward = {0, 0, -1};
    c.right = {1, 0, 0};
    c.up = {0, -1, 0};  // image rows grow with y
    c.halfWidth = W / 2;
    c.halfHeight = H / 2;
    return c;
}

Camera makeLookAtCamera(Vec3 eye, Vec3 target, float fovYDeg, int width, int height) {
    Camera c;
    c.projection = Projection::perspective;
    c.width = width;
    c.height = height;
    c.eye = eye;
    c.forward = normalize(target - eye);
    // World frame is left-handed (x east, y south, z up): right = up x forward.
    Vec3 worldUp{0, 0, 1};
    if (std::abs(dot(c.forward, worldUp)) > 0.999f) worldUp = {0, -1, 0};  // looking straight down: north up
    c.right = normalize(cross(worldUp, c.forward));
    c.up = cross(c.forward, c.right);
    c.tanHalfFovY = std::tan(0.5f * fovYDeg * kDegToRad);
    return c;
}

Camera makeObliqueCamera(FieldExtent field, float topKm, float elevationDeg, float azimuthDeg, float fovYDeg, int width,
                         int height) {
    float W = field.widthKm, H = field.heightKm;
    Vec3 target{W / 2, H / 2, topKm / 2};
    float el = elevationDeg * kDegToRad;
    Vec3 toEye = horizontal(azimuthDeg) * std::cos(el) + Vec3{0, 0, std::sin(el)};
    std::array<Vec3, 8> corners;
    for (int i = 0; i < 8; ++i) corners[size_t(i)] = {i & 1 ? W : 0.0f, i & 2 ? H : 0.0f, i & 4 ? topKm : 0.0f};
    // The nearest distance that keeps every corner of the extent within the frame (5% margin).
    auto fits = [&](float d) {
        Camera c = makeLookAtCamera(target + toEye * d, target, fovYDeg, width, height);
        float aspect = float(width) / float(height);
        for (Vec3 p : corners) {
            Vec3 q = p - c.eye;
            float z = dot(q, c.forward);
            if (z <= 0) return false;
            float x = dot(q, c.right) / (z * c.tanHalfFovY * aspect), y = dot(q, c.up) / (z * c.tanHalfFovY);
            if (std::abs(x) > 0.95f || std::abs(y) > 0.95f) return false;
        }
        return true;
    };
    float lo = 0.0f, hi = std::max(W, H) + topKm;
    while (!fits(hi)) hi *= 2;
    for (int it = 0; it < 40; ++it) {
        float mid = 0.5f * (lo + hi);
        (fits(mid) ? hi : lo) = mid;
    }
    return makeLookAtCamera(target + toEye * hi, target, fovYDeg, width, height);
}

Vec3 sunDirection(float azimuthDeg, float elevationDeg) {
    float el = elevationDeg * kDegToRad;
    return horizontal(azimuthDeg) * std::cos(el) + Vec3{0, 0, std::sin(el)};
}

Camera makeGlobeCamera(LatLon eye, double altitudeKm, float fovDeg, int width, int height) {
    Camera c;
    c.projection = Projection::perspective;
    c.width = width;
    c.height = height;
    c.eye = ecefFromLatLon(eye, kEarthRadiusKm + altitudeKm);
    c.forward = normalize(-c.eye);
    Vec3 north{0, 0, 1};
    if (std::abs(dot(c.forward, north)) > 0.999f) north = {-1, 0, 0};  // over a pole: 180 E up
    c.right = normalize(cross(c.forward, north));
    c.up = cross(c.right, c.forward);
    float fov = fovDeg;
    if (!(fov > 0)) {
        // The whole disk and the limb's glow, with a margin, in the shorter image side.
        const double edge = std::asin(std::min(1.0, (kEarthRadiusKm + 80.0) / (kEarthRadiusKm + altitudeKm)));
        fov = float(2.0 * edge * 1.06 * 180.0 / double(kPiF));
        if (width < height)
            fov = float(2.0 * std::atan(std::tan(0.5 * fov * double(kPiF) / 180.0) * height / width) * 180.0 /
                        double(kPiF));
        fov = std::min(fov, 150.0f);
    }
    c.tanHalfFovY = std::tan(0.5f * fov * kPiF / 180.0f);
    return c;
}

}  // namespace nephele
