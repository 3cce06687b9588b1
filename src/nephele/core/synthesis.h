// synthesis.h: the synthesized image of Eq. 6, its incremental update (Eq. 8) and the error
// of Eq. 2.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/metaball.h"
#include "nephele/core/model.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace nephele {

// Calls fn(rowStart, x0, x1, dy) for each row of pixels whose centres (x + 0.5, y + 0.5) lie
// within radius of (cx, cy): x0..x1 inclusive, rowStart = y * width, dy = y + 0.5 - cy. Rows are
// limited to [rowBegin, rowEnd). Pixels at the very rim may have b >= radius (F is 0 there).
template <class Fn>
inline void forEachFootprintRow(int width, int rowBegin, int rowEnd, float cx, float cy, float radius, Fn&& fn) {
    int y0 = std::max(rowBegin, int(std::ceil(cy - radius - 0.5f)));
    int y1 = std::min(rowEnd - 1, int(std::floor(cy + radius - 0.5f)));
    float r2 = radius * radius;
    for (int y = y0; y <= y1; ++y) {
        float dy = float(y) + 0.5f - cy;
        float rest = r2 - dy * dy;
        if (rest <= 0) continue;
        float half = std::sqrt(rest);
        int x0 = std::max(0, int(std::ceil(cx - half - 0.5f)));
        int x1 = std::min(width - 1, int(std::floor(cx + half - 0.5f)));
        if (x0 <= x1) fn(size_t(y) * size_t(width), x0, x1, dy);
    }
}

// Calls fn(index, x, y, b2) for each pixel whose centre (x + 0.5, y + 0.5) lies strictly within
// radius of (cx, cy) in the image plane; b2 is the squared distance. Rows in order, then x.
// The rows visited are limited to [rowBegin, rowEnd).
template <class Fn>
inline void forEachFootprintPixel(int width, int rowBegin, int rowEnd, float cx, float cy, float radius, Fn&& fn) {
    const float r2 = radius * radius;
    forEachFootprintRow(width, rowBegin, rowEnd, cx, cy, radius, [&](size_t row, int x0, int x1, float dy) {
        int y = int(row / size_t(width));
        for (int x = x0; x <= x1; ++x) {
            float dx = float(x) + 0.5f - cx;
            float b2 = dx * dx + dy * dy;
            if (b2 < r2) fn(row + size_t(x), x, y, b2);
        }
    });
}

template <class Fn>
inline void forEachFootprintPixel(int width, int height, float cx, float cy, float radius, Fn&& fn) {
    forEachFootprintPixel(width, 0, height, cx, cy, radius, std::forward<Fn>(fn));
}

// Eq. 8: adds scale * q * F(b, R) of one metaball to image (width x height), in the rows
// [rowBegin, rowEnd) (all rows by default).
void addFootprint(std::span<float> image, int width, int height, const Metaball& ball, float scale, int rowBegin = 0,
                  int rowEnd = -1);

// Eq. 6: kappa1 * Ib + gain * sum_k q_k F(b_k, R_k) at every pixel.
std::vector<float> synthesize(const CloudModel& model, std::span<const float> background);
// Eq. 6 of the whole model: with a detail field (model version 2) the metaball part of each
// pixel times its D, kappa1 Ib + D(i, j) gain sum_k q_k F; without one, synthesize().
std::vector<float> synthesizeWithDetail(const CloudModel& model, std::span<const float> background);

// Eq. 2 over the valid pixels of target, and PSNR = 10 log10(1 / MSE) for intensities in [0, 1].
struct ErrorStats {
    double mse = 0;
    double psnrDb = 0;
    size_t pixels = 0;  // M, the number of pixels counted
};
ErrorStats measureError(const Image& target, std::span<const float> synthesized);
double psnrFromMse(double mse);

}  // namespace nephele
