#include "nephele/render/viewer_export.h"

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
    EXPECT_EQ(meta["version"], 1);

    const Lattice rho = buildDensityLattice(m, o.volume);
    EXPECT_EQ(meta["lattice"]["nx"], rho.nx);
    EXPECT_EQ(meta["lattice"]["ny"], rho.ny);
    EXPECT_EQ(meta["lattice"]["nz"], rho.nz);
    EXPECT_EQ(stats.nx, rho.nx);
    const float maxDensity = meta["lattice"]["max_density"];
    EXPECT_FLOAT_EQ(maxDensity, *std::max_element(rho.values.begin(), rho.values.end()));
    const std::vector<uint8_t> bytes = inflateBase64(scene["density"], rho.values.size());
    for (size_t i = 0; i < bytes.size(); ++i)
        ASSERT_NEAR(bytes[i] * maxDensity / 255.0f, rho.values[i], maxDensity / 510.0f + 1e-6f);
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

TEST(ViewerExport, RefusesWholeEarthAndEmptyModels) {
    CloudModel m = test::squareModel(32, 0.5f, {{{16, 16, 4}, 8, 0.3f}});
    m.projection.kind = MapProjection::Kind::equirectangular;
    EXPECT_THROW(viewerSceneScript(m, {}, {}), Error);
    CloudModel empty = test::squareModel(32, 0.5f, {});
    EXPECT_THROW(viewerSceneScript(empty, {}, {}), Error);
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
