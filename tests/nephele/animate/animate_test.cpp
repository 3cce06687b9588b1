#include "nephele/animate/animate.h"

#include "nephele/core/model.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <filesystem>

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(MatchMetaballs, PairsFadesAndAppearances) {
    std::vector<Vec2> advected{{10, 10}, {50, 50}, {11, 10}, {200, 200}};
    std::vector<Metaball> b{{{10.5f, 10, 0}, 2, 1}, {{52, 50, 0}, 2, 1}, {{100, 100, 0}, 2, 1}, {{12, 11, 0}, 2, 1}};
    Match m = matchMetaballs(advected, b, 5);
    EXPECT_EQ(m.bOfA, (std::vector<int>{0, 1, 3, -1}));  // A2's closest (B0) is taken: next closest B3
    EXPECT_EQ(m.aOfB, (std::vector<int>{0, 1, -1, 2}));
    EXPECT_EQ(m.moved, 3);
    EXPECT_EQ(m.faded, 1);
    EXPECT_EQ(m.appeared, 1);
    // No metaball of B is associated twice.
    std::vector<int> used;
    for (int j : m.bOfA)
        if (j >= 0) used.push_back(j);
    std::sort(used.begin(), used.end());
    EXPECT_TRUE(std::adjacent_find(used.begin(), used.end()) == used.end());
}

CloudModel modelOf(std::vector<Metaball> balls) {
    CloudModel m;
    m.width = 100;
    m.height = 100;
    m.synthesis.backgroundValue = 0.2f;
    m.metaballs = std::move(balls);
    return m;
}

// Model version 2: the detail fields move with the flow and cross-fade as the metaballs fade.
TEST(InterpolateModel, DetailIsAdvectedAndCrossFaded) {
    CloudModel a = modelOf({{{50, 50, 1}, 5, 0.1f}});
    CloudModel b = modelOf({{{58, 50, 1}, 5, 0.1f}});
    // A's detail: 2 on the columns x in [40, 60), else 1; B has none (D = 1).
    a.detail.factor.assign(100 * 100, 1.0f);
    for (int y = 0; y < 100; ++y)
        for (int x = 40; x < 60; ++x) a.detail.factor[size_t(y) * 100 + size_t(x)] = 2.0f;
    // A uniform dense flow of 8 px per interval eastward.
    Flow flow;
    flow.width = flow.height = 100;
    flow.dense.assign(100 * 100, Vec2{8, 0});
    Interval iv = planInterval(a, b, flow, 3);
    EXPECT_EQ(interpolateModel(iv, 0).detail.factor, a.detail.factor);
    EXPECT_TRUE(interpolateModel(iv, 1).detail.empty());  // B exactly
    CloudModel half = interpolateModel(iv, 0.5f);
    ASSERT_EQ(half.detail.factor.size(), a.detail.factor.size());
    // At s = 0.5 A's columns have moved 4 px east: D = 0.5 * D_A(x - 4) + 0.5 * 1.
    for (int x = 30; x < 70; ++x) {
        const float want = 0.5f * detailAt(a, float(x) + 0.5f - 4.0f, 50.5f) + 0.5f;
        EXPECT_NEAR(half.detail.factor[50 * 100 + size_t(x)], want, 1e-3f) << "x " << x;
    }
    EXPECT_NEAR(half.detail.factor[50 * 100 + 50], 1.5f, 1e-4f);
    EXPECT_NEAR(half.detail.factor[50 * 100 + 62], 1.5f, 1e-4f);  // 58 + 4: moved in
    EXPECT_NEAR(half.detail.factor[50 * 100 + 42], 1.0f, 1e-4f);  // 38 + 4: still outside
}

