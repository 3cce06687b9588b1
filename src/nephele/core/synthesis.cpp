#include "nephele/core/synthesis.h"

#include "nephele/util/check.h"

#include <filesystem>
#include <limits>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

void addFootprint(std::span<float> image, int width, int height, const Metaball& ball, float scale, int rowBegin,
                  int rowEnd) {
    const float q = scale * ball.density;
    if (rowEnd < 0) rowEnd = height;
    forEachFootprintPixel(width, rowBegin, rowEnd, ball.center[0], ball.center[1], ball.radius,
                          [&](size_t i, int, int, float b2) { image[i] += q * chordIntegral(b2, ball.radius); });
}

std::vector<float> synthesize(const CloudModel& model, std::span<const float> background) {
    const int w = model.width, h = model.height;
    NEPHELE_CHECK(background.size() == size_t(w) * size_t(h));  // loadBackground gives the model's size
    std::vector<float> out(background.size());
    for (size_t i = 0; i < out.size(); ++i) out[i] = model.synthesis.kappa1 * background[i];

    // Bucket metaballs by the band of rows their footprint touches, then let each band add its
    // metaballs in model order: the same sums, in the same order, as a serial loop.
    // A map that wraps adds each footprint that crosses an edge on the other side too.
    const std::vector<Metaball> balls = wrappedMetaballs(model);
    constexpr int kBand = 32;
    const int bands = (h + kBand - 1) / kBand;
    std::vector<std::vector<uint32_t>> byBand(static_cast<size_t>(bands));
    for (size_t k = 0; k < balls.size(); ++k) {
        const Metaball& m = balls[k];
        int y0 = std::max(0, int(std::floor(m.center[1] - m.radius - 0.5f)) / kBand);
        int y1 = std::min(bands - 1, int(std::max(0.0f, std::ceil(m.center[1] + m.radius))) / kBand);
        for (int b = y0; b <= y1; ++b) byBand[size_t(b)].push_back(uint32_t(k));
    }
    tbb::parallel_for(0, bands, [&](int band) {
        int rowStart = band * kBand, rowEnd = std::min(h, rowStart + kBand);
        for (uint32_t k : byBand[size_t(band)])
            addFootprint(out, w, h, balls[k], model.synthesis.gain, rowStart, rowEnd);
    });
    return out;
}

std::vector<float> synthesizeWithDetail(const CloudModel& model, std::span<const float> background) {
    std::vector<float> out = synthesize(model, background);
    if (model.detail.empty()) return out;
    NEPHELE_CHECK(model.detail.factor.size() == out.size());
    for (size_t i = 0; i < out.size(); ++i) {
        const float base = model.synthesis.kappa1 * background[i];
        out[i] = base + model.detail.factor[i] * (out[i] - base);
    }
    return out;
}

double psnrFromMse(double mse) {
    return mse > 0 ? 10.0 * std::log10(1.0 / mse) : std::numeric_limits<double>::infinity();
}

ErrorStats measureError(const Image& target, std::span<const float> synthesized) {
    NEPHELE_CHECK(synthesized.size() == target.size());
    ErrorStats s;
    double sum = 0;
    for (size_t i = 0; i < target.size(); ++i) {
        if (!target.valid[i]) continue;
        double d = double(target.pixels[i]) - double(synthesized[i]);
        sum += d * d;
        ++s.pixels;
    }
    s.mse = s.pixels ? sum / double(s.pixels) : 0.0;
    s.psnrDb = psnrFromMse(s.mse);
    return s;
}

}  // namespace nephele
