#include "nephele/fit/paper_fit.h"

#include "nephele/core/synthesis.h"
#include "nephele/fit/fit.h"

#include "nephele/util/error.h"

#include <cmath>
#include <random>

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
    FitInputs in = syntheticInputs(
        96, 64, {{{20.5f, 20.5f, 0}, 6, 0.08f}, {{60.5f, 30.5f, 0}, 9, 0.06f}, {{35.5f, 48.5f, 0}, 12, 0.04f}}, 0.1f);
    for (FitMethod method : {FitMethod::paper, FitMethod::grid}) {
        SCOPED_TRACE(toString(method));
        FitOptions o;
        o.method = method;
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
}

TEST(PaperFit, ErrorNeverRisesAndEveryMetaballIsSane) {
    FitInputs in = syntheticInputs(64, 64, {{{30.5f, 30.5f, 0}, 14, 0.05f}, {{20.5f, 25.5f, 0}, 5, 0.1f}}, 0.2f);
    for (FitMethod method : {FitMethod::paper, FitMethod::grid}) {
        SCOPED_TRACE(toString(method));
        FitOptions o;
        o.method = method;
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
}

TEST(PaperFit, SecondMetaballUnderAPixelSitsOnTheFirstsNearSurface) {
    // Sect. 3.2, Fig. 2: a narrow bright core on a wide base needs several metaballs under the
    // same pixels; each new centre is at the nearest intersection of its viewing ray. (The
    // grid's first metaball covers the base; the walk's stops at R = 2 here, for which see
    // TheWalkStopsWhereTheErrorFirstStopsDecreasing, and the walk's stacking is checked on a
    // wide blob below.)
    struct Case {
        FitMethod method;
        std::vector<Metaball> truth;
        float threshold;
    };
    for (const Case& c :
         {Case{FitMethod::grid, {{{32.5f, 32.5f, 0}, 20, 0.02f}, {{32.5f, 32.5f, 0}, 3, 0.15f}}, 0.12f},
          Case{FitMethod::paper, {{{30.5f, 30.5f, 0}, 12, 0.04f}, {{24.5f, 34.5f, 0}, 6, 0.05f}}, 0.11f}}) {
        SCOPED_TRACE(toString(c.method));
        FitInputs in = syntheticInputs(64, 64, c.truth, 0.1f);
        FitOptions o;
        o.method = c.method;
        o.threshold = c.threshold;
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

// S1 = sum F r and S2 = sum F^2 over the footprint of each radius 1, 2, ..., maxRadius about
// (cx, cy), as Sect. 3.3's search needs them.
void footprintSums(const std::vector<float>& residual, int w, int h, float cx, float cy, int maxRadius,
                   std::vector<double>& s1, std::vector<double>& s2) {
    s1.assign(size_t(maxRadius), 0.0);
    s2.assign(size_t(maxRadius), 0.0);
    for (int k = 0; k < maxRadius; ++k) {
        const float R = float(k + 1);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float dx = float(x) + 0.5f - cx, dy = float(y) + 0.5f - cy, b2 = dx * dx + dy * dy;
                if (b2 >= R * R) continue;
                const double F = chordIntegral(b2, R);
                s1[size_t(k)] += F * residual[size_t(y) * size_t(w) + size_t(x)];
                s2[size_t(k)] += F * F;
            }
    }
}

// Fig. 3 as a table: the error change of every (density q0 - n w > 0, radius k); for each
// density the radius of the walk (up from k = 0 while the next is lower); the densities walked
// while the error at their walked radius falls; density 0 (no metaball) has error change 0.
RadiusDensity referenceWalk(const std::vector<double>& s1, const std::vector<double>& s2, double q0, double w) {
    std::vector<std::vector<double>> table;
    for (int n = 0; q0 - n * w > 0; ++n) {
        const double q = q0 - n * w;
        std::vector<double> row;
        for (size_t k = 0; k < s1.size(); ++k) row.push_back(q * q * s2[k] - 2 * q * s1[k]);
        table.push_back(row);
    }
    auto walked = [&](size_t n) {
        size_t k = 0;
        while (k + 1 < table[n].size() && table[n][k + 1] < table[n][k]) ++k;
        return k;
    };
    size_t n = 0;
    while (n + 1 < table.size() && table[n + 1][walked(n + 1)] < table[n][walked(n)]) ++n;
    const double e = table[n][walked(n)];
    RadiusDensity r;
    if (e < 0) r = {walked(n), q0 - double(n) * w, e, 0};
    return r;
}

TEST(WalkSect33, IsTheWalkOfFig3OnRandomFootprints) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0, 1);
    int walkedFar = 0, differsFromGrid = 0;
    for (int trial = 0; trial < 200; ++trial) {
        // A smooth bump of random width and height plus noise, centred near (20, 20).
        const int w = 40, h = 40;
        const float width = 2 + 10 * u(rng), height = 0.2f + 0.6f * u(rng), noise = 0.05f * u(rng);
        std::vector<float> r(size_t(w) * h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float d2 = (float(x) - 19.5f) * (float(x) - 19.5f) + (float(y) - 19.5f) * (float(y) - 19.5f);
                r[size_t(y) * w + size_t(x)] = height * std::exp(-d2 / (2 * width * width)) + noise * (u(rng) - 0.5f);
            }
        std::vector<double> s1, s2;
        footprintSums(r, w, h, 20.0f, 20.0f, 16, s1, s2);
        const double q0 = (0.5 + u(rng)) * r[size_t(19) * w + 19] / chordIntegral(0, 1);
        const double step = q0 / double(16 + int(u(rng) * 300));
        RadiusDensity got = walkSect33(s1, s2, 1.0, q0, step), want = referenceWalk(s1, s2, q0, step);
        EXPECT_EQ(got.radiusIndex, want.radiusIndex) << trial;
        EXPECT_DOUBLE_EQ(got.density, want.density) << trial;
        EXPECT_DOUBLE_EQ(got.deltaError, want.deltaError) << trial;
        // The grid tries the walk's pairs and more: never worse.
        RadiusDensity grid = gridSearch(s1, s2, 1.0, q0, step);
        EXPECT_LE(grid.deltaError, got.deltaError) << trial;
        walkedFar += got.radiusIndex > 0 && got.density < q0;
        differsFromGrid += grid.deltaError < got.deltaError;
    }
    // The cases are not trivial: most walks move in both directions; many end short of the grid.
    EXPECT_GT(walkedFar, 100);
    EXPECT_GT(differsFromGrid, 10);
}