TEST(InterpolateModel, EndsAreTheInputsExactly) {
    CloudModel a = modelOf({{{20, 20, 1}, 5, 0.1f}, {{60, 60, 2}, 8, 0.05f}, {{80, 10, 1}, 3, 0.2f}});
    CloudModel b = modelOf({{{26.5f, 21, 1.5f}, 6, 0.12f}, {{66, 61, 2}, 7, 0.04f}, {{10, 90, 1}, 4, 0.3f}});
    // Two straight curves, 6 px per interval eastward, near the first two metaballs only.
    Flow flow;
    flow.curves = {{{Vec2{20, 20}, Vec2{22, 20}, Vec2{24, 20}, Vec2{26, 20}}},
                   {{Vec2{60, 60}, Vec2{62, 60}, Vec2{64, 60}, Vec2{66, 60}}}};
    flow.influence = 10;
    Interval iv = planInterval(a, b, flow, 3);
    EXPECT_EQ(iv.match.moved, 2);
    EXPECT_EQ(iv.match.faded, 1);
    EXPECT_EQ(iv.match.appeared, 1);

    CloudModel at0 = interpolateModel(iv, 0);
    ASSERT_EQ(at0.metaballs.size(), a.metaballs.size());
    for (size_t i = 0; i < a.metaballs.size(); ++i) {
        EXPECT_EQ(at0.metaballs[i].center, a.metaballs[i].center);
        EXPECT_EQ(at0.metaballs[i].radius, a.metaballs[i].radius);
        EXPECT_EQ(at0.metaballs[i].density, a.metaballs[i].density);
    }
    CloudModel at1 = interpolateModel(iv, 1);
    auto key = [](const Metaball& m) { return std::tuple(m.center[0], m.center[1], m.center[2], m.radius, m.density); };
    std::vector<std::tuple<float, float, float, float, float>> got, want;
    for (const Metaball& m : at1.metaballs) got.push_back(key(m));
    for (const Metaball& m : b.metaballs) want.push_back(key(m));
    std::sort(got.begin(), got.end());
    std::sort(want.begin(), want.end());
    EXPECT_EQ(got, want);

    // Halfway: case 1 halfway in size and density; case 2 at half density, advected;
    // case 3 at half density.
    CloudModel mid = interpolateModel(iv, 0.5f);
    ASSERT_EQ(mid.metaballs.size(), 4u);
    EXPECT_NEAR(mid.metaballs[0].radius, 5.5f, 1e-5);
    EXPECT_NEAR(mid.metaballs[0].density, 0.11f, 1e-6);
    EXPECT_NEAR(mid.metaballs[0].center[0], 23.25f, 0.05f);  // 3 px along the flow + half the 0.5 px correction
    EXPECT_NEAR(mid.metaballs[2].density, 0.1f, 1e-6);       // case 2: faded halfway
    EXPECT_NEAR(mid.metaballs[3].density, 0.15f, 1e-6);      // case 3: faded in halfway
}

TEST(MatchMetaballs, AcrossTheDateLineOfAMapThatWraps) {
    // On a 360 px wide map, A's metaball advected to x = 358 and B's at x = 1 are 3 px apart.
    std::vector<Vec2> advected{{358, 40}, {180, 40}};
    std::vector<Metaball> b{{{1, 41, 0}, 2, 1}, {{183, 40, 0}, 2, 1}};
    Match plain = matchMetaballs(advected, b, 5);
    EXPECT_EQ(plain.bOfA, (std::vector<int>{-1, 1}));
    Match wrapped = matchMetaballs(advected, b, 5, 360);
    EXPECT_EQ(wrapped.bOfA, (std::vector<int>{0, 1}));
    EXPECT_EQ(wrapped.appeared, 0);
    // Every pair closer than the distance is found whatever cell it falls in: brute force.
    std::vector<Vec2> qs;
    std::vector<Metaball> bs;
    for (int k = 0; k < 60; ++k) {
        qs.push_back({float((k * 37) % 360) + 0.25f, float((k * 11) % 50)});
        bs.push_back({{float((k * 37 + 359 - (k % 5)) % 360), float((k * 11) % 50) + 0.5f, 0}, 2, 1});
    }
    Match m = matchMetaballs(qs, bs, 7, 360);
    for (size_t i = 0; i < qs.size(); ++i) EXPECT_GE(m.bOfA[i], 0) << i;
}

TEST(InterpolateModel, CrossesTheDateLineTheShortWayRound) {
    CloudModel a = modelOf({{{358, 50, 1}, 5, 0.1f}});
    CloudModel b = modelOf({{{2, 50, 1}, 5, 0.1f}});
    a.width = b.width = 360;
    a.projection.kind = b.projection.kind = MapProjection::Kind::equirectangular;
    Flow still;  // no flow: the match and the linear correction carry the whole move
    still.curves = {};
    Interval iv = planInterval(a, b, still, 6);
    ASSERT_EQ(iv.match.moved, 1);
    CloudModel mid = interpolateModel(iv, 0.5f);
    ASSERT_EQ(mid.metaballs.size(), 1u);
    EXPECT_NEAR(mid.metaballs[0].center[0], 0.0f, 1e-4);  // at the date line, not at x = 180
    CloudModel quarter = interpolateModel(iv, 0.25f);
    EXPECT_NEAR(quarter.metaballs[0].center[0], 359.0f, 1e-4);
    CloudModel late = interpolateModel(iv, 0.75f);
    EXPECT_NEAR(late.metaballs[0].center[0], 1.0f, 1e-4);
}

