// The renderer's lattices (core/volume.h): the occupied blocks hold every non-zero node, the
// detail factor and the macro grid computed on them alone equal the full passes, the sun's
// optical depth built with per-level weights equals each ray summed on its own, and the zero-start
// allocator gives zeros.
#include "nephele/core/volume.h"

#include "nephele/core/synthesis.h"
#include "test_util.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace nephele {
namespace {

// Metaballs of radius 1-9 pixels scattered over part of a 96 x 64 field (so that much of the
// lattice is empty), with a detail factor on every pixel.
CloudModel scatteredModel() {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> x(4.0f, 60.0f), y(4.0f, 40.0f), z(1.0f, 6.0f), r(1.0f, 9.0f), q(0.05f, 0.6f),
        d(0.2f, 2.5f);
    std::vector<Metaball> balls;
    for (int i = 0; i < 60; ++i) balls.push_back({{x(rng), y(rng), z(rng)}, r(rng), q(rng)});
    CloudModel m = test::squareModel(96, 0.4f, balls);
    m.height = 64;
    m.detail.factor.resize(size_t(m.width) * size_t(m.height));
    for (float& f : m.detail.factor) f = quantiseDetail(d(rng));
    return m;
}

TEST(Volume, OccupiedBlocksHoldEveryNonZeroNode) {
    const CloudModel m = scatteredModel();
    const Lattice L = buildDensityLattice(m, {});
    const BlockMask& M = L.occupied;
    ASSERT_FALSE(M.empty());
    const int B = BlockMask::kBlock;
    size_t nonZero = 0, marked = 0;
    for (int k = 0; k < L.nz; ++k)
        for (int j = 0; j < L.ny; ++j)
            for (int i = 0; i < L.nx; ++i) {
                if (L.values[L.index(i, j, k)] == 0.0f) continue;
                ++nonZero;
                // Every block that holds the node (its own and, on a boundary, the one before).
                for (int bk = std::max(0, (k - 1) / B); bk <= std::min(M.bz - 1, k / B); ++bk)
                    for (int bj = std::max(0, (j - 1) / B); bj <= std::min(M.by - 1, j / B); ++bj)
                        for (int bi = std::max(0, (i - 1) / B); bi <= std::min(M.bx - 1, i / B); ++bi)
                            if (bi * B <= i && i <= bi * B + B && bj * B <= j && j <= bj * B + B && bk * B <= k &&
                                k <= bk * B + B) {
                                ASSERT_TRUE(M.at(bi, bj, bk)) << "node " << i << "," << j << "," << k;
                            }
            }
    for (uint8_t b : M.marked) marked += b;
    EXPECT_GT(nonZero, 1000u);
    // The test means something only if the mask leaves blocks out.
    EXPECT_LT(double(marked), 0.8 * double(M.marked.size()));
}

TEST(Volume, DetailAndMacroGridOnOccupiedBlocksEqualTheFullPasses) {
    const CloudModel m = scatteredModel();
    const Lattice withMask = buildDensityLattice(m, {});
    CloudModel plain = m;
    plain.detail = {};
    Lattice full = buildDensityLattice(plain, {});
    full.occupied = {};  // unknown: every node visited
    applyDetail(full, m);
    ASSERT_EQ(full.values.size(), withMask.values.size());
    EXPECT_TRUE(std::equal(full.values.begin(), full.values.end(), withMask.values.begin()));
    const MacroGrid a = buildMacroGrid(withMask), b = buildMacroGrid(full);
    EXPECT_EQ(a.maxValue, b.maxValue);
}

// Each sun ray summed on its own, down its column of the sheared lattice: the trapezoid rule on
// one bilinear density sample at each node's own position, which buildSunDepth reproduces with
// weights found once per level.
float rayByRay(const Lattice& density, const SunDepth& s, float extinction, Vec3 sun, int i, int j, int k) {
    const Lattice& S = s.sheared;
    const float hz = density.voxel.z, scale = 0.5f * extinction * hz / sun.z;
    const float u = S.origin.x + float(i) * S.voxel.x, v = S.origin.y + float(j) * S.voxel.y;
    double tau = 0;
    float above = 0;
    for (int l = S.nz - 1; l >= k; --l) {
        const float z = float(l) * hz;
        const float rho = density.sampleLevel(u + z * s.shearX, v + z * s.shearY, l);
        if (l < S.nz - 1) tau += double(scale) * double(rho + above);
        above = rho;
    }
    return float(tau);
}

TEST(Volume, SunDepthWithPerLevelWeightsEqualsEachRaySummedAlone) {
    const CloudModel m = scatteredModel();
    const Lattice L = buildDensityLattice(m, {});
    const float c = 3.0f;
    // High, low and overhead suns, from every quarter (shears of both signs).
    for (auto [az, el] : {std::pair{135.0f, 35.0f}, {300.0f, 8.0f}, {30.0f, 60.0f}, {210.0f, 15.0f}, {0.0f, 90.0f}}) {
        const float a = az * float(M_PI) / 180.0f, e = el * float(M_PI) / 180.0f;
        const Vec3 sun{std::sin(a) * std::cos(e), -std::cos(a) * std::cos(e), std::sin(e)};
        const SunDepth s = buildSunDepth(L, sun, c);
        const Lattice& S = s.sheared;
        double worst = 0, largest = 0;
        std::mt19937 rng(3);
        for (int n = 0; n < 4000; ++n) {
            const int i = int(rng() % uint32_t(S.nx)), j = int(rng() % uint32_t(S.ny)), k = int(rng() % uint32_t(S.nz));
            const float want = rayByRay(L, s, c, sun, i, j, k), got = S.values[S.index(i, j, k)];
            worst = std::max(worst, double(std::abs(got - want)));
            largest = std::max(largest, double(want));
        }
        EXPECT_GT(largest, 0.5) << "sun " << az << "/" << el;  // the samples see real shadows
        // The same sums; only the rounding of each sample's position differs.
        EXPECT_LE(worst, 1e-5 * std::max(1.0, largest)) << "sun " << az << "/" << el;
    }
}

// The column above each node is the overhead sun's optical depth (buildSunDepth, summed the same
// way) over the extinction, on every node and on every other one; a coarse lattice's last row and
// column beyond the density's last node read 0.
TEST(Volume, ColumnAboveIsTheOverheadSunsDepthOnEveryStrideThNode) {
    const CloudModel m = scatteredModel();
    const Lattice L = buildDensityLattice(m, {});
    const float c = 3.0f;
    const SunDepth overhead = buildSunDepth(L, {0, 0, 1}, c);
    double largest = 0;
    for (int stride : {1, 2, 3}) {
        const Lattice A = columnAbove(L, c, stride);
        ASSERT_EQ(A.nz, L.nz);
        EXPECT_GE((A.nx - 1) * stride, L.nx - 1);
        for (int k = 0; k < A.nz; ++k)
            for (int j = 0; j < A.ny; ++j)
                for (int i = 0; i < A.nx; ++i) {
                    const float got = A.values[A.index(i, j, k)];
                    if (i * stride >= L.nx || j * stride >= L.ny) {
                        EXPECT_EQ(got, 0.0f);
                        continue;
                    }
                    const float want = overhead.sheared.values[overhead.sheared.index(i * stride, j * stride, k)];
                    ASSERT_NEAR(got, want, 1e-5f * std::max(1.0f, want)) << stride << " " << i << " " << j << " " << k;
                    largest = std::max(largest, double(want));
                    if (k == A.nz - 1) {
                        EXPECT_EQ(got, 0.0f);  // nothing above the top
                    }
                }
    }
    EXPECT_GT(largest, 0.5);  // real columns
}

double latticeMass(const Lattice& L) {
    double sum = 0;
    for (float v : L.values) sum += double(v);
    return sum * double(L.voxel.x) * double(L.voxel.y) * double(L.voxel.z);
}

// A view whose pixels are 8 or more spacings wide gets a coarse lattice, prefiltered: metaballs
// narrower than 1.5 of its spacings are widened at a density that keeps their mass, and the detail factor
// is averaged over each cell. Its integral (with the detail) stays that of the full lattice; the
// same spacing without the prefilter (given as voxelKm) catches or misses the small metaballs.
TEST(Volume, CoarseLatticeForLargePixelsKeepsTheMass) {
    const CloudModel m = scatteredModel();
    const float px = float(m.pixelSizeKm);
    const Lattice fine = buildDensityLattice(m, {});
    VolumeOptions small;
    small.footprintKm = 20.0f * px;  // half of it is 10 px: the spacing becomes 8 px
    const Spacing s = latticeSpacing(m, small);
    ASSERT_TRUE(s.prefiltered);
    EXPECT_FLOAT_EQ(s.horizontal, 8.0f * px);
    EXPECT_FLOAT_EQ(s.vertical, latticeSpacing(m, {}).vertical);
    const Lattice coarse = buildDensityLattice(m, small);
    EXPECT_FLOAT_EQ(coarse.voxel.x, 8.0f * px);
    EXPECT_LT(coarse.values.size() * 30, fine.values.size());
    const double want = latticeMass(fine), got = latticeMass(coarse);
    EXPECT_NEAR(got / want, 1.0, 0.03);
    VolumeOptions pointSampled;
    pointSampled.voxelKm = 8.0f * px;
    EXPECT_FALSE(latticeSpacing(m, pointSampled).prefiltered);
    EXPECT_GT(std::abs(latticeMass(buildDensityLattice(m, pointSampled)) / want - 1.0), 0.06);
    // Footprints under 8 spacings keep the lattice as it is.
    small.footprintKm = 7.9f * px;
    EXPECT_FALSE(latticeSpacing(m, small).prefiltered);
    EXPECT_EQ(buildDensityLattice(m, small).values.size(), fine.values.size());
}

TEST(Volume, ZeroStartAllocatorGivesZeros) {
    for (size_t n : {size_t(1000), size_t(5'000'000)}) {  // from calloc, and mapped (20 MB)
        LatticeValues v;
        v.resize(n);
        EXPECT_TRUE(std::all_of(v.begin(), v.end(), [](float x) { return x == 0.0f; })) << n;
        v[n / 2] = 2.5f;
        LatticeValues copy = v;
        EXPECT_EQ(copy[n / 2], 2.5f);
        EXPECT_EQ(copy[n - 1], 0.0f);
        v.assign(n, 0.0f);  // storage already there is cleared by assign (resize would keep old bits)
        EXPECT_EQ(v[n / 2], 0.0f);
    }
}

}  // namespace
}  // namespace nephele
