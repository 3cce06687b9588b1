#include "nephele/animate/flow.h"
#include "nephele/animate/optical_flow.h"
#include "nephele/io/flow_file.h"

#include "nephele/util/error.h"
#include "test_util.h"

#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

namespace nephele {
namespace {

Bezier straight(Vec2 a, Vec2 b) {
    return {{a,
             {a[0] + (b[0] - a[0]) / 3, a[1] + (b[1] - a[1]) / 3},
             {a[0] + 2 * (b[0] - a[0]) / 3, a[1] + 2 * (b[1] - a[1]) / 3},
             b}};
}

TEST(CurveFlow, StraightCurveGivesItsTangentInsideDAndZeroOutside) {
    std::vector<FlowCurve> curves{straight({10, 50}, {90, 50})};  // 80 px per interval, eastward
    Vec2 near = curveFlow(curves, 20, {40, 60});
    EXPECT_NEAR(near[0], 80, 1e-3);
    EXPECT_NEAR(near[1], 0, 1e-3);
    Vec2 far = curveFlow(curves, 20, {40, 75});
    EXPECT_EQ(far[0], 0);
    EXPECT_EQ(far[1], 0);
}

TEST(CurveFlow, TwoCurvesBlendByEq9And10) {
    std::vector<FlowCurve> curves{straight({0, 40}, {60, 40}), straight({30, 0}, {30, 90})};  // (60, 0) and (0, 90)
    const float D = 30;
    Vec2 q{20, 50};  // 10 from the first, 10 from the second
    float d1 = 10, d2 = 10;
    float a1 = 1 - (d1 / D) * (d1 / D), a2 = 1 - (d2 / D) * (d2 / D);
    Vec2 v = curveFlow(curves, D, q);
    EXPECT_NEAR(v[0], (a1 * 60 + a2 * 0) / (a1 + a2), 1e-2);
    EXPECT_NEAR(v[1], (a1 * 0 + a2 * 90) / (a1 + a2), 1e-2);
    Vec2 q2{24, 44};  // 4 from the first, 6 from the second: unequal weights
    float b1 = 1 - (4 / D) * (4 / D), b2 = 1 - (6 / D) * (6 / D);
    Vec2 w = curveFlow(curves, D, q2);
    EXPECT_NEAR(w[0], b1 * 60 / (b1 + b2), 1e-2);
    EXPECT_NEAR(w[1], b2 * 90 / (b1 + b2), 1e-2);
}

TEST(ClosestPoint, AgreesWithDenseSampling) {
    Bezier c{{Vec2{0, 0}, Vec2{30, 80}, Vec2{70, -40}, Vec2{100, 20}}};
    for (Vec2 q : {Vec2{50, 10}, Vec2{-5, 3}, Vec2{80, 60}, Vec2{101, 25}}) {
        float best = 1e9f;
        for (int i = 0; i <= 100000; ++i) {
            Vec2 b = c.at(float(i) / 100000);
            best = std::min(best, std::hypot(b[0] - q[0], b[1] - q[1]));
        }
        EXPECT_NEAR(closestPoint(c, q).distance, best, 1e-2) << q[0] << "," << q[1];
    }
}

TEST(FlowFiles, SvgAndJsonOfTheSamePathGiveTheSameFlow) {
    // The SVG is drawn at half the image's scale (viewBox 0 0 100 50 over a 200 x 100 image),
    // uses relative commands and a translated group.
    std::string svg = R"svg(<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 50">
      <g transform="translate(5,0)"><path d="m 5 10 c 10 0 20 10 30 10 l 20 5"/></g></svg>)svg";
    std::vector<FlowCurve> fromSvg = readFlowSvgText(svg, "flow.svg", 200, 100);
    std::istringstream json(R"({"format": "nephele.flow", "version": 1, "curves": [
      [[20, 20], [40, 20], [60, 40], [80, 40], [93.3333, 43.3333], [106.6667, 46.6667], [120, 50]]]})");
    std::vector<FlowCurve> fromJson = readFlowJson(json, "flow.json");
    // One curve of two segments each (a path, and 3n + 1 points, are one curve of Eq. 9-10).
    ASSERT_EQ(fromSvg.size(), 1u);
    ASSERT_EQ(fromJson.size(), 1u);
    ASSERT_EQ(fromSvg[0].segments().size(), 2u);
    ASSERT_EQ(fromJson[0].segments().size(), 2u);
    for (Vec2 q : {Vec2{30, 25}, Vec2{70, 45}, Vec2{110, 40}, Vec2{150, 90}}) {
        Vec2 a = curveFlow(fromSvg, 25, q), b = curveFlow(fromJson, 25, q);
        EXPECT_NEAR(a[0], b[0], 1e-2);
        EXPECT_NEAR(a[1], b[1], 1e-2);
    }
}

