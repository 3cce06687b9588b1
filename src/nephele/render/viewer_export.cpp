#include "nephele/render/viewer_export.h"

#include "nephele/render/render_options.h"
#include "nephele/render/shading.h"
#include "nephele/render/viewer_globe.h"
#include "nephele/render/viewer_streams.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace nephele {

namespace {

namespace fs = std::filesystem;

// The sunlight table's range and step over the sun's elevation, degrees.
constexpr float kSunTableFromDeg = -90.0f, kSunTableStepDeg = 0.25f;
constexpr int kSunTableEntries = 721;

nlohmann::json vec(Vec3 v) { return nlohmann::json::array({v.x, v.y, v.z}); }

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

}  // namespace

std::string viewerSceneScript(const CloudModel& model, const RgbImage& ground, const ViewerExportOptions& options,
                              ViewerExportStats* stats) {
    if (model.projection.wraps()) {
        GlobeLatticeStats lattice;
        std::string script =
            viewerGlobeScript(model, ground, {options.volume, options.title, options.groundName}, &lattice);
        if (stats) {
            stats->nx = lattice.nx;
            stats->ny = lattice.ny;
            stats->nz = lattice.nz;
            stats->voxelKm = lattice.voxelKm;
        }
        return script;
    }
    if (model.projection.isGeostationary())
        throw Error(
            "a geostationary disk: its columns are the satellite's lines of sight, which the viewer's flat field "
            "would stand upright; use nephele render --view globe (or --view satellite)");
    if (model.metaballs.empty()) throw Error("the model has no metaballs: nothing for the viewer to show");

    // The renderer's lattice (Eq. 1 with the detail field), to 8 bits of its maximum.
    const Lattice rho = buildDensityLattice(model, options.volume);
    float maxDensity = 0;
    for (float v : rho.values) maxDensity = std::max(maxDensity, v);
    std::vector<uint8_t> density(rho.values.size());
    const float toByte = maxDensity > 0 ? 255.0f / maxDensity : 0.0f;
    for (size_t i = 0; i < density.size(); ++i)
        density[i] = uint8_t(std::clamp(std::lround(rho.values[i] * toByte), 0L, 255L));

    const std::vector<uint8_t> rgba = srgbaBytes(ground);  // the ground in sRGB

    const RenderOptions defaults;
    // The sunlight's and the sky light's colours by the sun's elevation, from the library itself
    // (sunlightColour, skylightColour), so the page does not restate their physics.
    nlohmann::json sunlight = nlohmann::json::array(), sky = nlohmann::json::array();
    for (int i = 0; i < kSunTableEntries; ++i) {
        RenderOptions o;
        o.sunElevationDeg = kSunTableFromDeg + kSunTableStepDeg * float(i);
        const Vec3 c = sunlightColour(o), k = skylightColour(o);
        for (float v : {c.x, c.y, c.z}) sunlight.push_back(v);
        for (float v : {k.x, k.y, k.z}) sky.push_back(v);
    }

    nlohmann::json meta;
    meta["format"] = "nephele.viewer";
    meta["version"] = 1;
    meta["title"] = options.title;
    meta["model"] = {{"width", model.width},
                     {"height", model.height},
                     {"pixel_size_km", model.pixelSizeKm},
                     {"field_km", {model.width * model.pixelSizeKm, model.height * model.pixelSizeKm}},
                     {"top_km", cloudTopKm(model)},
                     {"extinction", defaultExtinction(model)},
                     {"metaballs", model.metaballs.size()},
                     {"detail", !model.detail.empty()}};
    meta["lattice"] = {{"nx", rho.nx},
                       {"ny", rho.ny},
                       {"nz", rho.nz},
                       {"origin", vec(rho.origin)},
                       {"voxel", vec(rho.voxel)},
                       {"max_density", maxDensity}};
    meta["ground"] = {{"width", ground.width}, {"height", ground.height}, {"mean", vec(meanColour(ground))}};
    meta["sunlight"] = {{"from_deg", kSunTableFromDeg}, {"step_deg", kSunTableStepDeg}, {"rgb", sunlight}};
    meta["skylight"] = {{"from_deg", kSunTableFromDeg}, {"step_deg", kSunTableStepDeg}, {"rgb", sky}};
    meta["constants"] = {{"sun_irradiance", kSunIrradiance},
                         {"sky_colour", vec(kSkyColour)},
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
                        {"multiple_scattering", "column"},
                        {"ambient", defaults.ambient},
                        {"exposure", defaults.exposureEv},
                        {"step_voxels", defaults.stepVoxels},
                        {"vertical_exaggeration", defaults.verticalExaggeration}};

    std::string script =
        "// nephele view: the scene the page draws (docs/viewer.md). Written by nephele; do not edit.\n";
    script += "window.nepheleScene = {\"meta\": " + meta.dump() + ",\n\"density\": \"" + deflateBase64(density) +
              "\",\n\"ground\": \"" + deflateBase64(rgba) + "\"};\n";
    if (stats) {
        stats->nx = rho.nx;
        stats->ny = rho.ny;
        stats->nz = rho.nz;
        stats->voxelKm = rho.voxel;
    }
    return script;
}

ViewerExportStats exportViewer(const CloudModel& model, const RgbImage& ground, const std::string& outDir,
                               const ViewerExportOptions& options) {
    const fs::path page(options.pageDir);
    for (const char* name : {"index.html", "viewer.js"})
        if (!fs::is_regular_file(page / name))
            throw fileError(options.pageDir, fmt::format("has no {}: the viewer's page was not built (web/, needs "
                                                         "node and npm at build time; docs/viewer.md)",
                                                         name));
    ViewerExportStats stats;
    const std::string script = viewerSceneScript(model, ground, options, &stats);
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
