// nephele render MODEL.json -o IMAGE.png|IMAGE.exr: the clouds from any viewpoint (Eq. 3-5).
#include "commands.h"
#include "common_flags.h"

#include "nephele/error.h"
#include "nephele/file_io.h"
#include "nephele/render.h"
#include "nephele/synthesis.h"

#include <cstdio>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

struct RenderArgs {
    std::string model, output, ground, size, eye, target, phase = "hg:0.8", view = "oblique";
    RenderOptions options;
    std::optional<float> voxelKm;
    RunFlags run;
};

Vec3 parseVec3(const std::string& text, const char* flag) {
    float v[3];
    char tail = 0;
    if (std::sscanf(text.c_str(), "%f,%f,%f%c", &v[0], &v[1], &v[2], &tail) != 3)
        throw UsageError(fmt::format("{} must be X,Y,Z in km, got '{}'", flag, text));
    return {v[0], v[1], v[2]};
}

int runRender(RenderArgs& a) {
    auto scope = applyRunFlags(a.run);
    RenderOptions& o = a.options;
    // Validate the flags that CLI11 cannot check alone.
    if (!a.size.empty()) {
        int w = 0, h = 0;
        char tail = 0;
        if (std::sscanf(a.size.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w <= 0 || h <= 0 || w > 16384 || h > 16384)
            throw UsageError(fmt::format("--size must be WxH with 1..16384 each, got '{}'", a.size));
        o.width = w;
        o.height = h;
    } else if (a.view == "satellite") {
        o.width = o.height = 0;  // the model's own size
    }
    float g = 0;
    char tail = 0;
    if (std::sscanf(a.phase.c_str(), "hg:%f%c", &g, &tail) != 1 || !(g > -1 && g < 1))
        throw UsageError(fmt::format("--phase must be hg:G with -1 < G < 1, got '{}'", a.phase));
    o.g = g;
    o.view = a.view == "satellite" ? View::satellite : View::oblique;
    if (!a.eye.empty()) {
        o.view = View::lookAt;
        o.eye = parseVec3(a.eye, "--eye");
    }
    if (a.voxelKm) o.volume.voxelKm = *a.voxelKm;
    checkOutputPath(a.output);
    std::string ext = a.output.size() >= 4 ? a.output.substr(a.output.size() - 4) : "";
    if (ext != ".png" && ext != ".exr") throw UsageError("-o must name a .png (tone-mapped) or .exr (linear) file");

    CloudModel model = readModel(a.model);
    if (o.view == View::lookAt) {
        o.target = a.target.empty() ? Vec3{float(model.width * model.pixelSizeKm / 2),
                                           float(model.height * model.pixelSizeKm / 2), 0.0f}
                                    : parseVec3(a.target, "--target");
        if (length(o.target - o.eye) <= 0) throw UsageError("--eye and --target must differ");
    }
    RgbImage ground = a.ground.empty() ? groundFromBackground(loadBackground(model, a.model)) : loadGround(a.ground);
    RenderResult r = renderModel(model, ground, o);
    writeRender(a.output, r.radiance, o.exposureEv);
    spdlog::info("rendered {} metaballs to {} ({}x{}) in {:.2f} s: extinction {:.4g}/km, lattice {:.1f} M nodes "
                 "({:.3g} x {:.3g} x {:.3g} km)", model.metaballs.size(), a.output, r.radiance.width,
                 r.radiance.height, r.stats.seconds, r.stats.extinction, r.stats.nodes / 1e6, r.stats.voxel.x,
                 r.stats.voxel.y, r.stats.voxel.z);
    return 0;
}

}  // namespace

Command makeRenderCommand(CLI::App& root) {
    auto args = std::make_shared<RenderArgs>();
    RenderOptions& o = args->options;
    CLI::App* app = root.add_subcommand("render", "Render a cloud model from any viewpoint with the sun anywhere (Eq. 3-5)");
    app->add_option("MODEL", args->model, "Model file written by nephele fit")->required();
    app->add_option("-o,--output", args->output, "Image to write: .png (tone-mapped sRGB) or .exr (linear radiance)")->required();
    app->add_option("--view", args->view, "satellite (straight down, the source image's frame) or oblique")
        ->check(CLI::IsMember({"satellite", "oblique"}))
        ->capture_default_str();
    app->add_option("--eye", args->eye, "Camera position X,Y,Z in km (x east, y south, z up); overrides --view");
    app->add_option("--target", args->target, "Point the --eye camera looks at, X,Y,Z in km (default: the field's centre)");
    app->add_option("--fov", o.fovDeg, "Vertical field of view in degrees (perspective views)")
        ->check(CLI::Range(1.0f, 170.0f))
        ->capture_default_str();
    app->add_option("--size", args->size, "Image size WxH (default 1280x720; satellite view: the model's size)");
    app->add_option("--elevation", o.obliqueElevationDeg, "Oblique view: camera elevation above the horizon, degrees")
        ->check(CLI::Range(1.0f, 90.0f))
        ->capture_default_str();
    app->add_option("--azimuth", o.obliqueAzimuthDeg, "Oblique view: compass direction the camera looks from, degrees")
        ->capture_default_str();
    app->add_option("--sun-azimuth", o.sunAzimuthDeg, "Sun azimuth, degrees clockwise from north")->capture_default_str();
    app->add_option("--sun-elevation", o.sunElevationDeg, "Sun elevation above the horizon, degrees (<= 0: night)")
        ->check(CLI::Range(-90.0f, 90.0f))
        ->capture_default_str();
    app->add_option("--ground", args->ground, "Ground image (sRGB reflectance) over the model's extent (default: its background)");
    app->add_option("--extinction", o.extinction, "c of Eq. 5, per km per unit density (default: densest column at optical depth 8)")
        ->check(CLI::NonNegativeNumber);
    app->add_option("--phase", args->phase, "Phase function of cloud droplets: hg:G (Henyey-Greenstein)")->capture_default_str();
    app->add_option("--albedo", o.albedo, "Single-scattering albedo of the cloud")->check(CLI::Range(0.0f, 1.0f))->capture_default_str();
    app->add_option("--octaves", o.octaves, "Scattering octaves: 1 = single scattering (Eq. 4); more approximate multiple scattering")
        ->check(CLI::Range(1, 16))
        ->capture_default_str();
    app->add_option("--ambient", o.ambient, "Sky light as a fraction of the sun's irradiance")
        ->check(CLI::Range(0.0f, 10.0f))
        ->capture_default_str();
    app->add_option("--exposure", o.exposureEv, "Exposure in stops for PNG output")->capture_default_str();
    app->add_option("--voxel-size", args->voxelKm, "Horizontal spacing of the density lattice in km (default: the pixel size)")
        ->check(CLI::PositiveNumber);
    addRunFlags(*app, args->run);
    return {app, [args] { return runRender(*args); }};
}

}  // namespace nephele::cli
