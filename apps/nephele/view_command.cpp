// nephele view MODEL.json -o DIR: a static folder a browser opens from disk to turn the clouds by
// hand (docs/viewer.md).
#include "commands.h"
#include "common_flags.h"

#include "nephele/io/background_file.h"
#include "nephele/render/ground.h"
#include "nephele/render/viewer_export.h"
#include "nephele/util/file_io.h"

#include <cstdlib>
#include <filesystem>
#include <memory>

#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

namespace fs = std::filesystem;

struct ViewArgs {
    std::string model, output, ground;
    float voxelKm = 0;
    int64_t maxVoxels = ViewerExportOptions{}.volume.maxNodes;
    RunFlags run;
};

int runView(const ViewArgs& a) {
    auto scope = applyRunFlags(a.run);
    if (a.maxVoxels < 1000) throw UsageError("--max-voxels must be at least 1000");
    if (a.voxelKm < 0) throw UsageError("--voxel-size must be > 0");
    const fs::path out(a.output);
    CloudModel model = readModel(a.model);
    const std::string groundPath = a.ground.empty()     ? backgroundImagePath(model, a.model)
                                   : a.ground == "none" ? std::string()
                                                        : a.ground;
    refuseOverwrite(
        {{a.model, "model"}, {groundPath, a.ground.empty() ? "model's background image" : "ground (--ground)"}},
        {{(out / "index.html").string(), "page"},
         {(out / "viewer.js").string(), "script"},
         {(out / "scene.js").string(), "scene"}});
    RgbImage ground = a.ground == "none" ? RgbImage{}
                      : a.ground.empty() ? groundFromBackground(loadBackground(model, a.model))
                                         : loadGround(a.ground);
    ViewerExportOptions o;
    o.volume.voxelKm = a.voxelKm;
    o.volume.maxNodes = a.maxVoxels;
    o.title = fs::path(a.model).filename().string();
    if (!a.ground.empty() && a.ground != "none") o.groundName = a.ground;
    const char* page = std::getenv("NEPHELE_VIEWER_PAGE");
    o.pageDir = page && *page ? page : NEPHELE_VIEWER_PAGE_DIR;
    ViewerExportStats s;
    try {
        s = exportViewer(model, ground, a.output, o);
    } catch (const Error& e) {
        // The model's problems (a geostationary disk, no metaballs, the memory budget) name it; a
        // missing page or an unwritable folder already names its path.
        const std::string what = e.what();
        if (what.starts_with(o.pageDir) || what.starts_with(a.output)) throw;
        throw fileError(a.model, what);
    }
    spdlog::info(
        "wrote {}: index.html, viewer.js, scene.js ({:.1f} MB; density {} x {} x {} nodes of {:.3g} x {:.3g} x "
        "{:.3g} km, 8 bits); open {} in a browser",
        a.output, double(s.bytes) / 1e6, s.nx, s.ny, s.nz, s.voxelKm.x, s.voxelKm.y, s.voxelKm.z,
        (out / "index.html").string());
    return 0;
}

}  // namespace

Command makeViewCommand(CLI::App& root) {
    auto args = std::make_shared<ViewArgs>();
    CLI::App* app = root.add_subcommand(
        "view",
        "Write a browser viewer (a folder opened from disk, no server): orbit the clouds, move the sun; a whole-Earth "
        "model is shown on the globe (--view globe's camera, atmosphere and night side)");
    app->add_option("MODEL", args->model, "Model file written by nephele fit")->required();
    app->add_option("-o,--output", args->output, "Folder to write index.html, viewer.js and scene.js into")->required();
    app->add_option("--ground", args->ground,
                    "Ground image (sRGB reflectance) over the model's extent, for a whole-Earth model an "
                    "equirectangular map (default: its background); none: black (the globe: grey)");
    app->add_option("--voxel-size", args->voxelKm,
                    "Horizontal spacing of the density volume in km (default: the pixel size, coarser when it "
                    "exceeds --max-voxels)");
    app->add_option("--max-voxels", args->maxVoxels,
                    "Most nodes in the density volume (8 bits each): its spacing grows until it fits")
        ->capture_default_str();
    addRunFlags(*app, args->run);
    return {app, [args] { return runView(*args); }};
}

}  // namespace nephele::cli
