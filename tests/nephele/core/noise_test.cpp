#include "nephele/core/noise.h"

#include "nephele/core/volume.h"
#include "test_util.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace nephele {
namespace {

// Points spread over many noise periods (the noise's period is 4 s along rotated axes).
std::vector<Vec3> randomPoints(int n, float extentKm, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> d(0.0f, extentKm);
    std::vector<Vec3> out(static_cast<size_t>(n));
    for (Vec3& p : out) p = {d(rng), d(rng), d(rng)};
    return out;
}

TEST(Noise, TileIsUniformAndDependsOnTheSeedAlone) {
    int n = 0;
    const std::vector<float>& a = noiseTile(7, n);
    ASSERT_EQ(a.size(), size_t(n) * n * n);
    // Rank-transformed: every value in (0, 1), mean 1/2, a flat histogram.
    std::vector<int> bins(10, 0);
    double mean = 0;
    for (float v : a) {
        ASSERT_GT(v, 0.0f);
        ASSERT_LT(v, 1.0f);
        mean += v;
        ++bins[size_t(std::min(9, int(v * 10)))];
    }
    EXPECT_NEAR(mean / double(a.size()), 0.5, 1e-6);
    for (int b : bins) EXPECT_NEAR(double(b) / double(a.size()), 0.1, 1e-4);
    // The same seed gives the same tile, another seed another one.
    std::vector<float> again = noiseTile(7, n);
    EXPECT_EQ(a, again);
    const std::vector<float>& other = noiseTile(8, n);
    size_t same = 0;
    for (size_t i = 0; i < a.size(); ++i) same += a[i] == other[i];
    EXPECT_LT(same, a.size() / 100);
    // Spatially coherent (a noise, not white): neighbours are close.
    double step = 0;
    for (int i = 0; i + 1 < n; ++i) step += std::abs(a[size_t(i) + 1] - a[size_t(i)]);
    EXPECT_LT(step / (n - 1), 0.15);
    // Pinned: the tile of seed 7, FNV-1a of its bytes. On 2026-12-25 the tile's build was
    // restructured (a cell's gradients and feature points gathered once, four nodes at a time,
    // the rank by integer keys); the code before gave this same hash. A change here changes every
    // render with --detail-noise: make it on purpose, and say so.
    uint64_t fnv = 14695981039346656037ULL;
    for (float v : a) {
        uint32_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        for (int byte = 0; byte < 4; ++byte) fnv = (fnv ^ ((bits >> (8 * byte)) & 0xffU)) * 1099511628211ULL;
    }
    EXPECT_EQ(fnv, 0xd64e5833b9b48d6dULL) << std::hex << fnv;
}

TEST(Noise, ErosionPreservesTheMeanDensityEverywhere) {
    // E[g] = 1 for every thinness and amount, measured over points spread over many periods.
    DetailNoise settings{1.0f, 2.0f, 3};
    const float c = 1.5f;
    NoiseErosion noise(settings, settings.scaleKm, c);
    const std::vector<Vec3> points = randomPoints(200000, 400.0f, 11);
    for (float rho : {0.02f, 0.1f, 0.3f, 1.0f, 3.0f}) {
        for (float a : {0.3f, 1.0f}) {
            double sum = 0, zeros = 0;
            for (const Vec3& p : points) {
                const float e = noise.erode(rho, p, a);
                EXPECT_GE(e, 0.0f);
                sum += e;
                zeros += e == 0.0f;
            }
            const double mean = sum / double(points.size()) / rho;
            EXPECT_NEAR(mean, 1.0, 0.01) << "rho " << rho << " amount " << a;
            // Thin cloud is eroded into holes; dense cloud keeps its density.
            if (rho <= 0.02f && a == 1.0f) {
                EXPECT_GT(zeros / double(points.size()), 0.3);
            }
            if (rho >= 3.0f) {
                EXPECT_EQ(zeros, 0.0);
            }
        }
    }
    // The closed form of the factor: E over uniform u of f(x, u) / E[f] is 1.
    for (float x : {0.0f, 0.3f, 0.8f})
        for (float a : {0.2f, 0.7f, 1.0f}) {
            double sum = 0;
            const int n = 100000;
            for (int i = 0; i < n; ++i) sum += NoiseErosion::factor(x, (float(i) + 0.5f) / float(n), a);
            EXPECT_NEAR(sum / n, 1.0, 1e-4) << "x " << x << " a " << a;
        }
}

// A lattice holding one smooth cloud, 40 x 40 x 12 km, 0.5 km nodes.
Lattice blobLattice() {
    Lattice L;
    L.nx = L.ny = 81;
    L.nz = 25;
    L.origin = {0, 0, 0};
    L.voxel = {0.5f, 0.5f, 0.5f};
    L.values.resize(size_t(L.nx) * L.ny * L.nz);
    for (int k = 0; k < L.nz; ++k)
        for (int j = 0; j < L.ny; ++j)
            for (int i = 0; i < L.nx; ++i) {
                const float x = (float(i) - 40) / 30, y = (float(j) - 40) / 30, z = (float(k) - 10) / 6;
                L.values[L.index(i, j, k)] = std::max(0.0f, 1 - x * x - y * y - z * z);
            }
    return L;
}

TEST(Noise, WarpKeepsEveryColumnsIntegral) {
    // With an extinction so large that no cloud counts as thin, only the vertical warp acts: the
    // integral of each column must be the lattice's, column by column (a change of variables).
    const Lattice L = blobLattice();
    DetailNoise settings{1.0f, 1.0f, 5};
    NoiseErosion noise(settings, settings.scaleKm, 1e6f);
    double worst = 0, moved = 0;
    for (float x = 8; x <= 32; x += 3.1f)
        for (float y = 8; y <= 32; y += 2.9f) {
            double plain = 0, warped = 0, diff = 0;
            const int n = 4000;
            const float dz = 12.0f / float(n);
            for (int k = 0; k < n; ++k) {
                const Vec3 p{x, y, (float(k) + 0.5f) * dz};
                const float a = L.sample(p), b = noise.density(L, p, 1.0f);
                plain += a * dz;
                warped += b * dz;
                diff += std::abs(a - b) * dz;
            }
            worst = std::max(worst, std::abs(warped - plain) / plain);
            moved = std::max(moved, diff / plain);
        }
    EXPECT_LT(worst, 2e-3);
    EXPECT_GT(moved, 0.05);  // and the warp does move density (a test that can fail)
    std::printf("warp: largest column change %.2e, largest |moved| %.3f of the column\n", worst, moved);
}

// The four-lane density and shadow (the march's) are the scalar ones lane by lane, to float
// rounding (their exponential is simd::exp), at points in and around a cloud with a different
// amount in each lane; and they are not trivially so: the noise does change the density there.
TEST(Noise, FourLanesAreTheScalarNoiseInEachLane) {
    const Lattice L = blobLattice();
    DetailNoise settings{1.0f, 1.5f, 9};
    NoiseErosion noise(settings, settings.scaleKm, 2.0f);
    const Vec3 sun = normalize(Vec3{0.3f, -0.5f, 0.6f});
    const std::vector<Vec3> points = randomPoints(4000, 40.0f, 5);
    double worstDensity = 0, worstShadow = 0, changed = 0;
    int inCloud = 0;
    for (size_t n = 0; n + 4 <= points.size(); n += 4) {
        simd::F x, y, z, a;
        for (int l = 0; l < 4; ++l) {
            const Vec3 p = points[n + size_t(l)];
            x[l] = p.x;
            y[l] = p.y;
            z[l] = p.z * 0.3f;  // the cloud's 12 km
            a[l] = 0.25f + 0.25f * float(l);
        }
        const simd::F d4 = noise.density(L, x, y, z, a), s4 = noise.sunDepthOffset(L, x, y, z, sun, a);
        for (int l = 0; l < 4; ++l) {
            const Vec3 p{x[l], y[l], z[l]};
            const float d = noise.density(L, p, a[l]), s = noise.sunDepthOffset(L, p, sun, a[l]);
            worstDensity = std::max(worstDensity, double(std::abs(d4[l] - d)) / (std::abs(d) + 1e-3));
            worstShadow = std::max(worstShadow, double(std::abs(s4[l] - s)) / (std::abs(s) + 1e-3));
            if (L.sample(p) > 0) {
                ++inCloud;
                changed += std::abs(d - L.sample(p));
            }
        }
    }
    EXPECT_LT(worstDensity, 1e-5);
    EXPECT_LT(worstShadow, 1e-5);
    ASSERT_GT(inCloud, 500);
    EXPECT_GT(changed / inCloud, 0.02);
    // A lane too far for the lanes' integer tile coordinates (5e7 km: 1.7e9 tile nodes with its
    // lookups' reach) sends all four one at a time, with the scalar results.
    const simd::F far{5e7f, 20.0f, 21.0f, 22.0f}, mid = simd::splat(20.0f), one = simd::splat(1.0f);
    const simd::F d4 = noise.density(L, far, mid, simd::splat(4.0f), one);
    for (int l = 0; l < 4; ++l) EXPECT_EQ(d4[l], noise.density(L, {far[l], 20.0f, 4.0f}, 1.0f)) << "lane " << l;
    EXPECT_GT(d4[1], 0.0f);
}

TEST(Noise, AmountFadesWithThePixelFootprint) {
    DetailNoise settings{0.8f, 2.0f, 1};
    NoiseErosion noise(settings, settings.scaleKm, 1.0f);
    EXPECT_FLOAT_EQ(noise.amountAt(0.1f), 0.8f);
    EXPECT_FLOAT_EQ(noise.amountAt(1.0f), 0.8f);
    EXPECT_FLOAT_EQ(noise.amountAt(4.0f), 0.0f);
    EXPECT_FLOAT_EQ(noise.amountAt(8.0f), 0.0f);
    EXPECT_FLOAT_EQ(noise.amountAt(3.0f), 0.0f);
    EXPECT_NEAR(noise.amountAt(2.5f), 0.8f * 0.25f, 1e-6);
    EXPECT_FALSE(NoiseErosion(DetailNoise{}, 1.0f, 1.0f).active());
}

}  // namespace
}  // namespace nephele