TEST(WalkSect33, DeletesAMetaballWhoseDensityWalksDownToZero) {
    // Every density raises the error (the footprint is over-fitted: S1 < 0): the error falls
    // at each step down, the density reaches 0 and the metaball is deleted.
    std::vector<double> s1{-0.1, -0.3, -0.5}, s2{1.0, 4.0, 9.0};
    RadiusDensity r = walkSect33(s1, s2, 1.0, 1.0, 0.1);
    EXPECT_EQ(r.density, 0.0);
    EXPECT_EQ(r.densitySteps, 9);  // 0.9, 0.8, ..., 0.1 tried; the next is 0
    // The pixel lacks a little (S1(delta) > 0) but the step is coarser than what it lacks:
    // every density of the walk overshoots at every radius, so it walks to 0 too.
    std::vector<double> t1{0.01, 0.012}, t2{1.0, 4.0};
    EXPECT_EQ(walkSect33(t1, t2, 1.0, 1.0, 0.25).density, 0.0);
    EXPECT_EQ(gridSearch(t1, t2, 1.0, 1.0, 0.25).density, 0.0);
    // A step fine enough to reach what it lacks keeps it.
    RadiusDensity kept = walkSect33(t1, t2, 1.0, 1.0, 0.001);
    EXPECT_NEAR(kept.density, 0.01, 0.001);
    EXPECT_LT(kept.deltaError, 0);
}

