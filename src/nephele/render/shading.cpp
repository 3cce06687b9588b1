#include "nephele/render/shading.h"

#include "nephele/core/synthesis.h"
#include "nephele/render/atmosphere.h"
#include "nephele/util/error.h"
#include "nephele/util/interrupt.h"
#include "nephele/util/limits.h"

#include <algorithm>
#include <numbers>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

namespace {

constexpr float kPiF = std::numbers::pi_v<float>;

}  // namespace

float phaseHG(float cosTheta, float g) {
    float denom = 1.0f + g * g - 2.0f * g * cosTheta;
    return (1.0f - g * g) / (4.0f * kPiF * denom * std::sqrt(denom));
}

ColumnScattering::ColumnScattering(float hgG, float singleAlbedo, float sunMu0) {
    const float f = hgG * hgG;
    scale = 1.0f - singleAlbedo * f;
    albedo = scale > 0 ? (1.0f - f) * singleAlbedo / scale : 0.0f;
    g = hgG / (1.0f + hgG);
    // The constants of the non-conservative solution, once per render rather than once a step.
    const double w = albedo, gg = g;
    kFree_ = std::sqrt(3 * (1 - w) * (1 - w * gg));
    setSun(sunMu0);
}

void ColumnScattering::setSun(float sunMu0) {
    mu0 = std::clamp(sunMu0, 1e-3f, 1.0f);
    if (albedo > kConservativeAlbedo) return;  // the conservative solution takes mu0 as it is (moments)
    const double w = albedo, gg = g, m = mu0;
    k_ = kFree_;
    if (std::abs(k_ * m - 1) < 1e-4) k_ *= 1 + 2e-4;  // the particular solution's resonance
    p_ = k_ / (1 - w * gg);
    beta_ = 0.75 * w * m * (1 + 3 * (1 - w) * gg * m * m) / (1 - k_ * k_ * m * m);
    alpha_ = -m * (1 - w * gg) * beta_ - 0.75 * w * gg * m * m;
}

void ColumnScattering::moments(float t, float tc, float beam, float& I0, float& I1) const {
    // I1' = 3 (1 - w) I0 - 3/4 w e, I0' = (1 - w g) I1 + 3/4 w g mu0 e, e = exp(-t / mu0),
    // with I0 - 2/3 I1 = 0 at the top (t = 0) and I0 + 2/3 I1 = 0 at the bottom (t = tc); the
    // caller's beam is e at t (0 <= t <= tc).
    if (albedo > kConservativeAlbedo) {
        // Conservative: I1 = b e + A, I0 = -b mu0 e + (1 - g) A t + B (float: once a march step).
        const float T = std::max(0.0f, tc), x = std::clamp(t, 0.0f, T), m = mu0;
        conservativeMoments(x, T, beam, std::exp(-T / m), m, 0.75f * albedo * m, g, I0, I1);
        return;
    }
    const double m = mu0, T = std::max(0.0f, tc), x = std::clamp(t, 0.0f, tc);
    const double e = beam, eBottom = std::exp(-T / m);
    const double k = k_, P = p_, beta = beta_, alpha = alpha_;
    // Homogeneous part D exp(-k (T - t)) + C exp(-k t): every exponential at most 1.
    const double E = std::exp(-k * T), lo = 1 - 2 * P / 3, hi = 1 + 2 * P / 3;
    const double r1 = 2.0 / 3.0 * beta - alpha, r2 = -(alpha + 2.0 / 3.0 * beta) * eBottom;
    // D E lo + C hi = r1; D hi + C E lo = r2.
    const double det = E * lo * E * lo - hi * hi;
    const double D = (r1 * E * lo - r2 * hi) / det, C = (E * lo * r2 - hi * r1) / det;
    const double up = std::exp(-k * (T - x)), down = std::exp(-k * x);
    I0 = float(D * up + C * down + alpha * e);
    I1 = float(P * (D * up - C * down) + beta * e);
}

Vec3 meanColour(const RgbImage& image) {
    double sum[3] = {0, 0, 0};
    for (size_t i = 0; i < image.rgb.size(); ++i) sum[i % 3] += image.rgb[i];
    const size_t texels = std::max<size_t>(1, image.rgb.size() / 3);
    return {float(sum[0] / texels), float(sum[1] / texels), float(sum[2] / texels)};
}

float viewFootprintKm(const Camera& c, Vec3 lo, Vec3 hi) {
    if (c.height <= 0) return 0.0f;
    if (c.projection == Projection::orthographic) return 2.0f * c.halfHeight / float(c.height);
    float d2 = 0;
    for (int a = 0; a < 3; ++a) {
        const float d = std::max({lo[a] - c.eye[a], 0.0f, c.eye[a] - hi[a]});
        d2 += d * d;
    }
    return std::sqrt(d2) * 2.0f * c.tanHalfFovY / float(c.height);
}

