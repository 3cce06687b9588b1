// nephele render MODEL.json -o IMAGE.png|IMAGE.exr: the clouds from any viewpoint (Eq. 3-5).
#include "commands.h"
#include "common_flags.h"

#include "nephele/core/synthesis.h"
#include "nephele/io/background_file.h"
#include "nephele/render/render.h"
#include "nephele/render/tonemap.h"
#include "nephele/util/file_io.h"

#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

struct RenderArgs {
    std::string model, output;
    RenderFlags render;
    RunFlags run;
};

void checkImageOutput(const std::string& path) {
    checkOutputPath(path);
    if (!hasExtension(path, ".png") && !hasExtension(path, ".exr"))
        throw UsageError("-o must name a .png (tone-mapped) or .exr (linear) file");
}

int runRender(RenderArgs& a) {
    auto scope = applyRunFlags(a.run);
    checkRenderRequest(a.render);
    checkImageOutput(a.output);
    CloudModel model = readModel(a.model);
    refuseOverwrite({{a.model, "model"},
                     {a.render.ground.empty() ? backgroundImagePath(model, a.model) : a.render.ground,
                      a.render.ground.empty() ? "model's background image" : "ground (--ground)"}},
                    {{a.output, "image"}});
    RenderOptions o = toRenderOptions(a.render, model);
    RgbImage ground = loadRenderGround(a.render, model, a.model);
    RenderResult r;
    try {
        r = renderModel(model, ground, o);
    } catch (const Error& e) {  // the budget and option checks: say which model
        throw fileError(a.model, e.what());
    }
    writeRender(a.output, r.radiance, o.exposureEv);
    spdlog::info(
        "rendered {} metaballs to {} ({}x{}) in {:.2f} s: extinction {:.4g}/km, lattice {:.1f} M nodes "
        "({:.3g} x {:.3g} x {:.3g} km)",
        model.metaballs.size(), a.output, r.radiance.width, r.radiance.height, r.stats.seconds, r.stats.extinction,
        r.stats.nodes / 1e6, r.stats.voxel.x, r.stats.voxel.y, r.stats.voxel.z);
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
    addRenderFlags(*app, args->render);
    addRunFlags(*app, args->run);
    return {app, [args] { return runRender(*args); }};
}

}  // namespace nephele::cli
