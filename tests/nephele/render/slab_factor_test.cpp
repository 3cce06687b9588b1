// The exact-slab table's lookup (slab_factor.h): the stored factors at the knots, linear between
// them, the blend toward the horizon, the optics it holds, and the viewer's copy of the table.
#include "nephele/render/slab_factor.h"

#include <cmath>

#include <gtest/gtest.h>

namespace nephele {
namespace {

// The factor at knot indices (sun i, thickness j, view k, azimuth a) of the viewer's copy, which
// is the table itself in texture order.
float stored(const SlabTable& t, size_t i, size_t j, size_t k, size_t a) {
    return t.factors[((i * size_t(t.phiCount) + a) * t.mu.size() + k) * size_t(t.tcCount) + j];
}

TEST(SlabFactor, ReadsTheStoredFactorsAtTheKnots) {
    const SlabTable t = slabTable();
    ASSERT_EQ(t.factors.size(), t.mu0.size() * t.mu.size() * size_t(t.tcCount) * size_t(t.phiCount));
    EXPECT_TRUE(slabTableApplies(t.g, t.albedo));
    for (size_t i = 0; i < t.mu0.size(); i += 3)
        for (size_t k = 0; k < t.mu.size(); ++k)
            for (size_t a = 0; a < size_t(t.phiCount); ++a) {
                const float phi = float(a) * 3.14159265f / float(t.phiCount - 1);
                const SlabRow row = slabRow(t.mu0[i], t.mu[k], std::cos(phi));
                for (size_t j = 0; j < size_t(t.tcCount); ++j) {
                    const float tc = std::exp2(float(t.log2TcMin) + float(j));
                    const float want = stored(t, i, j, k, a);
                    EXPECT_NEAR(row.at(tc), want, 2e-3f * want) << i << " " << j << " " << k << " " << a;
                    EXPECT_NEAR(slabFactor(t.mu0[i], t.mu[k], std::cos(phi), tc), want, 2e-3f * want);
                }
            }
}

TEST(SlabFactor, IsLinearBetweenKnotsAndHeldBeyondThem) {
    const SlabTable t = slabTable();
    const SlabRow row = slabRow(t.mu0[4], t.mu[5], 1.0f);
    // Half way in log2 of the thickness between the second and third knots.
    const float tc1 = std::exp2(float(t.log2TcMin) + 1), tc2 = 2 * tc1;
    EXPECT_NEAR(row.at(std::sqrt(tc1 * tc2)), 0.5f * (row.at(tc1) + row.at(tc2)), 1e-5f);
    EXPECT_FLOAT_EQ(row.at(1e-6f), row.at(std::exp2(float(t.log2TcMin))));
    EXPECT_FLOAT_EQ(row.at(1e6f), row.at(std::exp2(float(t.log2TcMin + t.tcCount - 1))));
    // Between two sun cosines, two view cosines: the mean of the corners at the midpoint.
    const float m = 0.5f * (t.mu0[6] + t.mu0[7]), v = 0.5f * (t.mu[2] + t.mu[3]);
    float corners = 0;
    for (int di = 0; di < 2; ++di)
        for (int dk = 0; dk < 2; ++dk) corners += slabRow(t.mu0[size_t(6 + di)], t.mu[size_t(2 + dk)], 0.0f).at(8.0f);
    EXPECT_NEAR(slabFactor(m, v, 0.0f, 8.0f), 0.25f * corners, 1e-4f);
}

TEST(SlabFactor, IsOneFromBelowAndBlendsToOneAtTheHorizon) {
    const SlabTable t = slabTable();
    EXPECT_EQ(slabFactor(0.5f, -0.3f, 1.0f, 8.0f), 1.0f);
    EXPECT_EQ(slabFactor(0.5f, 0.0f, 1.0f, 8.0f), 1.0f);
    const float edge = slabFactor(0.5f, t.mu[0], 1.0f, 8.0f);
    EXPECT_NEAR(slabFactor(0.5f, 0.5f * t.mu[0], 1.0f, 8.0f), 0.5f * (1.0f + edge), 1e-5f);
}

TEST(SlabFactor, HoldsOnlyItsOwnOptics) {
    EXPECT_TRUE(slabTableApplies(0.8f, 1.0f));
    EXPECT_FALSE(slabTableApplies(0.6f, 1.0f));
    EXPECT_FALSE(slabTableApplies(0.8f, 0.9f));
}

// The Monte Carlo's physics, on the table itself: straight down the view does not depend on the
// azimuth (within the photons' noise), every factor is positive and finite, and under an
// overhead sun toward the zenith a thick slab's two-stream radiance is too dark (factor above 1:
// the plane-parallel deficit docs/light-check.md measures) while a 10 degree sun's is too bright.
TEST(SlabFactor, TheTableHasTheMonteCarlosShape) {
    const SlabTable t = slabTable();
    for (float f : t.factors) EXPECT_TRUE(std::isfinite(f) && f > 0.1f && f < 10.0f) << f;
    for (size_t i = 0; i < t.mu0.size(); ++i)
        for (size_t j = 2; j < size_t(t.tcCount); ++j)
            EXPECT_NEAR(stored(t, i, j, t.mu.size() - 1, 0), stored(t, i, j, t.mu.size() - 1, size_t(t.phiCount - 1)),
                        0.03f * stored(t, i, j, t.mu.size() - 1, 0))
                << "sun " << t.mu0[i] << " thickness index " << j;
    EXPECT_GT(slabFactor(1.0f, 1.0f, 1.0f, 16.0f), 1.03f);
    EXPECT_LT(slabFactor(0.17f, 1.0f, 1.0f, 16.0f), 0.97f);
}

}  // namespace
}  // namespace nephele
