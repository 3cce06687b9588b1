#include "nephele/core/metaball.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace nephele {
namespace {

// Simpson's rule of f along the chord at distance b, in double precision.
double chordByQuadrature(double b, double R) {
    double L2 = R * R - b * b;
    if (L2 <= 0) return 0;
    double L = std::sqrt(L2);
    const int n = 20000;
    double h = 2 * L / n, sum = 0;
    for (int i = 0; i <= n; ++i) {
        double t = -L + i * h;
        double s = (b * b + t * t) / (R * R);
        double f = s < 1 ? (1 - s) * (1 - s) * (9 - 4 * s) / 9 : 0;
        sum += f * (i == 0 || i == n ? 1 : (i % 2 ? 4 : 2));
    }
    return sum * h / 3;
}

TEST(FieldFunction, EndValues) {
    EXPECT_FLOAT_EQ(fieldFunction(0.0f), 1.0f);
    EXPECT_FLOAT_EQ(fieldFunction(1.0f), 0.0f);
    EXPECT_FLOAT_EQ(fieldFunction(2.0f), 0.0f);
}

TEST(FieldFunction, MatchesPaperPolynomial) {
    // Eq. 1: -4/9 (r/R)^6 + 17/9 (r/R)^4 - 22/9 (r/R)^2 + 1.
    for (double x = 0; x <= 1.0; x += 0.01) {
        double s = x * x;
        double paper = -4.0 / 9 * s * s * s + 17.0 / 9 * s * s - 22.0 / 9 * s + 1;
        EXPECT_NEAR(fieldFunction(float(s)), paper, 2e-6) << "r/R = " << x;
    }
}

TEST(FieldFunction, FlatAtBothEnds) {
    // df/dr -> 0 at r = 0 and r = R (the soft blend of Wyvill's function).
    const double R = 1, h = 1e-3;
    double at0 = (fieldFunction(float(h * h)) - fieldFunction(0.0f)) / h;
    double atR = (fieldFunction(0.0f + float((R - h) * (R - h))) - fieldFunction(1.0f)) / h;
    EXPECT_NEAR(at0, 0.0, 5e-3);
    EXPECT_NEAR(atR, 0.0, 5e-3);
    // A steeper slope in between, so the test would see a wrong function.
    double mid = (fieldFunction(0.25f + 0.001f) - fieldFunction(0.25f)) / 0.001;
    EXPECT_LT(mid, -0.5);
}

TEST(ChordIntegral, MatchesQuadrature) {
    for (double R : {0.7, 1.0, 3.0, 12.5, 32.0, 250.0}) {
        for (double frac = 0.0; frac < 1.0; frac += 0.037) {
            double b = frac * R;
            double expected = chordByQuadrature(b, R);
            double got = chordIntegral(float(b * b), float(R));
            EXPECT_NEAR(got, expected, 1e-5 * R + 1e-5 * expected) << "R = " << R << ", b = " << b;
        }
    }
}

TEST(ChordIntegral, CentreAndOutside) {
    EXPECT_NEAR(chordIntegral(0.0f, 10.0f), 10.0 * 944.0 / 945.0, 1e-5);
    EXPECT_EQ(chordIntegral(100.0f, 10.0f), 0.0f);
    EXPECT_EQ(chordIntegral(101.0f, 10.0f), 0.0f);
}

TEST(EvalDensity, SumsFieldsOfEq1) {
    std::vector<Metaball> balls{{{0, 0, 0}, 2.0f, 0.5f}, {{1, 0, 0}, 1.0f, 2.0f}};
    float p = evalDensity(balls, {0.5f, 0, 0});
    float expected = 0.5f * fieldFunction(0.0625f) + 2.0f * fieldFunction(0.25f);
    EXPECT_NEAR(p, expected, 1e-6);
    EXPECT_EQ(evalDensity(balls, {5, 5, 5}), 0.0f);
}

}  // namespace
}  // namespace nephele
