#include "nephele/core/synthesis.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace nephele {
namespace {

CloudModel randomModel(int w, int h, int count, unsigned seed) {
    CloudModel m;
    m.width = w;
    m.height = h;
    m.synthesis.backgroundValue = 0.2f;
    m.synthesis.kappa1 = 0.9f;
    m.synthesis.gain = 1.3f;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> ux(-5, float(w) + 5), uy(-5, float(h) + 5), ur(0.5f, 20), uq(0, 0.05f);
    for (int i = 0; i < count; ++i) m.metaballs.push_back({{ux(rng), uy(rng), 0}, ur(rng), uq(rng)});
    return m;
}

TEST(Synthesis, IncrementalEqualsFullRecomputation) {
    // Eq. 8 applied metaball by metaball reaches the image of Eq. 6 computed pixel by pixel.
    CloudModel m = randomModel(97, 61, 500, 7);
    std::vector<float> bg(size_t(97) * 61, 0.2f);
    std::vector<float> incremental(bg.size());
    for (size_t i = 0; i < bg.size(); ++i) incremental[i] = m.synthesis.kappa1 * bg[i];
    for (const Metaball& b : m.metaballs) addFootprint(incremental, 97, 61, b, m.synthesis.gain);

    double maxDiff = 0;
    for (int y = 0; y < 61; ++y)
        for (int x = 0; x < 97; ++x) {
            double v = m.synthesis.kappa1 * 0.2;
            for (const Metaball& b : m.metaballs) {
                double dx = x + 0.5 - b.center[0], dy = y + 0.5 - b.center[1];
                double b2 = dx * dx + dy * dy, R = b.radius;
                if (b2 >= R * R) continue;
                double e = std::sqrt(1 - b2 / (R * R));
                v += m.synthesis.gain * b.density * R * 16.0 / 945.0 * std::pow(e, 5) * (35 + 24 * e * e);
            }
            maxDiff = std::max(maxDiff, std::abs(v - incremental[size_t(y) * 97 + x]));
        }
    EXPECT_LT(maxDiff, 2e-5);

    // The parallel full synthesis adds in the same order: identical floats.
    std::vector<float> full = synthesize(m, bg);
    EXPECT_EQ(full, incremental);
}

TEST(Synthesis, FootprintIsTheOpenDisc) {
    int count = 0;
    forEachFootprintPixel(20, 20, 10.0f, 10.0f, 3.0f, [&](size_t, int x, int y, float b2) {
        EXPECT_LT(b2, 9.0f);
        EXPECT_NEAR(b2, (x + 0.5f - 10) * (x + 0.5f - 10) + (y + 0.5f - 10) * (y + 0.5f - 10), 1e-5);
        ++count;
    });
    // Pixel centres at half-integers around (10, 10) with distance < 3: count by brute force.
    int brute = 0;
    for (int y = 0; y < 20; ++y)
        for (int x = 0; x < 20; ++x) brute += (x + 0.5 - 10) * (x + 0.5 - 10) + (y + 0.5 - 10) * (y + 0.5 - 10) < 9;
    EXPECT_EQ(count, brute);
    // Clipped at the image border.
    int clipped = 0;
    forEachFootprintPixel(20, 20, 0.5f, 0.5f, 3.0f, [&](size_t, int x, int y, float) {
        EXPECT_GE(x, 0);
        EXPECT_GE(y, 0);
        ++clipped;
    });
    EXPECT_GT(clipped, 0);
    EXPECT_LT(clipped, count);
}

TEST(Synthesis, ErrorCountsOnlyValidPixels) {
    Image t = makeImage(4, 1, 0.5f);
    t.valid[3] = 0;
    std::vector<float> s{0.5f, 0.7f, 0.5f, 100.0f};
    ErrorStats e = measureError(t, s);
    EXPECT_EQ(e.pixels, 3u);
    EXPECT_NEAR(e.mse, 0.04 / 3, 1e-8);
    EXPECT_NEAR(e.psnrDb, 10 * std::log10(3 / 0.04), 1e-4);
}

}  // namespace
}  // namespace nephele
