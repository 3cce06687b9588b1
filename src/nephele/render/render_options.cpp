#include "nephele/render/render_options.h"

#include "nephele/core/geo.h"
#include "nephele/util/error.h"
#include "nephele/util/flag_check.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <tuple>
#include <utility>

#include <fmt/format.h>

namespace nephele {

uint64_t latticeFingerprint(const CloudModel& m, const RenderOptions& o) {
    uint64_t h = 1469598103934665603ULL;
    auto bytes = [&](const void* p, size_t n) {
        const auto* c = static_cast<const unsigned char*>(p);
        for (size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ULL;
    };
    auto value = [&](const auto& v) { bytes(&v, sizeof v); };
    value(m.width);
    value(m.height);
    value(m.pixelSizeKm);
    value(m.verticalScale);
    value(m.projection.kind);
    for (double v : {m.projection.lonWestDeg, m.projection.subLonDeg, m.projection.satHeightKm, m.projection.diskCx,
                     m.projection.diskCy, m.projection.diskRadiusPx})
        value(v);
    value(m.projection.sweepX);
    const size_t n = m.metaballs.size();
    value(n);
    for (const Metaball& b : m.metaballs) {
        bytes(b.center.data(), sizeof(float) * 3);
        value(b.radius);
        value(b.density);
    }
    value(m.detail.factor.size());
    if (!m.detail.factor.empty()) bytes(m.detail.factor.data(), m.detail.factor.size() * sizeof(float));
    value(o.volume.voxelKm);
    value(o.volume.voxelZKm);
    value(o.volume.maxNodes);
    value(o.volume.footprintKm);
    value(o.verticalExaggeration);
    const bool globe = o.view == View::globe;
    value(globe);
    return h == 0 ? 1 : h;
}

std::chrono::steady_clock::time_point RenderStats::stage(const char* name,
                                                         std::chrono::steady_clock::time_point since) {
    const auto now = std::chrono::steady_clock::now();
    stages.emplace_back(name, std::chrono::duration<double>(now - since).count());
    return now;
}

namespace {

Vec3 parseVec3(const std::string& text, const char* flag) {
    float v[3];
    char tail = 0;
    if (std::sscanf(text.c_str(), "%f,%f,%f%c", &v[0], &v[1], &v[2], &tail) != 3)
        throw UsageError(fmt::format("{} must be X,Y,Z in km, got '{}'", flag, text));
    return {v[0], v[1], v[2]};
}

// --size WxH.
std::pair<int, int> parseSize(const std::string& size) {
    int w = 0, h = 0;
    char tail = 0;
    if (std::sscanf(size.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w <= 0 || h <= 0 || w > 16384 || h > 16384)
        throw UsageError(fmt::format("--size must be WxH with 1..16384 each, got '{}'", size));
    return {w, h};
}

// --phase hg:G: Henyey-Greenstein's g.
float parsePhase(const std::string& phase) {
    float g = 0;
    char tail = 0;
    if (std::sscanf(phase.c_str(), "hg:%f%c", &g, &tail) != 1 || !(g > -1 && g < 1))
        throw UsageError(fmt::format("--phase must be hg:G with -1 < G < 1, got '{}'", phase));
    return g;
}

}  // namespace

DetailNoise resolveNoise(const DetailNoise& model, const NoiseOverride& override) {
    DetailNoise out = model;
    if (override.amount) out.amount = *override.amount;
    if (override.scaleKm) out.scaleKm = *override.scaleKm;
    if (override.seed) out.seed = *override.seed;
    return out;
}

void checkRenderRequest(const RenderRequest& f) {
    const RenderOptions& o = f.options;
    checkFlagRange(o.globe.altitudeKm, 1, 1e6, "--altitude");
    if (f.fov) checkFlagRange(*f.fov, 1, 170, "--fov");
    checkFlagRange(o.obliqueElevationDeg, 1, 90, "--elevation");
    checkFlagFinite(o.obliqueAzimuthDeg, "--azimuth");
    checkFlagFinite(o.sunAzimuthDeg, "--sun-azimuth");
    checkFlagRange(o.sunElevationDeg, -90, 90, "--sun-elevation");
    if (o.extinction) checkFlagNonNegative(*o.extinction, "--extinction");
    checkFlagRange(o.albedo, 0, 1, "--albedo");
    checkFlagRange(o.octaves, 1, 16, "--octaves");
    checkFlagRange(o.ambient, 0, 10, "--ambient");
    checkFlagFinite(o.exposureEv, "--exposure");
    checkFlagRange(o.verticalExaggeration, 0.1, 100, "--vertical-exaggeration");
    checkFlagRange(o.stepVoxels, 0.05, 2, "--step");
    if (f.voxelKm) checkFlagPositive(*f.voxelKm, "--voxel-size");
    if (o.noise.amount) checkFlagRange(*o.noise.amount, 0, 1, "--detail-noise");
    if (o.noise.scaleKm) checkFlagRange(*o.noise.scaleKm, 0.01, 1000, "--detail-noise-scale");
    if (f.view != "satellite" && f.view != "oblique" && f.view != "globe")
        throw UsageError(fmt::format("--view must be satellite, oblique or globe, got '{}'", f.view));
    if (!f.size.empty()) parseSize(f.size);
    parsePhase(f.phase);
    if (f.multipleScattering != "column" && f.multipleScattering != "faces" && f.multipleScattering != "octaves")
        throw UsageError(
            fmt::format("--multiple-scattering must be column, faces or octaves, got '{}'", f.multipleScattering));
}

const char* multipleScatteringName(MultipleScattering m) {
    return m == MultipleScattering::octaves ? "octaves" : m == MultipleScattering::faces ? "faces" : "column";
}

RenderOptions toRenderOptions(const RenderRequest& f, const CloudModel& model) {
    checkRenderRequest(f);
    RenderOptions o = f.options;
    if (!f.size.empty()) {
        std::tie(o.width, o.height) = parseSize(f.size);
    } else if (f.view == "satellite") {
        o.width = o.height = 0;  // the model's own size
    }
    o.g = parsePhase(f.phase);
    for (MultipleScattering m : {MultipleScattering::column, MultipleScattering::faces, MultipleScattering::octaves})
        if (f.multipleScattering == multipleScatteringName(m)) o.multipleScattering = m;
    o.view = f.view == "satellite" ? View::satellite : f.view == "globe" ? View::globe : View::oblique;
    o.fovDeg = f.fov ? *f.fov : o.view == View::globe ? 0.0f : 40.0f;
    o.globe.atmosphere = o.sunlightThroughAir = !f.noAtmosphere;
    if (!f.eyeLatLon.empty() || !f.sunLatLon.empty()) {
        if (o.view != View::globe) throw UsageError("--eye-latlon and --sun-latlon go with --view globe");
        try {
            if (!f.eyeLatLon.empty()) {
                LatLon e = parseLatLon(f.eyeLatLon, "--eye-latlon");
                o.globe.eyeLatDeg = e.latDeg;
                o.globe.eyeLonDeg = e.lonDeg;
            }
            if (!f.sunLatLon.empty()) {
                LatLon s = parseLatLon(f.sunLatLon, "--sun-latlon");
                o.globe.sunLatDeg = s.latDeg;
                o.globe.sunLonDeg = s.lonDeg;
            }
        } catch (const Error& e) {
            throw UsageError(e.what());
        }
    }
    if (o.view == View::globe && !model.projection.onSphere())
        throw UsageError(
            "--view globe needs a model on the sphere (nephele fit MAP --projection equirectangular, or nephele fit "
            "DISK --projection geostationary)");
    if (o.view == View::globe && !f.eye.empty())
        throw UsageError("--eye goes with the flat views; the globe view takes --eye-latlon");
    if (o.view == View::globe && f.size.empty()) o.width = o.height = 1024;
    if (!f.eye.empty() && o.view != View::globe) {
        o.view = View::lookAt;
        o.eye = parseVec3(f.eye, "--eye");
        o.target = f.target.empty() ? Vec3{float(model.width * model.pixelSizeKm / 2),
                                           float(model.height * model.pixelSizeKm / 2), 0.0f}
                                    : parseVec3(f.target, "--target");
        if (length(o.target - o.eye) <= 0) throw UsageError("--eye and --target must differ");
    }
    if (f.voxelKm) o.volume.voxelKm = *f.voxelKm;
    return o;
}

}  // namespace nephele
