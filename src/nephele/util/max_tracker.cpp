#include "nephele/util/max_tracker.h"

#include <algorithm>

namespace nephele {

MaxTracker::MaxTracker(int width, int height, std::span<const float> values, std::span<const uint8_t> candidate,
                       int tile)
    : width_(width), height_(height), tile_(tile), values_(values), candidate_(candidate) {
    tilesX_ = (width + tile - 1) / tile;
    tilesY_ = (height + tile - 1) / tile;
    size_t tiles = size_t(tilesX_) * size_t(tilesY_);
    tileBest_.assign(tiles, -1);
    while (leafBase_ < tiles) leafBase_ *= 2;
    tree_.assign(2 * leafBase_, -1);
    for (int ty = 0; ty < tilesY_; ++ty)
        for (int tx = 0; tx < tilesX_; ++tx) rescanTile(tx, ty);
    for (size_t t = 0; t < tiles; ++t) tree_[leafBase_ + t] = int32_t(t);
    for (size_t n = leafBase_ - 1; n >= 1; --n)
        tree_[n] = better(tree_[2 * n + 1], tree_[2 * n]) ? tree_[2 * n + 1] : tree_[2 * n];
}

bool MaxTracker::better(int32_t a, int32_t b) const {
    if (a < 0) return false;
    if (b < 0) return true;
    int64_t pa = tileBest_[size_t(a)], pb = tileBest_[size_t(b)];
    if (pa < 0) return false;
    if (pb < 0) return true;
    float va = values_[size_t(pa)], vb = values_[size_t(pb)];
    return va > vb || (va == vb && pa < pb);
}

void MaxTracker::rescanTile(int tx, int ty) {
    int64_t best = -1;
    float bestValue = 0;
    int x0 = tx * tile_, y0 = ty * tile_;
    int x1 = std::min(width_, x0 + tile_), y1 = std::min(height_, y0 + tile_);
    for (int y = y0; y < y1; ++y) {
        size_t row = size_t(y) * size_t(width_);
        for (int x = x0; x < x1; ++x) {
            size_t i = row + size_t(x);
            if (!candidate_[i]) continue;
            if (best < 0 || values_[i] > bestValue) {
                best = int64_t(i);
                bestValue = values_[i];
            }
        }
    }
    tileBest_[size_t(ty) * size_t(tilesX_) + size_t(tx)] = best;
}

void MaxTracker::update(int x0, int y0, int x1, int y1) {
    x0 = std::max(0, x0);
    y0 = std::max(0, y0);
    x1 = std::min(width_ - 1, x1);
    y1 = std::min(height_ - 1, y1);
    if (x0 > x1 || y0 > y1) return;
    for (int ty = y0 / tile_; ty <= y1 / tile_; ++ty)
        for (int tx = x0 / tile_; tx <= x1 / tile_; ++tx) {
            rescanTile(tx, ty);
            size_t n = (leafBase_ + size_t(ty) * size_t(tilesX_) + size_t(tx)) / 2;
            for (; n >= 1; n /= 2) tree_[n] = better(tree_[2 * n + 1], tree_[2 * n]) ? tree_[2 * n + 1] : tree_[2 * n];
        }
}

MaxTracker::Best MaxTracker::best() const {
    int32_t t = tree_[1];
    if (t < 0 || tileBest_[size_t(t)] < 0) return {};
    size_t p = size_t(tileBest_[size_t(t)]);
    return {true, p, values_[p]};
}

}  // namespace nephele