TEST(PaperFit, TheWalkStopsWhereTheErrorFirstStopsDecreasing) {
    // One sharp metaball (R = 2) centred on a pixel. From (delta = 1, q0) the walk's first radius
    // step and first density step both raise the error (Fig. 3b, c), so the paper's walk keeps
    // (1, q0), which reproduces the centre pixel alone; the grid finds the true R = 2.
    const float q = 0.2f;
    FitInputs in = syntheticInputs(32, 32, {{{16.5f, 16.5f, 0}, 2, q}}, 0.1f);
    FitOptions o;
    o.threshold = 0.105f;
    o.backgroundValue = 0.1f;
    o.maxMetaballs = 1;
    o.method = FitMethod::paper;
    FitResult paper = fitMetaballs(in, o);
    ASSERT_EQ(paper.model.metaballs.size(), 1u);
    EXPECT_EQ(paper.model.metaballs[0].radius, 1.0f);
    const size_t centre = size_t(16) * 32 + 16;
    EXPECT_FLOAT_EQ(paper.model.metaballs[0].density, float((in.target.pixels[centre] - 0.1f) / chordIntegral(0, 1)));
    o.method = FitMethod::grid;
    FitResult grid = fitMetaballs(in, o);
    ASSERT_EQ(grid.model.metaballs.size(), 1u);
    EXPECT_EQ(grid.model.metaballs[0].radius, 2.0f);
    EXPECT_NEAR(grid.model.metaballs[0].density, q, q / 256 + 1e-6);
    EXPECT_LT(grid.error.mse, paper.error.mse);

    // A wide smooth metaball (R = 12): here the walk goes far down in density and out in radius
    // (Fig. 3c-d), though it stops short of the grid's R = 12.
    FitInputs wide = syntheticInputs(64, 64, {{{32.5f, 32.5f, 0}, 12, 0.04f}}, 0.1f);
    o.method = FitMethod::paper;
    const Metaball walked = fitMetaballs(wide, o).model.metaballs.at(0);
    const float q0 = (wide.target.pixels[size_t(32) * 64 + 32] - 0.1f) / chordIntegral(0, 1);
    EXPECT_GE(walked.radius, 8.0f);
    EXPECT_LE(walked.radius, 12.0f);
    EXPECT_LT(walked.density, q0 / 4);
    o.method = FitMethod::grid;
    const Metaball best = fitMetaballs(wide, o).model.metaballs.at(0);
    EXPECT_EQ(best.radius, 12.0f);
    EXPECT_NEAR(best.density, 0.04f, 0.04f / 50);
}

TEST(PaperFit, InitialDensityIsTheImageOverTheBackgroundNotTheResidual) {
    // With w larger than any initial density the walk tries q0 alone, so each kept metaball's
    // density is q0 = (I_true - kappa1 Ib) / (g F(0, delta)) at its pixel (Sect. 3.3), even where
    // earlier metaballs already light the pixel and the residual r is smaller.
    FitInputs in = syntheticInputs(64, 64, {{{30.5f, 30.5f, 0}, 12, 0.04f}, {{24.5f, 34.5f, 0}, 6, 0.05f}}, 0.1f);
    FitOptions o;
    o.method = FitMethod::paper;
    o.threshold = 0.11f;
    o.backgroundValue = 0.1f;
    o.maxMetaballs = 60;
    o.tolerance = 1e-9;
    o.densityStep = 10.0f;
    FitResult r = fitMetaballs(in, o);
    ASSERT_GE(r.model.metaballs.size(), 3u);
    int overlapping = 0;
    for (size_t k = 0; k < r.model.metaballs.size(); ++k) {
        const Metaball& b = r.model.metaballs[k];
        const size_t i = size_t(b.center[1]) * 64 + size_t(b.center[0]);
        EXPECT_FLOAT_EQ(b.density, float((in.target.pixels[i] - 0.1f) / chordIntegral(0, 1))) << "metaball " << k;
        bool inside = false;
        for (size_t j = 0; j < k; ++j) {
            const float dx = b.center[0] - r.model.metaballs[j].center[0],
                        dy = b.center[1] - r.model.metaballs[j].center[1];
            inside |= dx * dx + dy * dy < r.model.metaballs[j].radius * r.model.metaballs[j].radius;
        }
        overlapping += inside;
    }
    EXPECT_GT(overlapping, 0);  // some start inside earlier footprints, where r < I_true - kappa1 Ib
}

