// nephele's light against Blender Cycles' path tracing, without Blender: the Cycles block
// averages are stored in tests/data/light/cycles_blocks.json with the models they were rendered
// from (made by `python3 scripts/light_check.py --reference-out tests/data/light`, which
// also runs Cycles live; docs/light-check.md; each case records its samples: 8x the script's
// base, 16x at a 10 degree sun, Monte Carlo noise 1.1-2.7%). Each case is rendered again here
// and compared on 4x4 blocks of cloud pixels: single scattering (--octaves 1) within 2% mean
// ratio (the goal of issue 15). The default multiple scattering (independent columns,
// delta-Eddington) does NOT reach the goal in every case (mean ratio within 5%, relative RMS
// <= 10%; docs/light-check.md has the table): it is held to what it reaches today with some
// margin, a mean ratio within 16% and a relative RMS <= 18% from 30 to 90 degrees of sun
// elevation (worst now: 0.879, 13.9%) and within 25% and <= 31% at 10 degrees (0.792, 24.5%),
// which the former default (the octaves of Wrenninge et al., 1.3x to 4.5x too bright on thin
// cloud, 0.55x on thick) misses in every case, so the test fails if the multiple scattering were
// that wrong. The columns with each
// slab facing the side the sunlight comes in by (--multiple-scattering faces) are held to the same
// bounds, and within 10% at Teddy's 10 degree sun, where the columns are 21% too dark. Whether each
// case meets the goal is printed.
#include "nephele/core/model.h"
#include "nephele/render/render.h"
#include "nephele/util/file_io.h"
#include "test_util.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace nephele {
namespace {

struct Score {
    double meanRatio = 0, relRms = 0;
    int blocks = 0;
};

struct Case {
    std::string name;
    const nlohmann::json* spec;
};

const nlohmann::json& references() {
    static const nlohmann::json j = nlohmann::json::parse(readFile(test::testData("light/cycles_blocks.json")));
    return j;
}

GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(LightReference);

RenderOptions caseOptions(const nlohmann::json& c) {
    RenderOptions o;
    const std::string size = c["size"];
    std::sscanf(size.c_str(), "%dx%d", &o.width, &o.height);
    o.view = c["view"] == "above" ? View::satellite : View::oblique;
    if (c["view"] == "oblique") o.obliqueElevationDeg = c["oblique_elevation"];
    o.sunElevationDeg = c["sun_elevation"];
    o.sunAzimuthDeg = c["sun_azimuth"];
    o.extinction = float(c["extinction"]);
    o.ambient = 0;
    o.sunlightThroughAir = false;  // --no-atmosphere
    return o;
}

// nephele's render of the case against the stored Cycles blocks of kind ("single" or "multiple").
Score score(const CloudModel& model, const nlohmann::json& c, const RenderOptions& o, const std::string& kind) {
    const RgbImage img = renderModel(model, RgbImage{}, o).radiance;  // no ground (--ground none)
    const nlohmann::json& ref = c[kind];
    const int bw = ref["width"], bh = ref["height"], block = references()["block"];
    const double cloud = references()["cloud"];
    EXPECT_EQ(img.width / block, bw);
    EXPECT_EQ(img.height / block, bh);
    Score s;
    double sum = 0, sq = 0;
    for (int by = 0; by < bh; ++by)
        for (int bx = 0; bx < bw; ++bx) {
            const size_t b = size_t(by) * size_t(bw) + size_t(bx);
            const double want = ref["mean"][b], least = ref["min"][b];
            if (!(least > cloud) || !(want > 0)) continue;
            double got = 0;
            for (int y = by * block; y < (by + 1) * block; ++y)
                for (int x = bx * block; x < (bx + 1) * block; ++x)
                    for (int ch = 0; ch < 3; ++ch) got += img.rgb[(size_t(y) * size_t(img.width) + size_t(x)) * 3 + ch];
            got /= 3.0 * block * block;
            const double r = got / want;
            sum += r;
            sq += (r - 1) * (r - 1);
            ++s.blocks;
        }
    if (s.blocks > 0) {
        s.meanRatio = sum / s.blocks;
        s.relRms = std::sqrt(sq / s.blocks);
    }
    return s;
}

class LightReference : public ::testing::TestWithParam<std::string> {};

TEST_P(LightReference, MatchesCyclesPathTracing) {
    const nlohmann::json& c = references()["cases"][GetParam()];
    const CloudModel model = readModel(test::testData("light/" + std::string(c["model"])));
    RenderOptions o = caseOptions(c);

    o.octaves = 1;  // single scattering against Cycles with no volume bounce
    const Score single = score(model, c, o, "single");
    ASSERT_GT(single.blocks, 10);
    EXPECT_NEAR(single.meanRatio, 1.0, 0.02);

    o.octaves = RenderOptions{}.octaves;  // the default multiple scattering against 128 bounces
    const Score multiple = score(model, c, o, "multiple");
    const bool lowSun = o.sunElevationDeg < 20;
    const double meanBound = lowSun ? 0.25 : 0.16, rmsBound = lowSun ? 0.31 : 0.18;
    const auto within = [&](const Score& sc) {
        return std::abs(sc.meanRatio - 1) <= meanBound && sc.relRms <= rmsBound;
    };
    EXPECT_TRUE(within(multiple)) << "mean ratio " << multiple.meanRatio << ", relative RMS " << multiple.relRms;

    // The columns with each slab facing the side the sunlight comes in by (--multiple-scattering
    // faces): within the same bounds, and on Teddy's towers under a 10 degree sun, lit through
    // their sides, within 10% in mean where the columns are 21% too dark (0.792; faces 0.951).
    o.multipleScattering = MultipleScattering::faces;
    const Score faces = score(model, c, o, "multiple");
    EXPECT_TRUE(within(faces)) << "mean ratio " << faces.meanRatio << ", relative RMS " << faces.relRms;
    if (GetParam() == "teddy:above:10") {
        EXPECT_NEAR(faces.meanRatio, 1.0, 0.1);
    }

    o.multipleScattering = MultipleScattering::octaves;  // the former default fails the check
    const Score octaves = score(model, c, o, "multiple");
    EXPECT_FALSE(within(octaves)) << "mean ratio " << octaves.meanRatio << ", relative RMS " << octaves.relRms;

    const auto goal = [](const Score& sc) { return std::abs(sc.meanRatio - 1) <= 0.05 && sc.relRms <= 0.10; };
    std::printf(
        "%s: %d blocks; single %.4f (rms %.4f); multiple %.4f (rms %.4f; goal %s); faces %.4f (rms %.4f; goal "
        "%s); octaves %.3f (rms %.3f)\n",
        GetParam().c_str(), single.blocks, single.meanRatio, single.relRms, multiple.meanRatio, multiple.relRms,
        goal(multiple) ? "met" : "not met", faces.meanRatio, faces.relRms, goal(faces) ? "met" : "not met",
        octaves.meanRatio, octaves.relRms);
}

std::vector<std::string> caseNames() {
    std::vector<std::string> names;
    for (auto it = references()["cases"].begin(); it != references()["cases"].end(); ++it) names.push_back(it.key());
    return names;
}

INSTANTIATE_TEST_SUITE_P(Cases, LightReference, ::testing::ValuesIn(caseNames()),
                         [](const ::testing::TestParamInfo<std::string>& param) {
                             std::string n = param.param;
                             for (char& ch : n)
                                 if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                             return n;
                         });

}  // namespace
}  // namespace nephele
