#include "nephele/util/simd.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace nephele {
namespace {

// The march's exponential against double-precision exp over the whole range it is used in: the
// relative error is what libm's expf has to within a few times (its 0.5 ulp is 6e-8).
TEST(Simd, ExpIsWithin1p5e7OfLibm) {
    double worst = 0;
    for (int n = 0; n < 400000; n += simd::kLanes) {
        simd::F x;
        for (int l = 0; l < simd::kLanes; ++l) x[l] = -87.0f + 175.0f * float(n + l) / 400000.0f;
        const simd::F y = simd::exp(x);
        for (int l = 0; l < simd::kLanes; ++l) {
            const double exact = std::exp(double(x[l]));
            worst = std::max(worst, std::abs(double(y[l]) - exact) / exact);
        }
    }
    EXPECT_LT(worst, 1.5e-7);
    // Exactly 1 at 0 (a step through no cloud leaves the transmittance as it is).
    EXPECT_EQ(simd::exp(simd::splat(0.0f))[0], 1.0f);
}

TEST(Simd, ExpClampsOutOfRangeAndNaNToFiniteValues) {
    const float inf = std::numeric_limits<float>::infinity();
    const simd::F y = simd::exp(simd::F{-1000.0f, -inf, std::numeric_limits<float>::quiet_NaN(), 1000.0f});
    for (int l = 0; l < 3; ++l) {
        EXPECT_GE(y[l], 0.0f);
        EXPECT_LT(y[l], 1e-37f);  // what it multiplies is negligible
    }
    EXPECT_TRUE(std::isfinite(y[3]));
    EXPECT_GT(y[3], 1e38f);
}

}  // namespace
}  // namespace nephele