float cloudTopKm(const CloudModel& model) {
    float top = 0;
    for (const Metaball& m : model.metaballs) top = std::max(top, m.center[2] + model.verticalScale * m.radius);
    return float(top * model.pixelSizeKm);
}

Camera renderCamera(const CloudModel& model, const RenderOptions& o) {
    const float topKm = std::max(cloudTopKm(model), 0.1f);
    const FieldExtent extent{float(model.width * model.pixelSizeKm), float(model.height * model.pixelSizeKm)};
    switch (o.view) {
        case View::satellite:
            return makeSatelliteCamera(extent, o.width > 0 ? o.width : model.width,
                                       o.height > 0 ? o.height : model.height, topKm);
        case View::oblique:
            return makeObliqueCamera(extent, topKm, o.obliqueElevationDeg, o.obliqueAzimuthDeg, o.fovDeg, o.width,
                                     o.height);
        case View::globe:
            return makeGlobeCamera({o.globe.eyeLatDeg, o.globe.eyeLonDeg}, o.globe.altitudeKm, o.fovDeg,
                                   o.width > 0 ? o.width : 1024, o.height > 0 ? o.height : 1024);
        case View::lookAt:
            break;
    }
    return makeLookAtCamera(o.eye, o.target, o.fovDeg, o.width, o.height);
}

const CloudModel& verticallyExaggerated(const CloudModel& model, float factor, CloudModel& scaled) {
    if (!(factor > 0)) throw Error(fmt::format("vertical exaggeration must be > 0, got {}", factor));
    if (factor == 1.0f) return model;
    scaled = model;
    scaled.verticalScale *= factor;
    for (Metaball& m : scaled.metaballs) m.center[2] *= factor;
    return scaled;
}

void requireImageMemory(const Camera& camera) {
    // Linear radiance, then 8-bit or half-float pixels for the file.
    requireMemory(fmt::format("a {} x {} image", camera.width, camera.height),
                  uint64_t(camera.width) * uint64_t(camera.height) * 20);
}

Vec3 sunlightColour(const RenderOptions& o) {
    if (!o.sunlightThroughAir) return {1, 1, 1};
    const TransmittanceTable& air = earthTransmittance();
    const Vec3 overhead = air.at(1.0f, 1.0f), here = air.at(1.0f, std::sin(o.sunElevationDeg * kPiF / 180.0f));
    return {here.x / overhead.x, here.y / overhead.y, here.z / overhead.z};
}

Vec3 skyLight(float muSun, bool throughAir) {
    constexpr float kMuLow = 0.035f, kMuDark = -0.105f;  // 2 degrees above, 6 below the horizon
    const float twilight = std::clamp((muSun - kMuDark) / (kMuLow - kMuDark), 0.0f, 1.0f);
    if (!throughAir) return kSkyColour * twilight;
    const TransmittanceTable& air = earthTransmittance();
    const float mu = std::max(muSun, kMuLow);
    static const Vec3 T1 = air.at(1.0f, 1.0f);  // an overhead sun's, once (the globe asks at every step)
    const Vec3 T = air.at(1.0f, mu);
    return Vec3{kSkyColour.x * (1 - T.x) / (1 - T1.x), kSkyColour.y * (1 - T.y) / (1 - T1.y),
                kSkyColour.z * (1 - T.z) / (1 - T1.z)} *
           (mu * twilight);
}

Vec3 skylightColour(const RenderOptions& o) {
    if (!o.sunlightThroughAir) return kSkyColour;  // no air: a constant sky light, whatever the sun
    return skyLight(std::sin(o.sunElevationDeg * kPiF / 180.0f), true);
}

RgbImage traceImage(const Camera& cam, const std::function<Vec3(const Ray&)>& shadeRay) {
    RgbImage img{cam.width, cam.height, std::vector<float>(size_t(cam.width) * size_t(cam.height) * 3, 0.0f)};
    tbb::parallel_for(0, cam.height, [&](int y) {
        if (interrupted()) return;  // finish quickly; throw below
        for (int x = 0; x < cam.width; ++x) {
            const Vec3 L = shadeRay(generateRay(cam, float(x) + 0.5f, float(y) + 0.5f));
            float* p = &img.rgb[(size_t(y) * size_t(cam.width) + size_t(x)) * 3];
            p[0] = L.x;
            p[1] = L.y;
            p[2] = L.z;
        }
    });
    checkInterrupt();
    return img;
}

}  // namespace nephele
