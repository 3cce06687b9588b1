// nephele's light against Blender Cycles' path tracing, without Blender: the Cycles block
// averages are stored in tests/data/light/cycles_blocks.json with the models they were rendered
// from (made by `python3 scripts/light_check.py --reference-out tests/data/light`, which
// also runs Cycles live; docs/light-check.md; each case records its samples: 8x the script's
// base, 16x at a 10 degree sun, Monte Carlo noise 1.1-2.7%). Each case is rendered again here
// and compared on 4x4 blocks of cloud pixels: single scattering (--octaves 1) within 2% mean
// ratio (the goal of issue 15). The default multiple scattering (independent columns,
// delta-Eddington, each slab facing the side the sunlight comes in by, made exact for one
// homogeneous slab by the Monte Carlo table of slab_factor.h: --multiple-scattering faces) meets
// the goal (mean ratio within 5%, relative RMS <= 10%; docs/light-check.md has the table) in 9 of
// the 10 cases; it is held to what it reaches today with some margin: within 6% and <= 11%, and on
// the thick cloud (1.088, 11.3%: light leaving thick towers through their sides, which no column
// sees) within 10% and <= 13%. The columns lit through their tops (--multiple-scattering column,
// with the same table; what the browser viewer draws) are held to the former default's bounds, a
// mean ratio within 16% and a relative RMS <= 18% from 30 to 90 degrees of sun elevation and
// within 25% and <= 31% at 10 degrees, except on Teddy's towers under a 10 degree sun, lit
// through their sides, where they are 0.74: there they must be at least 15% darker than the
// default (why faces is the default). The former default (the octaves of Wrenninge et al., 1.3x
// to 4.5x too bright on thin cloud, 0.55x on thick) misses those bounds in every case, so the test
// fails if the multiple scattering were that wrong. Whether each case meets the goal is printed.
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
    const bool thick = GetParam() == "teddy_thick:above:60";
    EXPECT_LE(std::abs(multiple.meanRatio - 1), thick ? 0.10 : 0.06)
        << "mean ratio " << multiple.meanRatio << ", relative RMS " << multiple.relRms;
    EXPECT_LE(multiple.relRms, thick ? 0.13 : 0.11)
        << "mean ratio " << multiple.meanRatio << ", relative RMS " << multiple.relRms;

    // The former default's bounds, which the columns lit through their tops keep and the octaves
    // miss.
    const bool lowSun = o.sunElevationDeg < 20;
    const double meanBound = lowSun ? 0.25 : 0.16, rmsBound = lowSun ? 0.31 : 0.18;
    const auto within = [&](const Score& sc) {
        return std::abs(sc.meanRatio - 1) <= meanBound && sc.relRms <= rmsBound;
    };
    o.multipleScattering = MultipleScattering::column;
    const Score column = score(model, c, o, "multiple");
    if (GetParam() == "teddy:above:10") {
        EXPECT_LT(column.meanRatio, 0.85 * multiple.meanRatio)
            << "the columns " << column.meanRatio << ", the default " << multiple.meanRatio;
    } else {
        EXPECT_TRUE(within(column)) << "mean ratio " << column.meanRatio << ", relative RMS " << column.relRms;
    }

    o.multipleScattering = MultipleScattering::octaves;  // the former default fails the check
    const Score octaves = score(model, c, o, "multiple");
    EXPECT_FALSE(within(octaves)) << "mean ratio " << octaves.meanRatio << ", relative RMS " << octaves.relRms;

    const auto goal = [](const Score& sc) { return std::abs(sc.meanRatio - 1) <= 0.05 && sc.relRms <= 0.10; };
    std::printf(
        "%s: %d blocks; single %.4f (rms %.4f); default (faces) %.4f (rms %.4f; goal %s); column %.4f (rms %.4f; "
        "goal %s); octaves %.3f (rms %.3f)\n",
        GetParam().c_str(), single.blocks, single.meanRatio, single.relRms, multiple.meanRatio, multiple.relRms,
        goal(multiple) ? "met" : "not met", column.meanRatio, column.relRms, goal(column) ? "met" : "not met",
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