TEST(PaperFit, AMetaballWhoseDensityWalksToZeroIsDeleted) {
    // Two overlapping blobs: late in the fit the pixel of largest residual is one that earlier
    // metaballs already light, so q0 (from I_true - kappa1 Ib) overshoots it; with w = q0 / 256
    // some such pixels lack less than the walk's finest density, every density of the walk
    // raises the error, the density walks to 0 and the metaball is deleted (Sect. 3.3). The
    // grid, from the residual, always has (delta, q0) to lower the error: it never deletes.
    FitInputs in = syntheticInputs(64, 64, {{{30.5f, 30.5f, 0}, 12, 0.04f}, {{24.5f, 34.5f, 0}, 6, 0.05f}}, 0.1f);
    FitOptions o;
    o.method = FitMethod::paper;
    o.threshold = 0.11f;
    o.backgroundValue = 0.1f;
    o.maxMetaballs = 200;
    o.tolerance = 1e-12;
    std::vector<double> mses;
    o.progress = [&](const FitProgress& p) { mses.push_back(p.mse); };
    FitResult r = fitMetaballs(in, o);
    EXPECT_GT(r.deletedMetaballs, 0);
    EXPECT_LT(r.model.metaballs.size(), 200u);  // it ran out of candidates, not of budget
    for (size_t i = 1; i < mses.size(); ++i) EXPECT_LT(mses[i], mses[i - 1]) << "each kept metaball lowers the error";
    for (const Metaball& b : r.model.metaballs) EXPECT_GT(b.density, 0);
    o.method = FitMethod::grid;
    o.progress = nullptr;
    EXPECT_EQ(fitMetaballs(in, o).deletedMetaballs, 0);
}

TEST(PaperFit, ADensityStepThatMakesTheWalkTooLongIsRefused) {
    FitOptions o;
    o.method = FitMethod::paper;
    o.densityStep = 1e-8f;
    try {
        checkDensityStep(o);
        FAIL() << "no error";
    } catch (const Error& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("--density-step 1e-08 is too small"), std::string::npos) << what;
        EXPECT_NE(what.find("over the limit of 4096"), std::string::npos) << what;
    }
    FitInputs in = syntheticInputs(16, 16, {{{8.5f, 8.5f, 0}, 3, 0.1f}}, 0.1f);
    EXPECT_THROW(fitMetaballs(in, o), Error);
    o.method = FitMethod::grid;
    EXPECT_THROW(checkDensityStep(o), Error);
    // The limit itself is accepted, and an intensity of 1 over F(0, delta) takes at most
    // kMaxDensitySteps densities there.
    o.densityStep = float(minDensityStep(o) * (1 + 1e-6));
    EXPECT_NO_THROW(checkDensityStep(o));
    std::vector<double> s1{-1}, s2{1};
    EXPECT_LE(walkSect33(s1, s2, 1.0, 1.0 / chordIntegral(0, 1), *o.densityStep).densitySteps, kMaxDensitySteps);
    // The step means nothing to the other methods.
    o.densityStep = 1e-8f;
    o.method = FitMethod::refined;
    EXPECT_NO_THROW(checkDensityStep(o));
}

}  // namespace
}  // namespace nephele