TEST(InterpolateModel, ModelLevelFieldsGoFromAToBWithoutAJump) {
    CloudModel a = modelOf({{{20, 20, 1}, 5, 0.1f}});
    CloudModel b = modelOf({{{20, 20, 1}, 5, 0.1f}});
    a.verticalScale = 0.2f, b.verticalScale = 0.4f;
    a.baseHeight = 1.0f, b.baseHeight = 3.0f;
    Flow still;
    Interval iv = planInterval(a, b, still, 3);
    EXPECT_EQ(interpolateModel(iv, 0).verticalScale, 0.2f);
    CloudModel mid = interpolateModel(iv, 0.5f);
    EXPECT_NEAR(mid.verticalScale, 0.3f, 1e-6);
    EXPECT_NEAR(mid.baseHeight, 2.0f, 1e-6);
    // Just before the end it is almost B's, and at the end B's: no jump at s = 1.
    CloudModel late = interpolateModel(iv, 0.99f);
    CloudModel end = interpolateModel(iv, 1.0f);
    EXPECT_NEAR(late.verticalScale, 0.398f, 1e-5);
    EXPECT_NEAR(late.baseHeight, 2.98f, 1e-5);
    EXPECT_EQ(end.verticalScale, 0.4f);
    EXPECT_EQ(end.baseHeight, 3.0f);
}

TEST(RenderAnimation, RefusesASequenceWhosePixelSizesDiffer) {
    CloudModel a = modelOf({{{20, 20, 1}, 5, 0.1f}});
    CloudModel b = a;
    a.pixelSizeKm = 4;
    b.pixelSizeKm = 2;
    AnimationOptions o;
    o.outDir = "unused";
    try {
        renderAnimation({a, b}, {"a.json", "b.json"}, {"a.json", "b.json"}, RgbImage{}, o);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("b.json: has 2 km pixels but a.json has 4 km"), std::string::npos)
            << e.what();
    }
}

TEST(FrameTime, CoversTheSequence) {
    const FrameSchedule even = frameSchedule(std::vector<double>{1, 1}, 4);
    EXPECT_EQ(even.total(), 9);
    FrameTime t = even.at(5);
    EXPECT_EQ(t.interval, 1);
    EXPECT_FLOAT_EQ(t.s, 0.25f);
    FrameTime last = even.at(8);
    EXPECT_EQ(last.interval, 1);
    EXPECT_FLOAT_EQ(last.s, 1.0f);
    EXPECT_EQ(frameSchedule(std::vector<double>{}, 4).total(), 4);  // one model, a moving sun
    EXPECT_EQ(hoursBetweenNames("a_20170907_1015Z.png", "b_20170907_1245Z.png").value(), 2.5);
    EXPECT_FALSE(hoursBetweenNames("a.png", "b_20170907_1245Z.png").has_value());
}

// A gap (a missing frame) gets frames in proportion to its hours, so that time plays at one
// speed: every frame of the sequence is the same time step after the one before.
TEST(FrameTime, AGapGetsFramesInProportionToItsHours) {
    const std::vector<std::string> names{"a_20170907_1015Z.png", "b_20170907_1045Z.png", "c_20170907_1145Z.png",
                                         "d_20170907_1215Z.png"};
    AnimationOptions o;
    o.framesPerInterval = 3;
    EXPECT_EQ(intervalHours(names, o), (std::vector<double>{0.5, 1.0, 0.5}));
    const FrameSchedule s = frameSchedule(names, o);
    EXPECT_EQ(s.frames, (std::vector<int>{3, 6, 3}));
    EXPECT_EQ(s.total(), 13);
    // Frame f is at 10:15Z + f x 10 minutes.
    const double start[] = {0.0, 0.5, 1.5}, span[] = {0.5, 1.0, 0.5};
    for (int f = 0; f < s.total(); ++f) {
        const FrameTime t = s.at(f);
        EXPECT_NEAR(start[t.interval] + double(t.s) * span[t.interval], f / 6.0, 1e-6) << "frame " << f;
    }
    // --times in place of the names' stamps; without either, --interval-hours for every interval.
    o.times = {"20170907_0000Z", "20170907_0200Z", "20170907_0300Z", "20170907_0400Z"};
    EXPECT_EQ(frameSchedule(names, o).frames, (std::vector<int>{6, 3, 3}));
    o.times.clear();
    EXPECT_EQ(frameSchedule(std::vector<std::string>{"x.json", "y.json", "z.json"}, o).frames,
              (std::vector<int>{3, 3}));
}

