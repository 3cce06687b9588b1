#include "nephele/fit/classify.h"

#include <random>

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(Classify, OtsuSplitsTwoModes) {
    Image img = makeImage(100, 100);
    std::mt19937 rng(3);
    std::normal_distribution<float> dark(0.25f, 0.03f), bright(0.8f, 0.05f);
    for (size_t i = 0; i < img.size(); ++i)
        img.pixels[i] = std::clamp(i % 3 == 0 ? bright(rng) : dark(rng), 0.0f, 1.0f);
    float t = estimateThreshold(img);
    EXPECT_GT(t, 0.38f);
    EXPECT_LT(t, 0.65f);
    std::vector<uint8_t> cloud = classifyClouds(img, t);
    size_t clouds = 0;
    for (size_t i = 0; i < img.size(); ++i) {
        clouds += cloud[i];
        EXPECT_EQ(cloud[i], i % 3 == 0 ? 1 : 0) << "pixel " << i;
    }
    EXPECT_NEAR(estimateBackgroundValue(img, t), 0.25f, 0.01f);
}

TEST(Classify, MaskedPixelsAreNeverCloud) {
    Image img = makeImage(4, 1, 0.9f);
    img.valid[2] = 0;
    std::vector<uint8_t> cloud = classifyClouds(img, 0.5f);
    EXPECT_EQ(cloud, (std::vector<uint8_t>{1, 1, 0, 1}));
}

}  // namespace
}  // namespace nephele