TEST(CurveFlow, AStraightCurveOfTwoSegmentsMovesAMetaballByItsLengthPerInterval) {
    // (0, 50) -> (30, 50) -> (120, 50): L = 120 px in segments of 30 and 90. Traced once per
    // interval as one curve, it moves a metaball on it by L, whatever the split.
    std::vector<FlowCurve> curves{FlowCurve({straight({0, 50}, {30, 50}), straight({30, 50}, {120, 50})})};
    EXPECT_NEAR(curves[0].length(), 120, 1e-3);
    for (Vec2 q : {Vec2{10, 50}, Vec2{30, 55}, Vec2{100, 45}}) {
        Vec2 v = curveFlow(curves, 40, q);
        EXPECT_NEAR(v[0], 120, 1e-2) << q[0];
        EXPECT_NEAR(v[1], 0, 1e-3) << q[0];
    }
    Flow flow;
    flow.curves = curves;
    flow.influence = 40;
    Vec2 moved = advect(flow, {10, 50}, 1.0f);
    EXPECT_NEAR(moved[0] - 10, 120, 1e-2);
    EXPECT_NEAR(moved[1], 50, 1e-3);
    // The same curve read from a flow file: 7 points (JSON) and one SVG path.
    std::istringstream json(R"({"format": "nephele.flow", "version": 1, "curves": [
      [[0, 50], [10, 50], [20, 50], [30, 50], [60, 50], [90, 50], [120, 50]]]})");
    flow.curves = readFlowJson(json, "flow.json");
    EXPECT_NEAR(advect(flow, {10, 50}, 1.0f)[0] - 10, 120, 1e-2);
    flow.curves =
        readFlowSvgText("<svg viewBox='0 0 200 100'><path d='M 0 50 H 30 L 120 50'/></svg>", "flow.svg", 200, 100);
    ASSERT_EQ(flow.curves.size(), 1u);
    EXPECT_NEAR(advect(flow, {10, 50}, 1.0f)[0] - 10, 120, 1e-2);
}

TEST(CurveFlow, Eq10WeighsEachCurveOnceHoweverManySegmentsItHas) {
    // A: (0, 50) -> (30, 50) -> (60, 50), two segments (60 px per interval, east); B: one segment
    // x = 40, (0, 120) per interval. At (30, 60), next to A's joint, both are 10 px away: equal
    // weights, one for each curve (two for A if its segments counted as curves).
    std::vector<FlowCurve> curves{FlowCurve({straight({0, 50}, {30, 50}), straight({30, 50}, {60, 50})}),
                                  straight({40, 0}, {40, 120})};
    Vec2 v = curveFlow(curves, 20, {30, 60});
    EXPECT_NEAR(v[0], 30, 1e-2);
    EXPECT_NEAR(v[1], 60, 1e-2);
}

TEST(CurveFlow, ASegmentsShareOfTheIntervalIsItsShareOfTheLength) {
    // A curved first segment and a straight second one: the curve's velocity is B_k'(t) L / len_k,
    // so the speed integrated over one pass of the curve is its length L.
    Bezier bend{{Vec2{0, 0}, Vec2{20, 40}, Vec2{50, 40}, Vec2{60, 0}}};
    FlowCurve c({bend, straight({60, 0}, {100, 0})});
    // Arc length by dense sampling, independently of Bezier::length().
    double len0 = 0;
    for (int i = 0; i < 100000; ++i) {
        Vec2 a = bend.at(float(i) / 100000), b = bend.at(float(i + 1) / 100000);
        len0 += std::hypot(double(b[0] - a[0]), double(b[1] - a[1]));
    }
    EXPECT_NEAR(c.length(), len0 + 40, 1e-2);
    // One pass: u in [0, 1] spends len_k / L on segment k, dB/du = B_k'(t) L / len_k.
    double travelled = 0;
    const int n = 20000;
    for (size_t k = 0; k < 2; ++k) {
        const double share = (k == 0 ? len0 : 40.0) / c.length();
        for (int i = 0; i < n; ++i) {
            Vec2 v = c.velocity(k, (float(i) + 0.5f) / n);
            travelled += std::hypot(double(v[0]), double(v[1])) * share / n;
        }
    }
    EXPECT_NEAR(travelled, c.length(), 1e-2);
}

TEST(FlowFiles, EachSvgPathIsOneCurveAndALiftedPenStartsAnother) {
    std::vector<FlowCurve> c = readFlowSvgText(
        "<svg viewBox='0 0 100 100'><path d='M 0 0 L 10 0 L 20 0 M 50 50 L 60 50'/><path d='M 0 90 C 10 90 20 90 30 "
        "90'/></svg>",
        "f.svg", 100, 100);
    ASSERT_EQ(c.size(), 3u);
    EXPECT_EQ(c[0].segments().size(), 2u);
    EXPECT_EQ(c[1].segments().size(), 1u);
    EXPECT_EQ(c[2].segments().size(), 1u);
    EXPECT_NEAR(c[0].length(), 20, 1e-3);
}

