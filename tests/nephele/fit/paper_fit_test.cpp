#include "nephele/fit/paper_fit.h"

#include "nephele/fit/fit.h"
#include "nephele/core/synthesis.h"

#include <gtest/gtest.h>

namespace nephele {
namespace {

// An image of intensities synthesized (Eq. 6) from known metaballs on a constant background.
FitInputs syntheticInputs(int w, int h, const std::vector<Metaball>& balls, float background) {
    CloudModel truth;
    truth.width = w;
    truth.height = h;
    truth.metaballs = balls;
    std::vector<float> bg(size_t(w) * h, background);
    FitInputs in;
    in.imageName = "synthetic";
    in.target = makeImage(w, h);
    in.target.pixels = synthesize(truth, bg);
    return in;
}

TEST(PaperFit, RefitsKnownSeparatedMetaballs) {
    FitInputs in = syntheticInputs(96, 64, {{{20.5f, 20.5f, 0}, 6, 0.08f}, {{60.5f, 30.5f, 0}, 9, 0.06f}, {{35.5f, 48.5f, 0}, 12, 0.04f}}, 0.1f);
    FitOptions o;
    o.method = FitMethod::paper;
    o.threshold = 0.11f;
    o.backgroundValue = 0.1f;
    o.tolerance = 1e-4;
    o.maxMetaballs = 200;
    FitResult r = fitMetaballs(in, o);
    EXPECT_LT(r.error.mse, 1e-4);
    EXPECT_GE(r.model.metaballs.size(), 3u);
    // The first three metaballs sit on the true centres, the brightest first.
    ASSERT_GE(r.model.metaballs.size(), 3u);
    EXPECT_FLOAT_EQ(r.model.metaballs[0].center[0], 60.5f);
    EXPECT_FLOAT_EQ(r.model.metaballs[0].center[1], 30.5f);
}

TEST(PaperFit, ErrorNeverRisesAndEveryMetaballIsSane) {
    FitInputs in = syntheticInputs(64, 64, {{{30.5f, 30.5f, 0}, 14, 0.05f}, {{20.5f, 25.5f, 0}, 5, 0.1f}}, 0.2f);
    FitOptions o;
    o.method = FitMethod::paper;
    o.threshold = 0.21f;
    o.maxMetaballs = 60;
    o.tolerance = 1e-9;
    std::vector<double> mses;
    o.progress = [&](const FitProgress& p) { mses.push_back(p.mse); };
    FitResult r = fitMetaballs(in, o);
    ASSERT_FALSE(mses.empty());
    for (size_t i = 1; i < mses.size(); ++i) EXPECT_LE(mses[i], mses[i - 1] + 1e-12) << "after metaball " << i;
    for (const Metaball& b : r.model.metaballs) {
        EXPECT_GT(b.density, 0);
        EXPECT_GE(b.radius, 1);
        EXPECT_LE(b.radius, o.maxRadius);
    }
    // The fit's own error tracking agrees with Eq. 2 on the rebuilt image.
    EXPECT_NEAR(mses.back(), r.error.mse, 1e-7);
}

TEST(PaperFit, SecondMetaballUnderAPixelSitsOnTheFirstsNearSurface) {
    // Sect. 3.2, Fig. 2: a narrow bright core on a wide base needs several metaballs under the
    // same pixels; each new centre is at the nearest intersection of its viewing ray.
    FitInputs in = syntheticInputs(64, 64, {{{32.5f, 32.5f, 0}, 20, 0.02f}, {{32.5f, 32.5f, 0}, 3, 0.15f}}, 0.1f);
    FitOptions o;
    o.method = FitMethod::paper;
    o.threshold = 0.12f;
    o.maxMetaballs = 40;
    o.tolerance = 1e-9;
    o.baseHeight = 2.0f;
    o.verticalScale = 0.5f;
    FitResult r = fitMetaballs(in, o);
    const auto& balls = r.model.metaballs;
    ASSERT_GE(balls.size(), 2u);
    EXPECT_EQ(balls[0].center[2], 2.0f);  // the first on the base plane
    int stacked = 0;
    for (size_t k = 1; k < balls.size(); ++k) {
        std::span<const Metaball> before(balls.data(), k);
        float expected = nearestSurfaceHeight(before, balls[k].center[0], balls[k].center[1], 2.0f, 0.5f);
        EXPECT_FLOAT_EQ(balls[k].center[2], expected) << "metaball " << k;
        stacked += balls[k].center[2] > 2.0f;
    }
    EXPECT_GT(stacked, 0);
}

TEST(PaperFit, NoCloudPixelGivesAnEmptyValidModel) {
    FitInputs in;
    in.imageName = "flat";
    in.target = makeImage(16, 16, 0.3f);
    FitOptions o;
    o.method = FitMethod::paper;
    o.threshold = 0.5f;
    FitResult r = fitMetaballs(in, o);
    EXPECT_TRUE(r.model.metaballs.empty());
    EXPECT_EQ(r.cloudPixels, 0u);
    EXPECT_NEAR(r.error.mse, 0.0, 1e-12);
}

TEST(PaperFit, MaskedPixelsAreNotFitted) {
    FitInputs in = syntheticInputs(48, 48, {{{24.5f, 24.5f, 0}, 8, 0.08f}}, 0.1f);
    // Mask a bright stripe; the fit must neither centre on it nor count it.
    for (int y = 0; y < 48; ++y) in.target.valid[size_t(y) * 48 + 5] = 0, in.target.pixels[size_t(y) * 48 + 5] = 1.0f;
    FitOptions o;
    o.method = FitMethod::paper;
    o.threshold = 0.11f;
    o.backgroundValue = 0.1f;
    FitResult r = fitMetaballs(in, o);
    for (const Metaball& b : r.model.metaballs) EXPECT_NE(int(b.center[0]), 5);
    EXPECT_EQ(r.error.pixels, size_t(48 * 47));
    EXPECT_LT(r.error.mse, 1e-4);
}

}  // namespace
}  // namespace nephele
