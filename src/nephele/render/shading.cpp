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

Vec3 meanColour(const RgbImage& image) {
    double sum[3] = {0, 0, 0};
    for (size_t i = 0; i < image.rgb.size(); ++i) sum[i % 3] += image.rgb[i];
    const size_t texels = std::max<size_t>(1, image.rgb.size() / 3);
    return {float(sum[0] / texels), float(sum[1] / texels), float(sum[2] / texels)};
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

float skylightScale(const RenderOptions& o) {
    return o.sunlightThroughAir ? std::clamp((o.sunElevationDeg + 6.0f) / 26.0f, 0.0f, 1.0f) : 1.0f;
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
