// Coherent fits (issue 16): frame k+1 fitted from frame k's metaballs moved along the flow keeps
// their identities, and the animation's matching follows them.
#include "nephele/animate/coherent.h"
#include "nephele/animate/animate.h"

#include "nephele/core/synthesis.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace nephele {
namespace {

constexpr int kSize = 96;

// Eq. 6 of these metaballs over a constant background of 0.2, as an image.
Image cloudImage(const std::vector<Metaball>& balls) {
    CloudModel m;
    m.width = m.height = kSize;
    m.synthesis.backgroundValue = 0.2f;
    m.metaballs = balls;
    Image img = makeImage(kSize, kSize);
    img.pixels = synthesize(m, std::vector<float>(size_t(kSize) * kSize, 0.2f));
    return img;
}

std::vector<Metaball> someClouds(float dx, float dy) {
    std::mt19937 rng(16);
    std::uniform_real_distribution<float> pos(22, 74), rad(4, 9), q(0.02f, 0.05f);
    std::vector<Metaball> balls;
    for (int i = 0; i < 14; ++i) {
        Metaball b;
        b.center = {pos(rng) + dx, pos(rng) + dy, 2};
        b.radius = rad(rng);
        b.density = q(rng);
        balls.push_back(b);
    }
    return balls;
}

FitInputs inputsOf(const Image& img) {
    FitInputSpec spec;
    spec.image = "synthetic";
    spec.pixelSizeKm = 1.0;
    return fitInputsFromImages(img, std::nullopt, std::nullopt, spec);
}

FitOptions smallFit() {
    FitOptions o;
    o.maxMetaballs = 60;
    o.tolerance = 1e-9;
    o.maxRadius = 12;
    o.backgroundValue = 0.2f;
    o.detail = DetailMode::none;
    return o;
}

// A known shift of the whole image: >= 95% of the metaballs carry over, each moved by the shift,
// and the coherent fit is as good as the independent one at the same budget.
TEST(CoherentFit, CarriesMetaballsOverAKnownShift) {
    const float dx = 3, dy = 2;
    const FitInputs a = inputsOf(cloudImage(someClouds(0, 0)));
    const FitInputs b = inputsOf(cloudImage(someClouds(dx, dy)));
    const FitResult fa = fitMetaballs(a, smallFit());
    ASSERT_GE(fa.model.metaballs.size(), 50u);
    const Image bg = makeImage(kSize, kSize, 0.2f);
    const FitResult coherent = fitFromModel(fa.model, "a.json", bg, b, smallFit());
    const FitResult independent = fitMetaballs(b, smallFit());

    // Ids: 1..n in A's order for A's metaballs (A had none), new ones after.
    EXPECT_EQ(coherent.startMetaballs, int(fa.model.metaballs.size()));
    EXPECT_GE(coherent.carriedMetaballs, int(std::ceil(0.95 * double(fa.model.metaballs.size()))));
    // Each carried metaball moved by the shift: the median within a quarter pixel, 90% within a
    // pixel, and 95% of the cloud's mass (q R^3, a metaball's integral up to a constant) within
    // half a pixel (the ones that move further are faint correcting metaballs that Gauss-Newton
    // re-places).
    std::vector<float> errors;
    double mass = 0, massRight = 0;
    int carried = 0;
    for (const Metaball& m : coherent.model.metaballs) {
        ASSERT_NE(m.id, 0u);
        if (m.id > fa.model.metaballs.size()) continue;  // new
        ++carried;
        const Metaball& before = fa.model.metaballs[m.id - 1];
        const float e = std::hypot(m.center[0] - before.center[0] - dx, m.center[1] - before.center[1] - dy);
        errors.push_back(e);
        const double w = double(m.density) * m.radius * m.radius * m.radius;
        mass += w;
        massRight += e < 0.5f ? w : 0.0;
    }
    EXPECT_EQ(carried, coherent.carriedMetaballs);
    std::sort(errors.begin(), errors.end());
    ASSERT_FALSE(errors.empty());
    EXPECT_LT(errors[errors.size() / 2], 0.25f);
    EXPECT_LT(errors[size_t(0.9 * double(errors.size())) - 1], 1.0f);
    EXPECT_GE(massRight, 0.95 * mass);
    EXPECT_GE(coherent.error.psnrDb, independent.error.psnrDb - 0.3)
        << coherent.error.psnrDb << " dB coherent, " << independent.error.psnrDb << " dB independent";
    EXPECT_LE(coherent.model.metaballs.size(), size_t(smallFit().maxMetaballs));

    // The animation's matching follows the ids: (nearly) all moved, by identity.
    CloudModel ma = fa.model, mb = coherent.model;
    for (size_t i = 0; i < ma.metaballs.size(); ++i) ma.metaballs[i].id = uint32_t(i + 1);
    Flow flow;
    flow.width = flow.height = kSize;
    flow.dense.assign(size_t(kSize) * kSize, Vec2{dx, dy});
    const Interval iv = planInterval(ma, mb, flow, 6);
    EXPECT_EQ(iv.match.byId, coherent.carriedMetaballs);
    EXPECT_GE(iv.match.moved, int(std::ceil(0.95 * double(ma.metaballs.size()))));
    for (size_t i = 0; i < ma.metaballs.size(); ++i) {
        if (iv.match.bOfA[i] < 0) continue;
        const uint32_t id = mb.metaballs[size_t(iv.match.bOfA[i])].id;
        if (id <= ma.metaballs.size()) {
            EXPECT_EQ(id, ma.metaballs[i].id);  // carried: its own
        }
    }
}

// A model of another frame size cannot start a fit.
TEST(CoherentFit, RefusesAModelOfAnotherSize) {
    CloudModel other;
    other.width = 40;
    other.height = 30;
    const FitInputs b = inputsOf(cloudImage(someClouds(0, 0)));
    try {
        fitFromModel(other, "small.json", makeImage(40, 30, 0.2f), b, smallFit());
        FAIL() << "accepted a 40x30 model for a 96x96 image";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("small.json"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("40x30"), std::string::npos) << e.what();
    }
    // And the paper's method does not start from metaballs.
    FitOptions paper = smallFit();
    paper.method = FitMethod::paper;
    paper.start = FitStart{};
    EXPECT_THROW(checkFitOptions(paper), UsageError);
}

// Identities first: A's metaball with id 7 moves into B's id 7 although another B metaball is
// nearer; the nearest-neighbour rule pairs the rest among what is left.
TEST(MatchMetaballs, FollowsIdentitiesFirst) {
    std::vector<Metaball> a{{{10, 10, 0}, 2, 1, 7}, {{40, 40, 0}, 2, 1, 0}, {{70, 70, 0}, 2, 1, 9}};
    std::vector<Vec2> advected{{10, 10}, {40, 40}, {70, 70}};
    std::vector<Metaball> b{{{10.5f, 10, 0}, 2, 1, 0}, {{14, 10, 0}, 2, 1, 7}, {{41, 40, 0}, 2, 1, 12}};
    const Match m = matchMetaballs(advected, b, 5, 0, a);
    EXPECT_EQ(m.bOfA, (std::vector<int>{1, 2, -1}));  // id 7 -> B1; A1 (no id) -> nearest free, B2
    EXPECT_EQ(m.aOfB, (std::vector<int>{-1, 0, 1}));
    EXPECT_EQ(m.byId, 1);
    EXPECT_EQ(m.moved, 2);
    EXPECT_EQ(m.faded, 1);  // id 9 is not in B and nothing is near
    EXPECT_EQ(m.appeared, 1);
    // Without ids: the distance rule alone (A0 -> B0, the nearest).
    const Match d = matchMetaballs(advected, b, 5);
    EXPECT_EQ(d.bOfA[0], 0);
    EXPECT_EQ(d.byId, 0);
}

// The source images along the flow: s = 0 is a, s = 1 is b, and a uniform flow moves a's
// features by s of the shift.
TEST(InterpolateImages, MovesAlongTheFlow) {
    const Image a = cloudImage({{{40, 48, 0}, 8, 0.05f}});
    const Image b = cloudImage({{{56, 48, 0}, 8, 0.05f}});
    CloudModel ma, mb;
    ma.width = mb.width = ma.height = mb.height = kSize;
    Flow flow;
    flow.width = flow.height = kSize;
    flow.dense.assign(size_t(kSize) * kSize, Vec2{16, 0});
    const Interval iv = planInterval(ma, mb, flow, 6);
    const Image i0 = interpolateImages(iv, a, b, 0), i1 = interpolateImages(iv, a, b, 1);
    for (size_t k = 0; k < a.pixels.size(); ++k) {
        EXPECT_NEAR(i0.pixels[k], a.pixels[k], 1e-5f);
        EXPECT_NEAR(i1.pixels[k], b.pixels[k], 1e-5f);
    }
    // Half way, the brightest pixel is half way: x = 48 (pixel 47 or 48).
    const Image h = interpolateImages(iv, a, b, 0.5f);
    const size_t row = size_t(48) * kSize;
    const auto peak =
        std::max_element(h.pixels.begin() + std::ptrdiff_t(row), h.pixels.begin() + std::ptrdiff_t(row + kSize));
    const int x = int(peak - (h.pixels.begin() + std::ptrdiff_t(row)));
    EXPECT_GE(x, 47);
    EXPECT_LE(x, 48);
}

}  // namespace
}  // namespace nephele
