// nephele view MODEL.json|ANIMATION_DIR -o DIR: a static folder a browser opens from disk to turn
// the clouds by hand, and with an animation (nephele animate --models) to play it (docs/viewer.md).
#include "commands.h"
#include "common_flags.h"

#include "nephele/animate/animate.h"
#include "nephele/io/background_file.h"
#include "nephele/render/ground.h"
#include "nephele/render/viewer_export.h"
#include "nephele/util/file_io.h"

#include <cstdlib>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

namespace fs = std::filesystem;

struct ViewArgs {
    std::string model, output, ground;
    float voxelKm = 0;
    int64_t maxVoxels = 0;
    bool maxVoxelsGiven = false;  // else the viewer's default for the scene (kViewerMaxNodes, ...)
    RunFlags run;
};

int runView(const ViewArgs& a) {
    auto scope = applyRunFlags(a.run);
    if (a.maxVoxelsGiven && a.maxVoxels < 1000) throw UsageError("--max-voxels must be at least 1000");
    if (a.voxelKm < 0) throw UsageError("--voxel-size must be > 0");
    const fs::path out(a.output);
    // A folder is an animation: its frames' models, as nephele animate --models wrote them.
    const bool animation = fs::is_directory(a.model);
    AnimationFolder folder;
    if (animation) folder = readAnimationFolder(a.model);
    else folder = {a.model, 0, 0, {a.model}, {readModel(a.model)}};
    const std::string& firstFile = folder.frameModels.front();
    // The ground of the first frame (an animation's: its first model's background, as nephele
    // animate's frames).
    const std::string groundPath = a.ground.empty()     ? backgroundImagePath(folder.models.front(), firstFile)
                                   : a.ground == "none" ? std::string()
                                                        : a.ground;
    std::vector<FileRole> reads{{groundPath, a.ground.empty() ? "model's background image" : "ground (--ground)"}};
    for (const std::string& f : folder.frameModels) reads.push_back({f, "model"});
    refuseOverwrite(reads, {{(out / "index.html").string(), "page"},
                            {(out / "viewer.js").string(), "script"},
                            {(out / "scene.js").string(), "scene"}});
    RgbImage ground = a.ground == "none" ? RgbImage{}
                      : a.ground.empty() ? groundFromBackground(loadBackground(folder.models.front(), firstFile))
                                         : loadGround(a.ground);
    ViewerExportOptions o;
    o.volume.voxelKm = a.voxelKm;
    if (a.maxVoxelsGiven) o.volume.maxNodes = a.maxVoxels;  // else the viewer's default for the scene
    // The model's file name, or the animation folder's ("." and "anim/" name the folder itself).
    const fs::path named = fs::absolute(a.model).lexically_normal();
    o.title = (named.has_filename() ? named : named.parent_path()).filename().string();
    if (!a.ground.empty() && a.ground != "none") o.groundName = a.ground;
    const char* page = std::getenv("NEPHELE_VIEWER_PAGE");
    o.pageDir = page && *page ? page : NEPHELE_VIEWER_PAGE_DIR;
    ViewerExportStats s;
    try {
        s = animation ? exportAnimationViewer(folder, ground, a.output, o)
                      : exportViewer(folder.models.front(), ground, a.output, o);
    } catch (const Error& e) {
        // The model's problems (a geostationary disk, no metaballs, the memory budget) name it (or
        // the animation); a missing page, an unwritable folder or a frame's model already names
        // its path.
        const std::string what = e.what();
        if (what.starts_with(o.pageDir) || what.starts_with(a.output) || (animation && what.starts_with(a.model)))
            throw;
        throw fileError(a.model, what);
    }
    spdlog::info(
        "wrote {}: index.html, viewer.js, scene.js ({:.1f} MB; {}density {} x {} x {} nodes of {:.3g} x {:.3g} x "
        "{:.3g} km, 8 bits); open {} in a browser",
        a.output, double(s.bytes) / 1e6, animation ? fmt::format("{} frames, ", s.frames) : "", s.nx, s.ny, s.nz,
        s.voxelKm.x, s.voxelKm.y, s.voxelKm.z, (out / "index.html").string());
    return 0;
}

}  // namespace

Command makeViewCommand(CLI::App& root) {
    auto args = std::make_shared<ViewArgs>();
    CLI::App* app = root.add_subcommand(
        "view",
        "Write a browser viewer (a folder opened from disk, no server): orbit the clouds, move the sun; of an "
        "animation, play it; a whole-Earth model is shown on the globe (--view globe's camera, atmosphere and "
        "night side)");
    app->add_option("MODEL", args->model,
                    "Model file written by nephele fit, or an animation's folder (nephele animate -o DIR --models: "
                    "its animation.json and frame_NNNN.json)")
        ->required();
    app->add_option("-o,--output", args->output, "Folder to write index.html, viewer.js and scene.js into")->required();
    app->add_option("--ground", args->ground,
                    "Ground image (sRGB reflectance) over the model's extent, for a whole-Earth model an "
                    "equirectangular map (default: its background); none: black (the globe: grey)");
    app->add_option("--voxel-size", args->voxelKm,
                    "Horizontal spacing of the density volume in km (default: the pixel size, coarser when it "
                    "exceeds --max-voxels)");
    CLI::Option* maxVoxels = app->add_option(
        "--max-voxels", args->maxVoxels,
        fmt::format("Most nodes in the density volume (8 bits each; of each frame of an animation): its "
                    "spacing grows until it fits (default: {} M, {} M a frame, {} M on the globe)",
                    kViewerMaxNodes / 1'000'000, kViewerFrameMaxNodes / 1'000'000, kViewerGlobeMaxNodes / 1'000'000));
    addRunFlags(*app, args->run);
    return {app, [args, maxVoxels] {
                args->maxVoxelsGiven = maxVoxels->count() > 0;
                return runView(*args);
            }};
}

}  // namespace nephele::cli
