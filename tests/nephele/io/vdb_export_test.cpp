#include "nephele/io/vdb_export.h"

#include "nephele/core/volume.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include <cmath>
#include <filesystem>
#include <optional>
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
    o.extinction = 1.0f;  // the bare density
    VdbExportStats s = exportVdb(m, dir.file("c.vdb"), o);
    EXPECT_GT(s.activeVoxels, 1000);
    EXPECT_EQ(s.voxelZKm, s.voxelKm);  // --voxel-size: cubic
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
    o.extinction = 1.0f;  // the bare density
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

TEST(VdbExport, TheGridIsExtinctionInPerKm) {
    // Eq. 1 times C at voxel centres, with C the renderer's default extinction unless given; the
    // default (flat) voxels of the renderer's lattice and cubic ones.
    CloudModel m = test::squareModel(40, 0.4f, {{{20, 20, 6}, 8, 0.3f}, {{14, 22, 8}, 5, 0.2f}});
    const std::vector<WorldBall> balls = worldBalls(m);
    const float cDefault = defaultExtinction(m);
    ASSERT_GT(cDefault, 0);
    test::TempDir dir;
    struct Case {
        std::optional<float> extinction;
        float voxelKm;
    };
    for (const Case& k : {Case{std::nullopt, 0.0f}, Case{40.0f, 0.0f}, Case{std::nullopt, 0.2f}}) {
        VdbExportOptions o;
        o.extinction = k.extinction;
        if (k.voxelKm > 0) o.voxelKm = k.voxelKm;
        const std::string file = dir.file("e.vdb");
        VdbExportStats s = exportVdb(m, file, o);
        const float c = k.extinction ? *k.extinction : cDefault;
        EXPECT_FLOAT_EQ(s.extinction, c);
        if (k.voxelKm > 0) {
            EXPECT_FLOAT_EQ(s.voxelKm, k.voxelKm);
            EXPECT_FLOAT_EQ(s.voxelZKm, k.voxelKm);
        } else {
            const Spacing sp = latticeSpacing(m, {});  // the renderer's lattice
            EXPECT_FLOAT_EQ(s.voxelKm, sp.horizontal);
            EXPECT_FLOAT_EQ(s.voxelZKm, sp.vertical);
            EXPECT_LT(s.voxelZKm, s.voxelKm);
        }
        double worst = 0, peak = 0;
        // Voxel centres through the two metaballs (x 6-28 km, y 12-30 km, z 1-11 km).
        for (int k3 = 0; k3 < 8; ++k3)
            for (int j = 0; j < 7; ++j)
                for (int i = 0; i < 9; ++i) {
                    Vec3 p{std::round((6.0f + 2.7f * float(i)) / s.voxelKm) * s.voxelKm,
                           std::round((12.0f + 3.0f * float(j)) / s.voxelKm) * s.voxelKm,
                           std::round((1.0f + 1.4f * float(k3)) / s.voxelZKm) * s.voxelZKm};
                    const double want = double(c) * exactDensity(balls, p);
                    worst = std::max(worst, double(std::abs(sampleVdb(file, p.x, -p.y, p.z) - want)));
                    peak = std::max(peak, want);
                }
        EXPECT_GT(peak, 0.1 * s.maxExtinction);
        EXPECT_LT(worst, 1e-5 * peak) << "extinction " << c << ", voxel " << k.voxelKm;
        EXPECT_NEAR(s.maxExtinction, c * s.maxDensity, 1e-4 * s.maxExtinction);
    }
    EXPECT_THROW(exportVdb(m, dir.file("bad.vdb"), VdbExportOptions{std::nullopt, -1.0f}), UsageError);
}

TEST(VdbExport, TheGridKeepsEquationOnesIntegral) {
    // One metaball cut by the ground (centre 2 px up, radius 8 px), one wholly above it: the
    // voxels' sum times their volume approaches Eq. 1's integral above z = 0 as the voxels shrink.
    CloudModel m = test::squareModel(40, 0.5f, {{{20, 20, 2}, 8, 0.3f}, {{12, 26, 9}, 5, 0.2f}});
    test::TempDir dir;
    // The error is first order in h: the voxels at z = 0 reach h/2 below the ground.
    float previous = 2;
    for (float h : {0.5f, 0.25f, 0.125f}) {
        VdbExportOptions o;
        o.voxelKm = h;
        o.extinction = 1.0f;
        const VdbExportStats s = exportVdb(m, dir.file("i.vdb"), o);
        EXPECT_NEAR(s.massKept, 1.0f, 0.05f * h + 0.005f) << "voxel " << h << " km";
        EXPECT_LT(std::abs(s.massKept - 1), std::abs(previous - 1)) << "voxel " << h << " km";
        previous = s.massKept;
    }
    // The default (flat) voxels too (1 x 1 x 0.83 km here).
    EXPECT_NEAR(exportVdb(m, dir.file("f.vdb")).massKept, 1.0f, 0.05f);
}

TEST(VdbExport, VoxelsCoarserThanTheCloudAreRefused) {
    // No voxel centre inside the metaball: an error naming the flag, and no file.
    CloudModel m = test::squareModel(40, 0.5f, {{{20, 20, 6}, 4, 0.3f}});
    test::TempDir dir;
    VdbExportOptions o;
    o.voxelKm = 1000.0f;
    try {
        exportVdb(m, dir.file("coarse.vdb"), o);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("--voxel-size 1000 km leaves every voxel centre outside"),
                  std::string::npos)
            << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(dir.file("coarse.vdb")));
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
