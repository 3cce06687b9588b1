#include "nephele/render/viewer_globe.h"

#include "nephele/render/atmosphere.h"
#include "nephele/render/globe.h"
#include "nephele/render/render_options.h"
#include "nephele/render/shading.h"
#include "nephele/render/viewer_streams.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <nlohmann/json.hpp>

namespace nephele {

std::string viewerGlobeScript(const CloudModel& model, const RgbImage& ground, const GlobeSceneOptions& options,
                              GlobeLatticeStats* stats) {
    if (!model.projection.wraps()) throw Error("the viewer's globe needs a whole-Earth (equirectangular) model");
    if (model.metaballs.empty()) throw Error("the model has no metaballs: nothing for the viewer to show");

    // The renderer's lattice in map space with its 24 levels, the horizontal spacing coarser
    // until it fits the viewer's node budget (latticeSpacing would coarsen both).
    VolumeOptions volume = options.volume;
    if (volume.voxelZKm <= 0) volume.voxelZKm = globeVolumeOptions(model, {}).voxelZKm;
    if (volume.voxelKm <= 0) {
        CloudModel flat = model;  // the extent globeDensityLattice covers
        flat.projection = {};
        flat.metaballs = wrappedMetaballs(model);
        volume.voxelKm = float(model.pixelSizeKm);
        while (latticeSpacing(flat, volume).vertical > volume.voxelZKm) volume.voxelKm *= 1.02f;
    }
    const Lattice rho = globeDensityLattice(model, volume);
    float maxDensity = 0;
    for (float v : rho.values) maxDensity = std::max(maxDensity, v);
    const std::vector<uint8_t> density = densityBytes(rho.values, maxDensity);

    // The atmosphere's transmittance table as the library computes it, to 16 bits, rows of
    // directions by altitude (TransmittanceTable::node), RGB.
    const TransmittanceTable& air = earthTransmittance();
    constexpr int kH = TransmittanceTable::kAltitudes, kMu = TransmittanceTable::kDirections;
    std::vector<uint8_t> table(size_t(kH) * kMu * 3 * 2);
    for (int i = 0; i < kH; ++i)
        for (int j = 0; j < kMu; ++j) {
            const Vec3 t = air.node(i, j);
            const float c[3] = {t.x, t.y, t.z};
            for (int k = 0; k < 3; ++k) {
                const auto v = uint16_t(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 65535.0f));
                const size_t at = ((size_t(i) * kMu + size_t(j)) * 3 + size_t(k)) * 2;
                table[at] = uint8_t(v & 0xff);  // little-endian, as the page's Uint16Array reads it
                table[at + 1] = uint8_t(v >> 8);
            }
        }

    // The sky light where the sun stands at each elevation (skyLight), with and without the air.
    nlohmann::json skyAir = nlohmann::json::array(), skyNoAir = nlohmann::json::array();
    for (int i = 0; i < kElevationTableEntries; ++i) {
        const float mu =
            std::sin((kElevationTableFromDeg + kElevationTableStepDeg * float(i)) * std::numbers::pi_v<float> / 180.0f);
        const Vec3 a = skyLight(mu, true), b = skyLight(mu, false);
        for (float v : {a.x, a.y, a.z}) skyAir.push_back(v);
        for (float v : {b.x, b.y, b.z}) skyNoAir.push_back(v);
    }

