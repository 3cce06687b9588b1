#include "nephele/fit/classify.h"

#include <algorithm>
#include <array>
#include <cmath>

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
