#include "nephele/render/render_options.h"

#include "nephele/core/geo.h"
#include "nephele/util/error.h"

#include <cmath>
#include <cstdio>

#include <fmt/format.h>

namespace nephele {

namespace {

Vec3 parseVec3(const std::string& text, const char* flag) {
    float v[3];
    char tail = 0;
    if (std::sscanf(text.c_str(), "%f,%f,%f%c", &v[0], &v[1], &v[2], &tail) != 3)
        throw UsageError(fmt::format("{} must be X,Y,Z in km, got '{}'", flag, text));
    return {v[0], v[1], v[2]};
}

void checkRange(double v, double lo, double hi, const char* flag) {
    if (!(v >= lo && v <= hi)) throw UsageError(fmt::format("{} must be in [{:g}, {:g}], got {:g}", flag, lo, hi, v));
}

}  // namespace

RenderOptions toRenderOptions(const RenderRequest& f, const CloudModel& model) {
    RenderOptions o = f.options;
    checkRange(o.globe.altitudeKm, 1, 1e6, "--altitude");
    if (f.fov) checkRange(*f.fov, 1, 170, "--fov");
    checkRange(o.obliqueElevationDeg, 1, 90, "--elevation");
    if (!std::isfinite(o.obliqueAzimuthDeg)) throw UsageError("--azimuth must be a number");
    if (!std::isfinite(o.sunAzimuthDeg)) throw UsageError("--sun-azimuth must be a number");
    checkRange(o.sunElevationDeg, -90, 90, "--sun-elevation");
    if (o.extinction && !(*o.extinction >= 0 && std::isfinite(*o.extinction)))
        throw UsageError(fmt::format("--extinction must be >= 0, got {:g}", *o.extinction));
    checkRange(o.albedo, 0, 1, "--albedo");
    checkRange(o.octaves, 1, 16, "--octaves");
    checkRange(o.ambient, 0, 10, "--ambient");
    if (!std::isfinite(o.exposureEv)) throw UsageError("--exposure must be a number");
    checkRange(o.verticalExaggeration, 0.1, 100, "--vertical-exaggeration");
    if (f.voxelKm && !(*f.voxelKm > 0 && std::isfinite(*f.voxelKm)))
        throw UsageError(fmt::format("--voxel-size must be a positive number, got {:g}", *f.voxelKm));
    if (f.view != "satellite" && f.view != "oblique" && f.view != "globe")
        throw UsageError(fmt::format("--view must be satellite, oblique or globe, got '{}'", f.view));
    if (!f.size.empty()) {
        int w = 0, h = 0;
        char tail = 0;
        if (std::sscanf(f.size.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w <= 0 || h <= 0 || w > 16384 || h > 16384)
            throw UsageError(fmt::format("--size must be WxH with 1..16384 each, got '{}'", f.size));
        o.width = w;
        o.height = h;
    } else if (f.view == "satellite") {
        o.width = o.height = 0;  // the model's own size
    }
    float g = 0;
    char tail = 0;
    if (std::sscanf(f.phase.c_str(), "hg:%f%c", &g, &tail) != 1 || !(g > -1 && g < 1))
        throw UsageError(fmt::format("--phase must be hg:G with -1 < G < 1, got '{}'", f.phase));
    o.g = g;
    if (f.multipleScattering != "column" && f.multipleScattering != "octaves")
        throw UsageError(
            fmt::format("--multiple-scattering must be column or octaves, got '{}'", f.multipleScattering));
    o.multipleScattering = f.multipleScattering == "octaves" ? MultipleScattering::octaves : MultipleScattering::column;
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
    if (o.view == View::globe && !model.projection.wraps())
        throw UsageError("--view globe needs a whole-Earth model (nephele fit MAP --projection equirectangular)");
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