    const RenderOptions defaults;
    const GlobeOptions& globe = defaults.globe;
    const Atmosphere& a = air.atmosphere();
    nlohmann::json meta;
    meta["format"] = "nephele.viewer";
    meta["version"] = 2;  // the scenes' one version (the flat ones gained frames in 2); "globe" tells them apart
    meta["title"] = options.title;
    meta["globe"] = {{"lon_west", model.projection.lonWestDeg},
                     {"width_km", model.width * model.pixelSizeKm},
                     {"height_km", model.height * model.pixelSizeKm},
                     {"earth_radius_km", kEarthRadiusKm},
                     {"pole_blend_deg", {kPoleBlendFromDeg, kPoleBlendToDeg}},
                     {"pole_ring_deg", kPoleRingDeg},
                     {"sun_shift_max_km", kSunShiftMaxKm},
                     {"min_sun_cosine", kMinSunCosine}};
    meta["model"] = {{"width", model.width},
                     {"height", model.height},
                     {"pixel_size_km", model.pixelSizeKm},
                     {"top_km", cloudTopKm(model)},
                     {"extinction", defaultExtinction(model)},
                     {"metaballs", model.metaballs.size()},
                     {"detail", !model.detail.empty()}};
    meta["lattice"] = {{"nx", rho.nx},
                       {"ny", rho.ny},
                       {"nz", rho.nz},
                       {"origin", jsonVec(rho.origin)},
                       {"voxel", jsonVec(rho.voxel)},
                       {"max_density", maxDensity}};
    meta["ground"] = {{"width", ground.width},
                      {"height", ground.height},
                      {"mean", jsonVec(ground.rgb.empty() ? Vec3{0.2f, 0.2f, 0.2f} : meanColour(ground))},
                      {"file", options.groundName}};
    meta["atmosphere"] = {{"ground_radius_km", a.groundRadiusKm},
                          {"top_km", a.topKm},
                          {"rayleigh_scattering", jsonVec(a.rayleighScattering)},
                          {"rayleigh_scale_km", a.rayleighScaleKm},
                          {"mie_scattering", a.mieScattering},
                          {"mie_extinction", a.mieExtinction},
                          {"mie_scale_km", a.mieScaleKm},
                          {"mie_g", a.mieG},
                          {"ozone_absorption", jsonVec(a.ozoneAbsorption)},
                          {"ozone_centre_km", a.ozoneCentreKm},
                          {"ozone_half_width_km", a.ozoneHalfWidthKm}};
    meta["transmittance"] = {{"altitudes", kH}, {"directions", kMu}, {"scale", 65535}};
    meta["skylight"] = {{"from_deg", kElevationTableFromDeg},
                        {"step_deg", kElevationTableStepDeg},
                        {"rgb", skyAir},
                        {"rgb_no_air", skyNoAir}};
    meta["slab"] = slabTableJson();
    meta["constants"] = {{"sun_irradiance", kSunIrradiance}, {"octave_a", kOctaveA}, {"octave_c", kOctaveC}};
    meta["defaults"] = {{"view", "globe"},
                        {"width", 1024},
                        {"height", 1024},
                        {"fov", 0},
                        {"eye_latlon", {globe.eyeLatDeg, globe.eyeLonDeg}},
                        {"altitude", globe.altitudeKm},
                        {"sun_latlon", {globe.sunLatDeg, globe.sunLonDeg}},
                        {"albedo", defaults.albedo},
                        {"g", defaults.g},
                        {"octaves", defaults.octaves},
                        {"multiple_scattering", multipleScatteringName(defaults.multipleScattering)},
                        {"ambient", defaults.ambient},
                        {"exposure", defaults.exposureEv},
                        {"vertical_exaggeration", defaults.verticalExaggeration}};

    std::string script =
        "// nephele view: the globe the page draws (docs/viewer.md). Written by nephele; do not edit.\n";
    script += "window.nepheleScene = {\"meta\": " + meta.dump() + ",\n\"density\": \"" + deflateBase64(density) +
              "\",\n\"ground\": \"" + deflateBase64(srgbaBytes(ground)) + "\",\n\"transmittance\": \"" +
              deflateBase64(table) + "\"};\n";
    if (stats) {
        stats->nx = rho.nx;
        stats->ny = rho.ny;
        stats->nz = rho.nz;
        stats->voxelKm = rho.voxel;
    }
    return script;
}

}  // namespace nephele
