#include "nephele/fit/refined_fit.h"

#include "nephele/core/synthesis.h"
#include "nephele/fit/fit.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/io/image_io.h"
#include "test_util.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(OptimalDensity, EqualsBruteForceMinimisation) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-0.2, 1.0), uf(0.0, 3.0);
    for (int trial = 0; trial < 20; ++trial) {
        std::vector<double> r(30), F(30);
        for (size_t i = 0; i < r.size(); ++i) r[i] = u(rng), F[i] = uf(rng);
        const double gain = 0.5 + trial * 0.1;
        double s1 = 0, s2 = 0;
        for (size_t i = 0; i < r.size(); ++i) s1 += F[i] * r[i], s2 += F[i] * F[i];
        auto err = [&](double q) {
            double e = 0;
            for (size_t i = 0; i < r.size(); ++i) e += (r[i] - gain * q * F[i]) * (r[i] - gain * q * F[i]);
            return e;
        };
        // Golden-section search on [0, 5] (the error is convex in q).
        double a = 0, b = 5;
        const double phi = (std::sqrt(5.0) - 1) / 2;
        for (int it = 0; it < 200; ++it) {
            double c = b - phi * (b - a), d = a + phi * (b - a);
            (err(c) < err(d) ? b : a) = (err(c) < err(d) ? d : c);
        }
        EXPECT_NEAR(optimalDensity(s1, s2, gain), 0.5 * (a + b), 1e-6) << "trial " << trial;
    }
    EXPECT_EQ(optimalDensity(-1.0, 2.0, 1.0), 0.0);  // clamped at 0
}

TEST(RefitDensities, NeverRaisesTheErrorAndStaysNonNegative) {
    Image target = loadImage(test::sample("irma_goes13_ir_20170907_1215Z.png"));
    std::vector<float> base(target.size(), 0.3f);
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> ux(0, 720), uy(0, 480), ur(1, 30), uq(0, 0.05f);
    std::vector<Metaball> balls;
    for (int i = 0; i < 400; ++i) balls.push_back({{ux(rng), uy(rng), 0}, ur(rng), uq(rng)});
    auto mse = [&](const std::vector<Metaball>& b) {
        CloudModel m;
        m.width = 720;
        m.height = 480;
        m.metaballs = b;
        return measureError(target, synthesize(m, base)).mse;
    };
    double previous = mse(balls);
    int zeros = 0;
    for (int sweeps = 1; sweeps <= 4; ++sweeps) {
        std::vector<Metaball> refit = refitDensities(target, base, 1.0f, balls, sweeps);
        double e = mse(refit);
        EXPECT_LE(e, previous * (1 + 1e-6)) << sweeps << " sweeps";
        previous = e;
        zeros = 0;
        for (const Metaball& b : refit) {
            EXPECT_GE(b.density, 0.0f);
            zeros += b.density == 0.0f;
        }
    }
    EXPECT_GT(zeros, 0);  // the constraint was active: a plain least squares would go negative
}

FitInputs synthetic(unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> ux(8, 120), uy(8, 88), ur(3, 14), uq(0.01f, 0.06f);
    CloudModel truth;
    truth.width = 128;
    truth.height = 96;
    for (int i = 0; i < 40; ++i) truth.metaballs.push_back({{ux(rng), uy(rng), 0}, ur(rng), uq(rng)});
    std::vector<float> bg(size_t(128) * 96, 0.1f);
    FitInputs in;
    in.imageName = "synthetic";
    in.target = makeImage(128, 96);
    in.target.pixels = synthesize(truth, bg);
    return in;
}

TEST(RefinedFit, BeatsPaperOnASyntheticImage) {
    FitInputs in = synthetic(21);
    FitOptions o;
    o.threshold = 0.11f;
    o.backgroundValue = 0.1f;
    o.maxMetaballs = 40;
    o.tolerance = 1e-12;
    o.method = FitMethod::paper;
    double paper = fitMetaballs(in, o).error.psnrDb;
    o.method = FitMethod::mp;
    double mp = fitMetaballs(in, o).error.psnrDb;
    o.method = FitMethod::refined;
    FitResult refined = fitMetaballs(in, o);
    EXPECT_GE(refined.error.psnrDb, paper + 2.0) << "paper " << paper;
    EXPECT_GE(refined.error.psnrDb, mp + 1.0) << "mp " << mp;
    EXPECT_LE(refined.model.metaballs.size(), 40u);
    for (const Metaball& b : refined.model.metaballs) {
        EXPECT_GT(b.density, 0);
        EXPECT_LE(b.radius, o.maxRadius);
    }
}

TEST(RefinedFit, BeatsPaperOnARealFrame) {
    FitInputs in = test::maskedIrmaFrame();
    FitOptions o;
    o.maxMetaballs = 1500;
    o.tolerance = 1e-12;
    o.method = FitMethod::paper;
    double paper = fitMetaballs(in, o).error.psnrDb;
    o.method = FitMethod::refined;
    double refined = fitMetaballs(in, o).error.psnrDb;
    EXPECT_GE(refined, paper + 2.0) << "paper " << paper << " refined " << refined;
}

// No metaball centre ends on a pixel without data: on the real frame with its overlays and label
// bar masked, Gauss-Newton moved 126 of 6000 centres onto masked pixels (28 into the label bar,
// where nothing held them back: round blobs along the bottom of every render) before centres were
// kept off them.
TEST(RefinedFit, KeepsEveryCentreOnPixelsWithData) {
    FitInputs in = test::maskedIrmaFrame();
    FitOptions o;
    o.maxMetaballs = 3000;
    const FitResult r = fitMetaballs(in, o);
    ASSERT_GT(r.model.metaballs.size(), 2000u);
    int onMasked = 0;
    for (const Metaball& b : r.model.metaballs) {
        const int x = std::clamp(int(b.center[0]), 0, in.target.width - 1),
                  y = std::clamp(int(b.center[1]), 0, in.target.height - 1);
        onMasked += in.target.valid[size_t(y) * size_t(in.target.width) + size_t(x)] ? 0 : 1;
    }
    EXPECT_EQ(onMasked, 0);
}

}  // namespace
}  // namespace nephele