// renderAnimation refuses, before any work, a frame, report or video that is one of the files
// it reads (a model, its background image, the flow file); the model's bytes stay.
TEST(RenderAnimation, RefusesToWriteOverItsInputs) {
    test::TempDir dir;
    CloudModel m = test::squareModel(16, 0.5f, {{{8, 8, 2}, 4, 0.3f}});
    const std::string modelPath = framePath(dir.path().string(), 1);  // a model named like frame 1
    writeModel(modelPath, m);
    const std::string before = readFile(modelPath);
    AnimationOptions o;
    o.outDir = dir.path().string();
    o.framesPerInterval = 2;
    o.render.width = 8;
    o.render.height = 8;
    EXPECT_EQ(animationOutputFiles(o, {modelPath, modelPath}).size(), 3u + 2u);  // frames 0-2, animation.json, video
    try {
        renderAnimation({m, m}, {modelPath, modelPath}, {modelPath, modelPath}, RgbImage{}, o);
        FAIL() << "frame 1 would have replaced the model";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("output " + modelPath + " is the input"), std::string::npos) << e.what();
    }
    EXPECT_EQ(readFile(modelPath), before);
    EXPECT_FALSE(std::filesystem::exists(framePath(o.outDir, 0)));
    o.firstFrame = o.lastFrame = 2;  // a shard that does not touch frame 1 may run
    EXPECT_EQ(animationOutputFiles(o, {modelPath, modelPath}).front().path, framePath(o.outDir, 2));
}

// The viewer's reading of an animation folder (nephele view ANIMATION_DIR): the frames of
// animation.json and their models as renderAnimation wrote them (--models); a folder without
// animation.json, one that is not nephele's, or a frame without its model is refused naming it.
TEST(ReadAnimationFolder, FindsEachFramesModelAndNamesWhatIsMissing) {
    test::TempDir dir;
    CloudModel a = test::squareModel(16, 0.5f, {{{6, 8, 2}, 4, 0.3f}});
    CloudModel b = test::squareModel(16, 0.5f, {{{10, 8, 2}, 4, 0.3f}});
    const std::string pa = dir.file("a.json"), pb = dir.file("b.json");
    writeModel(pa, a);
    writeModel(pb, b);
    AnimationOptions o;
    o.outDir = dir.file("anim");
    o.flow = "auto";
    o.framesPerInterval = 2;
    o.render.width = 8;
    o.render.height = 8;
    o.models = true;
    createOutputFolder(o.outDir);
    renderAnimation({a, b}, {pa, pb}, {pa, pb}, RgbImage{}, o);
    const AnimationFolder folder = readAnimationFolder(o.outDir);
    EXPECT_EQ(folder.firstFrame, 0);
    EXPECT_EQ(folder.lastFrame, 2);
    ASSERT_EQ(folder.frameModels.size(), 3u);
    EXPECT_EQ(folder.frameModels[1], framePath(o.outDir, 1, ".json"));
    ASSERT_EQ(folder.models.size(), 3u);
    EXPECT_EQ(folder.models[2].metaballs.size(), 1u);
    EXPECT_EQ(folder.models[2].metaballs[0].center, b.metaballs[0].center);  // s = 1: B's exactly

    auto refusal = [](const std::string& d) {
        try {
            readAnimationFolder(d);
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    std::filesystem::remove(framePath(o.outDir, 1, ".json"));
    EXPECT_NE(refusal(o.outDir).find(framePath(o.outDir, 1, ".json") + ": not found"), std::string::npos);
    writeFileAtomic(dir.file("anim/animation.json"),
                    std::string(R"({"format": "nephele.flow", "version": 1, "curves": []})"));
    EXPECT_NE(refusal(o.outDir).find("animation.json: not a nephele animation report"), std::string::npos);
    EXPECT_NE(refusal(dir.path().string()).find(dir.file("animation.json") + ": not found"), std::string::npos);
}

}  // namespace
}  // namespace nephele
