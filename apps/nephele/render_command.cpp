// nephele render MODEL.json -o IMAGE.png|IMAGE.exr: the clouds from any viewpoint (Eq. 3-5).
#include "commands.h"
#include "common_flags.h"

#include "nephele/core/synthesis.h"
#include "nephele/io/background_file.h"
#include "nephele/io/image_io.h"
#include "nephele/render/render.h"
#include "nephele/render/shading.h"
#include "nephele/render/tonemap.h"
#include "nephele/util/file_io.h"

#include <chrono>
#include <future>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

namespace nephele::cli {

namespace {

struct RenderArgs {
    std::string model, output, scene;
    RenderFlags render;
    RunFlags run;
};

void checkImageOutput(const std::string& path) {
    checkOutputPath(path);
    if (!hasExtension(path, ".png") && !hasExtension(path, ".exr"))
        throw UsageError("-o must name a .png (tone-mapped) or .exr (linear) file");
}

nlohmann::json vec(Vec3 v) { return nlohmann::json::array({v.x, v.y, v.z}); }

// The camera, sun and optics of a render, in nephele's world frame (km; x east, y south, z up),
// for scripts/blender_render_vdb.py to reproduce it in Cycles.
std::string sceneJson(const RenderOptions& o, const RenderResult& r) {
    const Camera& c = r.camera;
    const Vec3 sun = sunDirection(o.sunAzimuthDeg, o.sunElevationDeg);
    nlohmann::json j;
    j["format"] = "nephele.scene";
    j["version"] = 1;
    j["frame"] = "nephele world: km, x east, y south, z up";
    j["camera"] = {{"projection", c.projection == Projection::orthographic ? "orthographic" : "perspective"},
                   {"width", c.width},
                   {"height", c.height},
                   {"eye", vec(c.eye)},
                   {"forward", vec(c.forward)},
                   {"right", vec(c.right)},
                   {"up", vec(c.up)},
                   {"tan_half_fov_y", c.tanHalfFovY},
                   {"half_width_km", c.halfWidth},
                   {"half_height_km", c.halfHeight}};
    j["sun"] = {{"direction", vec(sun)},
                {"irradiance", sun.z > 1e-3f ? kSunIrradiance : 0.0f},
                {"colour", vec(sunlightColour(o))}};
    j["extinction_per_density"] = r.stats.extinction;
    j["albedo"] = o.albedo;
    j["phase_g"] = o.g;
    j["octaves"] = o.octaves;
    j["ambient"] = o.ambient;
    j["vertical_exaggeration"] = o.verticalExaggeration;
    j["lattice_voxel_km"] = vec(r.stats.voxel);  // the density lattice's spacing (heights exaggerated)
    return j.dump(2) + "\n";
}

int runRender(RenderArgs& a) {
    auto scope = applyRunFlags(a.run);
    checkRenderRequest(a.render);
    checkImageOutput(a.output);
    // The CLI's own stages, logged with the render's at --verbose: the whole wait, not only the render.
    auto mark = std::chrono::steady_clock::now();
    auto lap = [&mark](const char* what) {
        const auto now = std::chrono::steady_clock::now();
        spdlog::debug("{} {:.3f} s", what, std::chrono::duration<double>(now - mark).count());
        mark = now;
    };
    // A ground image given: it is read (GDAL loaded, the file decoded) while the model is read.
    std::future<RgbImage> groundRead = startGroundRead(a.render);
    CloudModel model = readModel(a.model);
    lap("read model");
    refuseOverwrite({{a.model, "model"},
                     {a.render.ground.empty()     ? backgroundImagePath(model, a.model)
                      : a.render.ground == "none" ? std::string()
                                                  : a.render.ground,
                      a.render.ground.empty() ? "model's background image" : "ground (--ground)"}},
                    {{a.output, "image"}, {a.scene, "scene (--scene)"}});  // an empty path is skipped
    if (!a.scene.empty()) {
        if (!hasExtension(a.scene, ".json")) throw UsageError("--scene must name a .json file");
        checkOutputPath(a.scene);
    }
    RenderOptions o = toRenderOptions(a.render, model);
    RgbImage ground = groundRead.valid() ? groundRead.get() : loadRenderGround(a.render, model, a.model);
    lap("options and ground");
    RenderResult r;
    try {
        r = renderModel(model, ground, o);
    } catch (const Error& e) {  // the budget and option checks: say which model
        throw fileError(a.model, e.what());
    }
    lap("render");
    writeRender(a.output, r.radiance, o.exposureEv);
    lap("write image");
    if (!a.scene.empty()) writeFileAtomic(a.scene, sceneJson(o, r));
    spdlog::info(
        "rendered {} metaballs to {} ({}x{}) in {:.2f} s: extinction {:.4g}/km, lattice {:.1f} M nodes "
        "({:.3g} x {:.3g} x {:.3g} km)",
        model.metaballs.size(), a.output, r.radiance.width, r.radiance.height, r.stats.seconds, r.stats.extinction,
        r.stats.nodes / 1e6, r.stats.voxel.x, r.stats.voxel.y, r.stats.voxel.z);
    for (const auto& [stage, seconds] : r.stats.stages) spdlog::debug("render stage: {} {:.3f} s", stage, seconds);
    return 0;
}

}  // namespace

Command makeRenderCommand(CLI::App& root) {
    auto args = std::make_shared<RenderArgs>();
    CLI::App* app =
        root.add_subcommand("render", "Render a cloud model from any viewpoint with the sun anywhere (Eq. 3-5)");
    app->add_option("MODEL", args->model, "Model file written by nephele fit")->required();
    app->add_option("-o,--output", args->output, "Image to write: .png (tone-mapped sRGB) or .exr (linear radiance)")
        ->required();
    app->add_option("--scene", args->scene,
                    "Also write the camera, sun and optics as JSON, for scripts/blender_render_vdb.py to reproduce the "
                    "render in Blender Cycles (docs/light-check.md)");
    addRenderFlags(*app, args->render);
    // The model's noise erosion overridden (animate records it in the models it fits instead).
    NoiseOverride& noise = args->render.options.noise;
    app->add_option("--detail-noise", noise.amount,
                    "Noise erosion below the pixel for close views, 0-1 (default: the model's; 0: off); seen where "
                    "the render's pixels are smaller than the noise (docs/rendering.md)");
    app->add_option("--detail-noise-scale", noise.scaleKm,
                    "Size of the noise's largest features, km (default: the model's, else half its pixel size)");
    app->add_option("--detail-noise-seed", noise.seed, "Seed of the noise (default: the model's, else 1)");
    addRunFlags(*app, args->run);
    return {app, [args] { return runRender(*args); }};
}

}  // namespace nephele::cli
