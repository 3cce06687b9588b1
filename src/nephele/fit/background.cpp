#include "nephele/fit/background.h"

#include "nephele/fit/classify.h"
#include "nephele/io/png.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

Image compositeBackground(const std::vector<Image>& images, const std::vector<std::string>& names,
                          const BackgroundOptions& options) {
    if (images.empty()) throw Error("no image given to build a background from");
    if (!(options.percentile >= 0 && options.percentile <= 100))
        throw Error(fmt::format("percentile must be in [0, 100], got {}", options.percentile));
    const Image& first = images.front();
    for (size_t k = 1; k < images.size(); ++k)
        if (images[k].width != first.width || images[k].height != first.height)
            throw fileError(
                names[k], fmt::format("is {}x{} pixels but {} is {}x{}: a background needs one region", images[k].width,
                                      images[k].height, names[0], first.width, first.height));
    Image out = makeImage(first.width, first.height, 0.0f);
    out.geo = first.geo;
    out.conversion = first.conversion;
    tbb::parallel_for(0, first.height, [&](int y) {
        std::vector<float> values;
        for (int x = 0; x < first.width; ++x) {
            size_t i = size_t(y) * size_t(first.width) + size_t(x);
            values.clear();
            for (const Image& img : images)
                if (img.valid[i]) values.push_back(img.pixels[i]);
            if (values.empty()) {
                out.valid[i] = 0;
                continue;
            }
            size_t rank = size_t(std::floor(options.percentile / 100.0 * double(values.size() - 1)));
            std::nth_element(values.begin(), values.begin() + ptrdiff_t(rank), values.end());
            out.pixels[i] = values[rank];
        }
    });
    return out;
}

Image localBackground(const Image& image, const LocalBackgroundOptions& options) {
    const int W = image.width, H = image.height;
    const ClearSky clear = estimateClearSky(image);
    const int B = options.blockPixels > 0 ? options.blockPixels : std::max(16, std::min(W, H) / 16);
    const int bx = (W + B - 1) / B, by = (H + B - 1) / B;
    // The clear-sky peak (estimateClearSky) of the window of 2B around each block's centre: each
    // window finds its own surface. A peak above `guard` is cloud that covers the window.
    const float guard = clear.threshold + options.guardWidths * (clear.threshold - clear.mode);
    std::vector<float> block(size_t(bx) * size_t(by), -1.0f);  // -1: unknown
    tbb::parallel_for(0, by, [&](int j) {
        for (int i = 0; i < bx; ++i) {
            const int x0 = std::max(0, i * B - B / 2), x1 = std::min(W, (i + 1) * B + B / 2);
            const int y0 = std::max(0, j * B - B / 2), y1 = std::min(H, (j + 1) * B + B / 2);
            Image window = makeImage(x1 - x0, y1 - y0, 0.0f);
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    const size_t k = size_t(y) * size_t(W) + size_t(x),
                                 w = size_t(y - y0) * size_t(window.width) + size_t(x - x0);
                    window.pixels[w] = image.pixels[k];
                    window.valid[w] = image.valid[k];
                }
            if (double(window.validCount()) < options.minValidShare * double(window.size())) continue;
            const float mode = estimateClearSky(window).mode;
            if (mode <= guard) block[size_t(j) * size_t(bx) + size_t(i)] = mode;
        }
    });
    // Blocks without enough clear sky (under wide cloud): the mean of their known neighbours,
    // growing inward ring by ring; the clear-sky mode if none is known.
    bool any = std::any_of(block.begin(), block.end(), [](float v) { return v >= 0; });
    if (!any) std::fill(block.begin(), block.end(), clear.mode);
    for (bool missing = true; missing && any;) {
        missing = false;
        std::vector<float> next = block;
        for (int j = 0; j < by; ++j)
            for (int i = 0; i < bx; ++i) {
                if (block[size_t(j) * size_t(bx) + size_t(i)] >= 0) continue;
                double sum = 0;
                int n = 0;
                for (int dj = -1; dj <= 1; ++dj)
                    for (int di = -1; di <= 1; ++di) {
                        const int a = i + di, b = j + dj;
                        if (a < 0 || b < 0 || a >= bx || b >= by) continue;
                        const float v = block[size_t(b) * size_t(bx) + size_t(a)];
                        if (v >= 0) sum += v, ++n;
                    }
                if (n > 0) next[size_t(j) * size_t(bx) + size_t(i)] = float(sum / n);
                else missing = true;
            }
        block = std::move(next);
    }
    // Bilinear between the block centres, quantised as the model's 16-bit background PNG holds it.
    Image out = makeImage(W, H, 0.0f);
    out.geo = image.geo;
    out.conversion = image.conversion;
    tbb::parallel_for(0, H, [&](int y) {
        const float fy = std::clamp((float(y) + 0.5f) / float(B) - 0.5f, 0.0f, float(by - 1));
        const int j0 = std::min(int(fy), by - 1), j1 = std::min(j0 + 1, by - 1);
        const float ty = fy - float(j0);
        for (int x = 0; x < W; ++x) {
            const float fx = std::clamp((float(x) + 0.5f) / float(B) - 0.5f, 0.0f, float(bx - 1));
            const int i0 = std::min(int(fx), bx - 1), i1 = std::min(i0 + 1, bx - 1);
            const float tx = fx - float(i0);
            auto at = [&](int i, int j) { return block[size_t(j) * size_t(bx) + size_t(i)]; };
            const float v =
                (1 - ty) * ((1 - tx) * at(i0, j0) + tx * at(i1, j0)) + ty * ((1 - tx) * at(i0, j1) + tx * at(i1, j1));
            out.pixels[size_t(y) * size_t(W) + size_t(x)] = quantize16(v);
        }
    });
    return out;
}

}  // namespace nephele
