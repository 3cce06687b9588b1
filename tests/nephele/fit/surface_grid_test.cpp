#include "nephele/fit/surface_grid.h"

#include <random>

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(NearestSurfaceHeight, ConstructedCases) {
    std::vector<Metaball> balls{{{10, 10, 5}, 4, 1}};
    EXPECT_FLOAT_EQ(nearestSurfaceHeight(balls, 10, 10, 0, 1), 9);
    EXPECT_NEAR(nearestSurfaceHeight(balls, 12, 10, 0, 1), 5 + std::sqrt(12.0f), 1e-5);
    EXPECT_FLOAT_EQ(nearestSurfaceHeight(balls, 10, 10, 0, 0.5f), 7);
    EXPECT_FLOAT_EQ(nearestSurfaceHeight(balls, 20, 10, 1.5f, 1), 1.5f);  // misses: base plane
    balls.push_back({{10, 10, 8}, 2, 1});
    EXPECT_FLOAT_EQ(nearestSurfaceHeight(balls, 10, 10, 0, 1), 10);  // the higher of the two
}

TEST(SurfaceGrid, AgreesWithBruteForce) {
    std::mt19937 rng(4);
    std::uniform_real_distribution<float> ux(0, 200), uz(0, 20), ur(0.5f, 16);
    std::vector<Metaball> balls;
    SurfaceGrid grid(200, 200, 16);
    for (int i = 0; i < 300; ++i) {
        balls.push_back({{ux(rng), ux(rng), uz(rng)}, ur(rng), 1});
        grid.insert(balls.back(), uint32_t(i));
    }
    for (int t = 0; t < 2000; ++t) {
        float x = ux(rng), y = ux(rng);
        EXPECT_EQ(grid.surfaceHeight(balls, x, y, 1.0f, 0.3f), nearestSurfaceHeight(balls, x, y, 1.0f, 0.3f));
    }
}

}  // namespace
}  // namespace nephele
