#include "nephele/io/vdb_export.h"

#include "nephele/core/volume.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(VdbExport, ReadBackEqualsTheAnalyticDensity) {
    // (The background does not enter the exported density.)
    CloudModel m =
        test::squareModel(40, 0.5f, {{{20, 20, 6}, 8, 0.3f}, {{14, 22, 8}, 5, 0.2f}, {{26, 16, 5}, 6, 0.25f}});
    test::TempDir dir;
    VdbExportOptions o;
    o.voxelKm = 0.25f;
    VdbExportStats s = exportVdb(m, dir.file("c.vdb"), o);
    EXPECT_GT(s.activeVoxels, 1000);
    std::vector<WorldBall> balls = worldBalls(m);
    std::mt19937 rng(2);
    std::uniform_real_distribution<float> ux(8, 32), uz(1, 11);
    double maxErr = 0, maxRho = 0;
    for (int t = 0; t < 300; ++t) {
        Vec3 p{ux(rng), ux(rng), uz(rng)};
        float exact = exactDensity(balls, p);
        float got = sampleVdb(dir.file("c.vdb"), p.x, -p.y, p.z);  // the file's y runs north
        maxErr = std::max(maxErr, double(std::abs(got - exact)));
        maxRho = std::max(maxRho, double(exact));
    }
    // Trilinear interpolation error at h = R/20 or finer: a small fraction of the peak density.
    EXPECT_LT(maxErr, 0.02 * maxRho);
    // Exactly the analytic value at a voxel centre.
    const float kz = std::round(6.0f / s.voxelZKm) * s.voxelZKm;
    Vec3 c{80 * s.voxelKm, 80 * s.voxelKm, kz};
    EXPECT_NEAR(sampleVdb(dir.file("c.vdb"), c.x, -c.y, c.z), exactDensity(balls, c), 1e-5);
    // Nothing below the ground, nothing far away.
    EXPECT_EQ(sampleVdb(dir.file("c.vdb"), 20, -20, -1), 0.0f);
    EXPECT_EQ(sampleVdb(dir.file("c.vdb"), 100, -100, 5), 0.0f);
}

TEST(VdbExport, DetailFieldMultipliesEachColumn) {
    CloudModel m = test::squareModel(40, 0.5f, {{{20, 20, 6}, 8, 0.3f}, {{14, 22, 8}, 5, 0.2f}});
    std::mt19937 rng(4);
    std::uniform_real_distribution<float> u(0.0f, 4.0f);
    m.detail.factor.resize(40 * 40);
    for (float& f : m.detail.factor) f = quantiseDetail(u(rng));
    test::TempDir dir;
    VdbExportOptions o;
    o.voxelKm = 0.5f;
    VdbExportStats s = exportVdb(m, dir.file("d.vdb"), o);
    const std::vector<WorldBall> balls = worldBalls(m);
    // At voxel centres: Eq. 1 times D at the column's (x, y), D bilinear between pixel centres.
    for (int t = 0; t < 200; ++t) {
        std::uniform_int_distribution<int> ui(16, 64), uk(2, 30);
        const Vec3 p{float(ui(rng)) * s.voxelKm, float(ui(rng)) * s.voxelKm, float(uk(rng)) * s.voxelZKm};
        const float want = exactDensity(m, balls, p);
        EXPECT_NEAR(sampleVdb(dir.file("d.vdb"), p.x, -p.y, p.z), want, 1e-5f + 1e-5f * want);
    }
}

TEST(VdbExport, BadPathsAreNamed) {
    CloudModel m;
    m.width = m.height = 4;
    m.synthesis.backgroundValue = 0.1f;
    try {
        exportVdb(m, "/no/such/dir/c.vdb");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/no/such/dir/c.vdb"), std::string::npos);
    }
    EXPECT_THROW(sampleVdb("/no/such.vdb", 0, 0, 0), Error);
}

}  // namespace
}  // namespace nephele
