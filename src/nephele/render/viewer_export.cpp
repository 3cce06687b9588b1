#include "nephele/render/viewer_export.h"

#include "nephele/render/render_options.h"
#include "nephele/render/shading.h"
#include "nephele/render/viewer_globe.h"
#include "nephele/render/viewer_streams.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "nephele/util/interrupt.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace nephele {

namespace {

namespace fs = std::filesystem;

const char* viewName(View v) {
    switch (v) {
        case View::satellite:
            return "satellite";
        case View::globe:
            return "globe";
        case View::lookAt:
            return "lookat";
        case View::oblique:
            break;
    }
    return "oblique";
}

// The share of a lattice's cloud (positive) nodes below the density of byte 255: the densest
// thousandth is clipped. A few very dense metaballs (the coherent Irma fits reach 1.33, the
// lattice 24 times its 99.9th percentile) would otherwise make one step of 8 bits coarser than
// the thin cloud, which then rounds to nothing (docs/viewer.md).
constexpr double kViewerDensityQuantile = 0.999;

// The page's view rays step half a lattice spacing along their dominant axis.
constexpr float kViewerStepVoxels = 0.5f;

// The renderer's lattice of one frame (Eq. 1 with the detail field), to 8 bits of its 99.9th
// percentile over the cloud's nodes (densities above it clipped).
struct FrameDensity {
    Lattice lattice;  // its values dropped
    float scale = 0;  // the density of byte 255
    float maxDensity = 0;
    std::string packed;  // base64 zlib of the bytes
};

FrameDensity frameDensity(const CloudModel& model, const VolumeOptions& volume) {
    FrameDensity f;
    f.lattice = buildDensityLattice(model, volume);
    const auto& values = f.lattice.values;
    std::vector<float> positive;
    for (float v : values)
        if (v > 0) positive.push_back(v);
    if (!positive.empty()) {
        f.maxDensity = *std::max_element(positive.begin(), positive.end());
        const size_t k = std::min(positive.size() - 1, size_t(kViewerDensityQuantile * double(positive.size())));
        std::nth_element(positive.begin(), positive.begin() + std::ptrdiff_t(k), positive.end());
        f.scale = positive[k];
    }
    f.packed = deflateBase64(densityBytes(values, f.scale));
    f.lattice.values = LatticeValues();
    return f;
}

// The volume options with the default budget when none is given.
VolumeOptions budgeted(VolumeOptions volume, int64_t defaultNodes) {
    if (volume.maxNodes <= 0) volume.maxNodes = defaultNodes;
    return volume;
}

void checkViewable(const CloudModel& model) {
    if (model.projection.wraps())
        throw Error(
            "a whole-Earth (equirectangular) model in an animation: the viewer's globe shows one model; use "
            "nephele view on one frame's model, or nephele animate --view globe for the frames");
    if (model.projection.isGeostationary())
        throw Error(
            "a geostationary disk: its columns are the satellite's lines of sight, which the viewer's flat field "
            "would stand upright; use nephele render --view globe (or --view satellite)");
    if (model.metaballs.empty()) throw Error("the model has no metaballs: nothing for the viewer to show");
}

}  // namespace

std::string viewerSceneScript(const CloudModel& model, const RgbImage& ground, const ViewerExportOptions& options,
                              ViewerExportStats* stats) {
    return viewerSceneScript(std::span<const CloudModel>(&model, 1), ground, options, stats);
}

