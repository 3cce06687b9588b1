#include "nephele/render/viewer_export.h"

#include "nephele/render/atmosphere.h"
#include "nephele/render/globe.h"
#include "nephele/render/shading.h"
#include "nephele/render/tonemap.h"
#include "nephele/util/base64.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <zlib.h>
#include <nlohmann/json.hpp>

namespace nephele {
namespace {

// The JSON object of scene.js (window.nepheleScene = {...};).
nlohmann::json sceneObject(const std::string& script) {
    const size_t start = script.find('{'), end = script.rfind('}');
    return nlohmann::json::parse(script.substr(start, end - start + 1));
}

std::vector<uint8_t> inflateBase64(const std::string& text, size_t size) {
    std::vector<uint8_t> packed = base64Decode(text).value();
    std::vector<uint8_t> out(size);
    uLongf n = uLongf(size);
    EXPECT_EQ(uncompress(out.data(), &n, packed.data(), uLong(packed.size())), Z_OK);
    EXPECT_EQ(n, size);
    return out;
}

TEST(ViewerExport, SceneHoldsTheRenderersLatticeTo8Bits) {
    CloudModel m = test::squareModel(32, 0.5f, {{{16, 16, 4}, 8, 0.3f}, {{10, 12, 3}, 4, 0.6f}});
    // A detail field: the page must draw the library's lattice, detail included.
    m.detail.factor.assign(32 * 32, 1.0f);
    for (int x = 0; x < 16; ++x)
        for (int y = 0; y < 32; ++y) m.detail.factor[size_t(y) * 32 + size_t(x)] = 0.5f;
    RgbImage ground{2, 1, {0.0f, 0.2f, 1.0f, 0.5f, 0.5f, 0.5f}};
    ViewerExportOptions o;
    ViewerExportStats stats;
    const std::string script = viewerSceneScript(m, ground, o, &stats);
    ASSERT_TRUE(script.find("window.nepheleScene = {") != std::string::npos);
    const nlohmann::json scene = sceneObject(script);
    const nlohmann::json& meta = scene["meta"];
    EXPECT_EQ(meta["format"], "nephele.viewer");
    EXPECT_EQ(meta["version"], 2);
    EXPECT_EQ(meta["animation"], false);
    ASSERT_EQ(meta["frames"].size(), 1u);
    ASSERT_EQ(scene["density"].size(), 1u);
    const nlohmann::json& lattice = meta["frames"][0]["lattice"];

    const Lattice rho = buildDensityLattice(m, {0, 0, kViewerMaxNodes});  // the viewer's default budget
    EXPECT_EQ(lattice["nx"], rho.nx);
    EXPECT_EQ(lattice["ny"], rho.ny);
    EXPECT_EQ(lattice["nz"], rho.nz);
    EXPECT_EQ(stats.nx, rho.nx);
    EXPECT_FLOAT_EQ(float(meta["frames"][0]["top_km"]), cloudTopKm(m));
    EXPECT_FLOAT_EQ(float(lattice["max_density"]), *std::max_element(rho.values.begin(), rho.values.end()));
    // The 8 bits span the densities up to the 99.9th percentile of the cloud's nodes; above it clipped.
    const float scale = lattice["density_scale"];
    std::vector<float> positive;
    for (float v : rho.values)
        if (v > 0) positive.push_back(v);
    std::sort(positive.begin(), positive.end());
    EXPECT_FLOAT_EQ(scale, positive[size_t(0.999 * double(positive.size()))]);
    EXPECT_LT(scale, float(lattice["max_density"]));
    const std::vector<uint8_t> bytes = inflateBase64(scene["density"][0], rho.values.size());
    for (size_t i = 0; i < bytes.size(); ++i)
        ASSERT_NEAR(bytes[i] * scale / 255.0f, std::min(rho.values[i], scale), scale / 510.0f + 1e-6f);
    EXPECT_FLOAT_EQ(float(meta["model"]["extinction"]), defaultExtinction(m));

    // The ground in sRGB bytes, RGBA.
    const std::vector<uint8_t> rgba = inflateBase64(scene["ground"], 2 * 1 * 4);
    EXPECT_EQ(rgba[0], 0);
    EXPECT_EQ(rgba[2], 255);
    EXPECT_EQ(rgba[1], uint8_t(std::lround(linearToSrgb(0.2f) * 255.0f)));
    EXPECT_EQ(rgba[3], 255);
    // The sunlight table: white overhead, redder at the horizon.
    const nlohmann::json& sun = meta["sunlight"]["rgb"];
    const size_t top = sun.size() - 3;
    EXPECT_NEAR(float(sun[top]), 1.0f, 1e-5f);
    EXPECT_GT(float(sun[size_t(360 * 3)]), float(sun[size_t(360 * 3 + 2)]));  // 0 degrees: red > blue
    // The sky light table is the library's skylightColour: kSkyColour overhead, as at 10 degrees.
    const nlohmann::json& sky = meta["skylight"]["rgb"];
    ASSERT_EQ(sky.size(), sun.size());
    EXPECT_NEAR(float(sky[top + 2]), kSkyColour.z, 1e-6f);
    RenderOptions ten;
    ten.sunElevationDeg = 10;
    const size_t at10 = size_t((10 + 90) * 4) * 3;
    EXPECT_FLOAT_EQ(float(sky[at10]), skylightColour(ten).x);
    EXPECT_FLOAT_EQ(float(sky[at10 + 2]), skylightColour(ten).z);
}

// An animation's frames: one lattice each, all with one spacing (the coarsest any frame needs
// within the budget) and the first frame's extinction, each frame's model file named.
TEST(ViewerExport, AnAnimationHasOneLatticeAFrameWithOneSpacing) {
    std::vector<CloudModel> frames{test::squareModel(32, 0.5f, {{{16, 16, 4}, 8, 0.3f}}),
                                   test::squareModel(32, 0.5f, {{{12, 16, 6}, 10, 0.5f}, {{20, 10, 2}, 3, 0.2f}})};
    ViewerExportOptions o;
    o.volume.maxNodes = 20'000;
    o.title = "anim";
    o.frameFiles = {"some/where/anim/frame_0003.json", "some/where/anim/frame_0004.json"};
    o.firstFrame = 3;
    ViewerExportStats stats;
    const nlohmann::json scene = sceneObject(viewerSceneScript(frames, {}, o, &stats));
    const nlohmann::json& meta = scene["meta"];
    EXPECT_EQ(meta["animation"], true);
    EXPECT_EQ(meta["first_frame"], 3);
    EXPECT_EQ(stats.frames, 2);
    ASSERT_EQ(meta["frames"].size(), 2u);
    ASSERT_EQ(scene["density"].size(), 2u);
    EXPECT_EQ(meta["frames"][1]["file"], "anim/frame_0004.json");
    EXPECT_FLOAT_EQ(float(meta["model"]["extinction"]), defaultExtinction(frames[0]));
    VolumeOptions fixed = o.volume;
    for (const CloudModel& m : frames) {
        const Spacing sp = latticeSpacing(m, o.volume);
        fixed.voxelKm = std::max(fixed.voxelKm, sp.horizontal);
        fixed.voxelZKm = std::max(fixed.voxelZKm, sp.vertical);
    }
    for (size_t i = 0; i < frames.size(); ++i) {
        const nlohmann::json& lattice = meta["frames"][i]["lattice"];
        const Lattice rho = buildDensityLattice(frames[i], fixed);
        EXPECT_LE(int64_t(rho.nx) * rho.ny * rho.nz, o.volume.maxNodes);
        EXPECT_EQ(lattice["nz"], rho.nz);
        EXPECT_FLOAT_EQ(float(lattice["voxel"][0]), fixed.voxelKm);
        EXPECT_FLOAT_EQ(float(lattice["voxel"][2]), fixed.voxelZKm);
        const std::vector<uint8_t> bytes = inflateBase64(scene["density"][i], rho.values.size());
        const float scale = lattice["density_scale"];
        for (size_t k = 0; k < bytes.size(); ++k)
            ASSERT_NEAR(bytes[k] * scale / 255.0f, std::min(rho.values[k], scale), scale / 510.0f + 1e-6f);
    }
    // A frame the viewer cannot show is named by its file.
    frames[1].metaballs.clear();
    try {
        viewerSceneScript(frames, {}, o);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("frame_0004.json: the model has no metaballs"), std::string::npos)
            << e.what();
    }
}

TEST(ViewerExport, RefusesGeostationaryAndEmptyModels) {
    CloudModel m = test::squareModel(32, 0.5f, {{{16, 16, 4}, 8, 0.3f}});
    m.projection.kind = MapProjection::Kind::geostationary;
    EXPECT_THROW(viewerSceneScript(m, {}, {}), Error);
    CloudModel empty = test::squareModel(32, 0.5f, {});
    EXPECT_THROW(viewerSceneScript(empty, {}, {}), Error);
    empty.projection.kind = MapProjection::Kind::equirectangular;
    EXPECT_THROW(viewerSceneScript(empty, {}, {}), Error);
}

// A whole-Earth model: the page draws the globe renderer's own lattice in map space (24 levels,
// footprints across the date line on both sides), and the library's transmittance table and sky
// light, so that it does not restate the atmosphere's physics.
TEST(ViewerExport, AWholeEarthModelGivesTheGlobesLatticeAndAtmosphere) {
    CloudModel m;
    m.width = 128;
    m.height = 64;
    m.pixelSizeKm = mapPixelSizeKm(m.width);
    m.verticalScale = 0.02f;
    m.projection.kind = MapProjection::Kind::equirectangular;
    m.synthesis.backgroundValue = 0.1f;
    m.metaballs = {{{1.0f, 30.0f, 0.1f}, 5.0f, 0.8f}, {{70.0f, 20.0f, 0.2f}, 3.0f, 0.5f}};  // the first across x = 0
    RgbImage ground{4, 2, std::vector<float>(24, 0.25f)};
    ViewerExportOptions o;
    o.volume.maxNodes = 200'000;
    o.groundName = "bmng.png";
    ViewerExportStats stats;
    const nlohmann::json scene = sceneObject(viewerSceneScript(m, ground, o, &stats));
    const nlohmann::json& meta = scene["meta"];
    EXPECT_EQ(meta["format"], "nephele.viewer");
    EXPECT_EQ(meta["defaults"]["view"], "globe");
    EXPECT_DOUBLE_EQ(double(meta["defaults"]["altitude"]), GlobeOptions{}.altitudeKm);
    EXPECT_DOUBLE_EQ(double(meta["globe"]["lon_west"]), -180.0);
    EXPECT_EQ(meta["ground"]["file"], "bmng.png");

    // The lattice: globe.cpp's, 24 levels of the cloud top, within the node budget.
    const nlohmann::json& L = meta["lattice"];
    const int nx = L["nx"], ny = L["ny"], nz = L["nz"];
    EXPECT_EQ(stats.nx, nx);
    EXPECT_LE(int64_t(nx) * ny * nz, o.volume.maxNodes);
    EXPECT_FLOAT_EQ(float(L["voxel"][2]), globeVolumeOptions(m, {}).voxelZKm);
    EXPECT_LT(float(L["origin"][0]), 0.0f);  // the metaball across the date line, west of x = 0
    VolumeOptions same{float(L["voxel"][0]), float(L["voxel"][2]), o.volume.maxNodes};
    const Lattice rho = globeDensityLattice(m, same);
    ASSERT_EQ(rho.nx, nx);
    ASSERT_EQ(rho.nz, nz);
    const float maxDensity = L["max_density"];
    const std::vector<uint8_t> bytes = inflateBase64(scene["density"], rho.values.size());
    for (size_t i = 0; i < bytes.size(); ++i)
        ASSERT_NEAR(bytes[i] * maxDensity / 255.0f, rho.values[i], maxDensity / 510.0f + 1e-6f);
    // Both copies of the metaball across the edge: density near x = 0 and near x = width.
    const float W = float(m.width * m.pixelSizeKm), y = 30.5f * float(m.pixelSizeKm), z = 0.1f * float(m.pixelSizeKm);
    EXPECT_GT(rho.sample({2.0f * float(m.pixelSizeKm), y, z}), 0.0f);
    EXPECT_GT(rho.sample({W - 2.0f * float(m.pixelSizeKm), y, z}), 0.0f);

    // The transmittance table, to 16 bits: the library's nodes.
    const TransmittanceTable& air = earthTransmittance();
    const int nh = meta["transmittance"]["altitudes"], nmu = meta["transmittance"]["directions"];
    ASSERT_EQ(nh, TransmittanceTable::kAltitudes);
    const std::vector<uint8_t> t = inflateBase64(scene["transmittance"], size_t(nh) * size_t(nmu) * 6);
    auto node = [&](int i, int j, int c) {
        const size_t at = ((size_t(i) * size_t(nmu) + size_t(j)) * 3 + size_t(c)) * 2;
        return float(t[at] | (t[at + 1] << 8)) / 65535.0f;
    };
    for (int i : {0, 40, nh - 1})
        for (int j : {0, 200, 300, nmu - 1}) {
            const Vec3 v = air.node(i, j);
            EXPECT_NEAR(node(i, j, 0), v.x, 1e-5f);
            EXPECT_NEAR(node(i, j, 2), v.z, 1e-5f);
        }
    EXPECT_NEAR(node(0, nmu - 1, 2), air.at(0.0f, 1.0f).z, 1e-5f);  // overhead from the ground
    EXPECT_EQ(node(0, 0, 1), 0.0f);                                 // straight down: the ground

    // The sky light, skyLight's, with and without the air.
    const nlohmann::json& sky = meta["skylight"];
    const size_t at10 = size_t((10 + 90) * 4) * 3, at90 = size_t(180 * 4) * 3;
    const float mu10 = std::sin(10.0f * 3.14159265f / 180.0f);
    EXPECT_NEAR(float(sky["rgb"][at10 + 2]), skyLight(mu10, true).z, 1e-5f);
    EXPECT_NEAR(float(sky["rgb_no_air"][at90 + 1]), kSkyColour.y, 1e-6f);
    EXPECT_EQ(float(sky["rgb_no_air"][0]), 0.0f);  // the sun straight below: night
    EXPECT_FLOAT_EQ(float(meta["atmosphere"]["rayleigh_scattering"][2]), air.atmosphere().rayleighScattering.z);
    EXPECT_FLOAT_EQ(float(meta["model"]["extinction"]), defaultExtinction(m));
}

TEST(ViewerExport, NeedsTheBuiltPage) {
    test::TempDir dir;
    CloudModel m = test::squareModel(32, 0.5f, {{{16, 16, 4}, 8, 0.3f}});
    ViewerExportOptions o;
    o.pageDir = dir.file("no_page");
    EXPECT_THROW(exportViewer(m, {}, dir.file("out"), o), Error);
    EXPECT_FALSE(std::filesystem::exists(dir.file("out")));
}

}  // namespace
}  // namespace nephele
