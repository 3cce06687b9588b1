#include "nephele/fit/classify.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace nephele {

float estimateThreshold(const Image& image) {
    constexpr int kBins = 256;
    std::array<double, kBins> hist{};
    double total = 0;
    for (size_t i = 0; i < image.size(); ++i) {
        if (!image.valid[i]) continue;
        int bin = std::clamp(int(image.pixels[i] * kBins), 0, kBins - 1);
        hist[size_t(bin)] += 1;
        total += 1;
    }
    if (total == 0) return 0.5f;
    double sumAll = 0;
    for (int b = 0; b < kBins; ++b) sumAll += b * hist[size_t(b)];
    double weightLow = 0, sumLow = 0, bestVar = -1;
    int best = kBins / 2, bestLast = best;
    for (int b = 0; b < kBins - 1; ++b) {
        weightLow += hist[size_t(b)];
        sumLow += b * hist[size_t(b)];
        double weightHigh = total - weightLow;
        if (weightLow == 0 || weightHigh == 0) continue;
        double meanLow = sumLow / weightLow, meanHigh = (sumAll - sumLow) / weightHigh;
        double between = weightLow * weightHigh * (meanLow - meanHigh) * (meanLow - meanHigh);
        if (between > bestVar * (1 + 1e-12)) {
            bestVar = between;
            best = bestLast = b;
        } else if (between >= bestVar * (1 - 1e-12)) {
            bestLast = b;  // an empty gap between the classes: the same variance across it
        }
    }
    // The split lies at the upper edge of a best bin; across a gap, take its middle.
    return float((best + bestLast) / 2 + 1) / kBins;
}

ClearSky estimateClearSky(const Image& image) {
    constexpr int kBins = 256;
    std::vector<float> values;
    values.reserve(image.size());
    for (size_t i = 0; i < image.size(); ++i)
        if (image.valid[i]) values.push_back(image.pixels[i]);
    ClearSky c;
    if (values.empty()) return c;
    auto rank = [&](double p) {  // nearest rank
        size_t k = size_t(std::ceil(p / 100.0 * double(values.size())));
        auto at = values.begin() + std::ptrdiff_t(std::clamp(k, size_t(1), values.size()) - 1);
        std::nth_element(values.begin(), at, values.end());
        return *at;
    };
    c.floor = rank(1);
    const float median = rank(50);
    std::array<double, kBins> hist{};
    for (float v : values) hist[size_t(std::clamp(int(v * kBins), 0, kBins - 1))] += 1;
    const int b0 = std::clamp(int(c.floor * kBins), 0, kBins - 1), b1 = std::clamp(int(median * kBins), 0, kBins - 1);
    auto smoothed = [&](int b) {
        return hist[size_t(b)] + (b > 0 ? hist[size_t(b - 1)] : 0) + (b + 1 < kBins ? hist[size_t(b + 1)] : 0);
    };
    int best = b0;
    double bestCount = -1;
    for (int b = b0; b <= b1; ++b)
        if (smoothed(b) > bestCount) {
            bestCount = smoothed(b);
            best = b;
        }
    // The peak's half width at half maximum, on its lower side (clouds only widen the upper one).
    int half = best;
    while (half > 0 && smoothed(half - 1) >= 0.5 * bestCount) --half;
    const float width = float(std::max(1, best - half + 1)) / kBins;
    // The peak's value: the mean of the pixels in its 3 bins (exact for a flat image).
    double sum = 0, count = 0;
    for (float v : values)
        if (std::abs(std::clamp(int(v * kBins), 0, kBins - 1) - best) <= 1) {
            sum += v;
            count += 1;
        }
    c.mode = float(sum / count);
    c.floor = std::max(c.floor, c.mode - 3.0f * width);
    c.threshold = std::clamp(c.mode + 2.0f * width, c.floor + 2.0f / 255.0f, 1.0f - 1.0f / kBins);
    return c;
}

float estimateBackgroundValue(const Image& image, float threshold) {
    std::vector<float> clear;
    for (size_t i = 0; i < image.size(); ++i)
        if (image.valid[i] && image.pixels[i] <= threshold) clear.push_back(image.pixels[i]);
    if (clear.empty()) return 0.0f;
    auto mid = clear.begin() + clear.size() / 2;
    std::nth_element(clear.begin(), mid, clear.end());
    return *mid;
}

std::vector<uint8_t> classifyClouds(const Image& image, float threshold) {
    std::vector<uint8_t> cloud(image.size(), 0);
    for (size_t i = 0; i < image.size(); ++i) cloud[i] = image.valid[i] && image.pixels[i] > threshold;
    return cloud;
}

}  // namespace nephele