std::string viewerSceneScript(std::span<const CloudModel> frames, const RgbImage& ground,
                              const ViewerExportOptions& options, ViewerExportStats* stats) {
    if (frames.empty()) throw Error("the viewer needs a model");
    const bool animation = frames.size() > 1;
    if (!animation && frames.front().projection.wraps()) {
        // A whole-Earth model: the globe's scene.
        GlobeLatticeStats lattice;
        std::string script = viewerGlobeScript(
            frames.front(), ground, {budgeted(options.volume, kViewerGlobeMaxNodes), options.title, options.groundName},
            &lattice);
        if (stats) {
            stats->nx = lattice.nx;
            stats->ny = lattice.ny;
            stats->nz = lattice.nz;
            stats->voxelKm = lattice.voxelKm;
            stats->frames = 1;
        }
        return script;
    }
    if (animation && options.frameFiles.size() != frames.size())
        throw Error("the viewer of an animation needs the file of each frame's model");
    for (size_t i = 0; i < frames.size(); ++i) {
        try {
            checkViewable(frames[i]);
        } catch (const Error& e) {
            if (!animation) throw;
            throw fileError(options.frameFiles[i], e.what());
        }
        if (frames[i].width != frames[0].width || frames[i].height != frames[0].height ||
            frames[i].pixelSizeKm != frames[0].pixelSizeKm)
            throw fileError(options.frameFiles[i], fmt::format("is not of the frame of {} (size or pixel size): an "
                                                               "animation's frames share one",
                                                               options.frameFiles[0]));
    }
    const CloudModel& model = frames.front();
    // One spacing for every frame (as renderAnimation's): the coarsest any frame needs to fit
    // the budget, so none exceeds it; a single model's is its own.
    VolumeOptions volume = budgeted(options.volume, animation ? kViewerFrameMaxNodes : kViewerMaxNodes);
    if (animation) {
        Spacing coarsest{0, 0};
        for (const CloudModel& m : frames) {
            const Spacing sp = latticeSpacing(m, volume);
            coarsest = {std::max(coarsest.horizontal, sp.horizontal), std::max(coarsest.vertical, sp.vertical)};
        }
        volume.voxelKm = coarsest.horizontal;
        volume.voxelZKm = coarsest.vertical;
    }
    nlohmann::json frameMeta = nlohmann::json::array();
    std::string densities;
    for (size_t i = 0; i < frames.size(); ++i) {
        checkInterrupt();
        const FrameDensity f = frameDensity(frames[i], volume);
        const Lattice& rho = f.lattice;
        // The file `nephele render` reads for this frame, as the page's line names it: the
        // model's name, or the animation folder's and the frame's.
        const std::string file =
            animation ? options.title + "/" + fs::path(options.frameFiles[i]).filename().string() : options.title;
        frameMeta.push_back({{"file", file},
                             {"top_km", cloudTopKm(frames[i])},
                             {"metaballs", frames[i].metaballs.size()},
                             {"lattice",
                              {{"nx", rho.nx},
                               {"ny", rho.ny},
                               {"nz", rho.nz},
                               {"origin", jsonVec(rho.origin)},
                               {"voxel", jsonVec(rho.voxel)},
                               {"density_scale", f.scale},
                               {"max_density", f.maxDensity}}}});
        densities += fmt::format("{}\"{}\"", i ? ",\n" : "", f.packed);
        if (stats && int64_t(rho.nx) * rho.ny * rho.nz > int64_t(stats->nx) * stats->ny * stats->nz) {
            stats->nx = rho.nx;
            stats->ny = rho.ny;
            stats->nz = rho.nz;
            stats->voxelKm = rho.voxel;
        }
    }
    if (stats) stats->frames = int(frames.size());

    const std::vector<uint8_t> rgba = srgbaBytes(ground);  // the ground in sRGB

    const RenderOptions defaults;
    // The sunlight's and the sky light's colours by the sun's elevation, from the library itself
    // (sunlightColour, skylightColour), so the page does not restate their physics.
    nlohmann::json sunlight = nlohmann::json::array(), sky = nlohmann::json::array();
    for (int i = 0; i < kElevationTableEntries; ++i) {
        RenderOptions o;
        o.sunElevationDeg = kElevationTableFromDeg + kElevationTableStepDeg * float(i);
        const Vec3 c = sunlightColour(o), k = skylightColour(o);
        for (float v : {c.x, c.y, c.z}) sunlight.push_back(v);
        for (float v : {k.x, k.y, k.z}) sky.push_back(v);
    }

    nlohmann::json meta;
    meta["format"] = "nephele.viewer";
    meta["version"] = 2;
    meta["title"] = options.title;
    // The extinction of the first frame for all of them, as renderAnimation's frames.
    meta["model"] = {{"width", model.width},
                     {"height", model.height},
                     {"pixel_size_km", model.pixelSizeKm},
                     {"field_km", {model.width * model.pixelSizeKm, model.height * model.pixelSizeKm}},
                     {"extinction", defaultExtinction(model)},
                     {"detail", !model.detail.empty()}};
    meta["animation"] = animation;
    meta["first_frame"] = animation ? options.firstFrame : 0;
    meta["frames"] = frameMeta;
    meta["ground"] = {{"width", ground.width}, {"height", ground.height}, {"mean", jsonVec(meanColour(ground))}};
    meta["slab"] = slabTableJson();
    meta["sunlight"] = {{"from_deg", kElevationTableFromDeg}, {"step_deg", kElevationTableStepDeg}, {"rgb", sunlight}};
    meta["skylight"] = {{"from_deg", kElevationTableFromDeg}, {"step_deg", kElevationTableStepDeg}, {"rgb", sky}};
    meta["constants"] = {{"sun_irradiance", kSunIrradiance},
                         {"sky_colour", jsonVec(kSkyColour)},
                         {"octave_a", kOctaveA},
                         {"octave_b", kOctaveB},
                         {"octave_c", kOctaveC},
                         {"macro_block", MacroGrid::kBlock}};
    meta["defaults"] = {{"view", viewName(defaults.view)},
                        {"width", defaults.width},
                        {"height", defaults.height},
                        {"fov", defaults.fovDeg},
                        {"elevation", defaults.obliqueElevationDeg},
                        {"azimuth", defaults.obliqueAzimuthDeg},
                        {"sun_azimuth", defaults.sunAzimuthDeg},
                        {"sun_elevation", defaults.sunElevationDeg},
                        {"albedo", defaults.albedo},
                        {"g", defaults.g},
                        {"octaves", defaults.octaves},
                        {"multiple_scattering", multipleScatteringName(defaults.multipleScattering)},
                        {"ambient", defaults.ambient},
                        {"exposure", defaults.exposureEv},
                        // The page's march takes even steps of half a spacing (the CPU march's
                        // walk through the cells is not in its shader).
                        {"step_voxels", kViewerStepVoxels},
                        {"vertical_exaggeration", defaults.verticalExaggeration}};

    std::string script =
        "// nephele view: the scene the page draws (docs/viewer.md). Written by nephele; do not edit.\n";
    script += "window.nepheleScene = {\"meta\": " + meta.dump() + ",\n\"density\": [" + densities +
              "],\n\"ground\": \"" + deflateBase64(rgba) + "\"};\n";
    return script;
}

