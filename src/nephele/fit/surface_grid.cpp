#include "nephele/fit/surface_grid.h"

#include <algorithm>
#include <cmath>

namespace nephele {

namespace {

// Height at which the vertical ray through (x, y) enters ball from above, or -inf if it misses.
float topSurface(const Metaball& ball, float x, float y, float verticalScale) {
    float dx = x - ball.center[0], dy = y - ball.center[1];
    float rest = ball.radius * ball.radius - dx * dx - dy * dy;
    if (rest <= 0) return -INFINITY;
    return ball.center[2] + verticalScale * std::sqrt(rest);
}

}  // namespace

float nearestSurfaceHeight(std::span<const Metaball> balls, float x, float y, float baseHeight, float verticalScale) {
    float top = -INFINITY;
    for (const Metaball& b : balls) top = std::max(top, topSurface(b, x, y, verticalScale));
    return std::isfinite(top) ? top : baseHeight;
}

float cappedCentreHeight(float z, float, float y, float radius, float verticalScale,
                         std::span<const float> capPxByRow) {
    if (capPxByRow.empty()) return z;
    const int row = std::clamp(int(std::floor(y)), 0, int(capPxByRow.size()) - 1);
    return std::max(0.0f, std::min(z, capPxByRow[size_t(row)] - verticalScale * radius));
}

SurfaceGrid::SurfaceGrid(int width, int height, float maxRadius)
    : cell_(std::max(1.0f, std::ceil(maxRadius))),
      nx_(int(std::ceil(float(width) / cell_)) + 1),
      ny_(int(std::ceil(float(height) / cell_)) + 1),
      cells_(size_t(nx_) * size_t(ny_)) {}

void SurfaceGrid::insert(const Metaball& ball, uint32_t index) {
    int cx = std::clamp(int(std::floor(ball.center[0] / cell_)), 0, nx_ - 1);
    int cy = std::clamp(int(std::floor(ball.center[1] / cell_)), 0, ny_ - 1);
    cells_[size_t(cy) * size_t(nx_) + size_t(cx)].push_back(index);
}

float SurfaceGrid::surfaceHeight(std::span<const Metaball> balls, float x, float y, float baseHeight,
                                 float verticalScale) const {
    int cx = int(std::floor(x / cell_)), cy = int(std::floor(y / cell_));
    float top = -INFINITY;
    for (int j = std::max(0, cy - 1); j <= std::min(ny_ - 1, cy + 1); ++j)
        for (int i = std::max(0, cx - 1); i <= std::min(nx_ - 1, cx + 1); ++i)
            for (uint32_t k : cells_[size_t(j) * size_t(nx_) + size_t(i)])
                top = std::max(top, topSurface(balls[k], x, y, verticalScale));
    return std::isfinite(top) ? top : baseHeight;
}

}  // namespace nephele