void expectFlowError(const std::string& what, auto&& fn) {
    try {
        fn();
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}

TEST(FlowFiles, BadFilesAreNamed) {
    expectFlowError("f.json: not valid JSON", [] {
        std::istringstream s("{");
        readFlowJson(s, "f.json");
    });
    expectFlowError("f.json: not a nephele flow", [] {
        std::istringstream s("[]");
        readFlowJson(s, "f.json");
    });
    expectFlowError("3n + 1", [] {
        std::istringstream s(R"({"format":"nephele.flow","version":1,"curves":[[[0,0],[1,1]]]})");
        readFlowJson(s, "f.json");
    });
    expectFlowError("f.svg: the SVG has no <path>",
                    [] { readFlowSvgText("<svg viewBox='0 0 10 10'><rect/></svg>", "f.svg", 10, 10); });
    expectFlowError("f.svg: not valid XML", [] { readFlowSvgText("<svg", "f.svg", 10, 10); });
    expectFlowError("f.svg: path 1",
                    [] { readFlowSvgText("<svg><path d='M 0 0 A 1 1 0 0 0 5 5'/></svg>", "f.svg", 10, 10); });
    expectFlowError("missing.json: file not found", [] { readFlowJson("missing.json"); });
}

TEST(OpticalFlow, RecoversAKnownShift) {
    // A smooth blob pattern moved 3 px right and 2 px down between the images.
    auto pattern = [](float x, float y) {
        return 0.5f + 0.25f * std::sin(x * 0.15f) * std::cos(y * 0.11f) +
               0.2f * std::exp(-((x - 60) * (x - 60) + (y - 40) * (y - 40)) / 200.0f);
    };
    Image a = makeImage(128, 96), b = makeImage(128, 96);
    for (int y = 0; y < 96; ++y)
        for (int x = 0; x < 128; ++x) {
            a.pixels[size_t(y) * 128 + x] = pattern(float(x), float(y));
            b.pixels[size_t(y) * 128 + x] = pattern(float(x) - 3, float(y) - 2);
        }
    Flow f = opticalFlow(a, b);
    Vec2 v = f.at({64, 48});
    EXPECT_NEAR(v[0], 3, 0.5);
    EXPECT_NEAR(v[1], 2, 0.5);
    Vec2 moved = advect(f, {64, 48}, 1.0f);
    EXPECT_NEAR(moved[0], 67, 0.6);
    EXPECT_THROW(opticalFlow(a, makeImage(10, 10)), Error);
}

TEST(OpticalFlow, FollowsCloudsAcrossTheDateLineOfAMapThatWraps) {
    // A whole-Earth map with one cloud that moves 4 px east across the date line: at x = 254 of
    // 256 in the first image, at x = 2 in the second.
    const int W = 256, H = 64;
    auto cloud = [&](float x, float y, float at) {
        float d = std::fmod(x - at + 1.5f * float(W), float(W)) - 0.5f * float(W);  // the short way round
        return 0.2f + 0.6f * std::exp(-(d * d + (y - 32) * (y - 32)) / 40.0f);
    };
    Image a = makeImage(W, H), b = makeImage(W, H);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            a.pixels[size_t(y) * W + x] = cloud(float(x) + 0.5f, float(y) + 0.5f, 254);
            b.pixels[size_t(y) * W + x] = cloud(float(x) + 0.5f, float(y) + 0.5f, 2);
        }
    Flow wrapped = opticalFlow(a, b, true);
    EXPECT_TRUE(wrapped.wraps);
    Vec2 v = wrapped.at({254, 32});
    EXPECT_NEAR(v[0], 4, 1.0);
    EXPECT_NEAR(v[1], 0, 0.5);
    // Advected across the edge, the cloud's centre comes back on the map's other side.
    Vec2 p = advect(wrapped, {254, 32}, 1.0f);
    EXPECT_NEAR(wrapX(p[0], W), 2.0f, 1.0);
    // Sampled on either side of the date line, the wrapped field is continuous.
    EXPECT_NEAR(wrapped.at({0.01f, 32})[0], wrapped.at({255.99f, 32})[0], 0.05);
}

TEST(Flow, BilinearSamplingWrapsOnAMapThatWraps) {
    Flow f;
    f.width = 8;
    f.height = 2;
    f.wraps = true;
    f.dense.assign(16, Vec2{0, 0});
    f.dense[7] = f.dense[15] = Vec2{4, 0};  // the last column
    // Between the last column's centre (7.5) and the first's (0.5 + 8): halfway at x = 0.
    EXPECT_NEAR(f.at({0.0f, 1.0f})[0], 2.0f, 1e-6);
    EXPECT_NEAR(f.at({8.0f, 1.0f})[0], 2.0f, 1e-6);
    EXPECT_NEAR(f.at({-1.0f, 1.0f})[0], 2.0f, 1e-6);  // x = 7 of the map: between columns 6 and 7
    EXPECT_NEAR(f.at({7.5f, 1.0f})[0], 4.0f, 1e-6);
    f.wraps = false;
    EXPECT_NEAR(f.at({0.0f, 1.0f})[0], 0.0f, 1e-6);  // clamped: the first column only
    EXPECT_FLOAT_EQ(wrapX(-0.5f, 8), 7.5f);
    EXPECT_FLOAT_EQ(wrapX(17.25f, 8), 1.25f);
    EXPECT_FLOAT_EQ(wrapX(-3.0f, 0), -3.0f);
}

}  // namespace
}  // namespace nephele