ViewerExportStats exportViewer(const CloudModel& model, const RgbImage& ground, const std::string& outDir,
                               const ViewerExportOptions& options) {
    return exportViewer(std::span<const CloudModel>(&model, 1), ground, outDir, options);
}

ViewerExportStats exportViewer(std::span<const CloudModel> frames, const RgbImage& ground, const std::string& outDir,
                               const ViewerExportOptions& options) {
    const fs::path page(options.pageDir);
    for (const char* name : {"index.html", "viewer.js"})
        if (!fs::is_regular_file(page / name))
            throw fileError(options.pageDir, fmt::format("has no {}: the viewer's page was not built (web/, needs "
                                                         "node and npm at build time; docs/viewer.md)",
                                                         name));
    ViewerExportStats stats;
    const std::string script = viewerSceneScript(frames, ground, options, &stats);
    createOutputFolder(outDir);
    const fs::path out(outDir);
    std::string html = readFile((page / "index.html").string());
    writeFileAtomic((out / "index.html").string(), html);
    const std::string bundle = readFile((page / "viewer.js").string());
    writeFileAtomic((out / "viewer.js").string(), bundle);
    writeFileAtomic((out / "scene.js").string(), script);
    stats.bytes = html.size() + bundle.size() + script.size();
    return stats;
}

}  // namespace nephele
