// max_tracker.h: the largest value among candidate pixels of an image under local updates
// (the "pixel of maximum intensity in the image of difference" of Sect. 2, step 6).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace nephele {

// Square tiles each remember their best pixel; a tournament tree over the tiles gives the
// overall best in O(1) and takes a changed tile in O(log tiles). Ties go to the lower index,
// so the result never depends on the order of updates.
class MaxTracker {
public:
    // values and candidate (1 = may be chosen) must outlive the tracker; it reads them on update.
    MaxTracker(int width, int height, std::span<const float> values, std::span<const uint8_t> candidate, int tile = 16);

    struct Best {
        bool found = false;
        size_t index = 0;
        float value = 0;
    };
    // The largest value over all candidates (found = false when there is none).
    Best best() const;

    // Rescans the tiles that intersect the pixel rectangle [x0, x1] x [y0, y1] (inclusive).
    void update(int x0, int y0, int x1, int y1);

private:
    void rescanTile(int tx, int ty);
    bool better(int32_t a, int32_t b) const;  // tile a's best beats tile b's best

    int width_, height_, tile_, tilesX_, tilesY_;
    std::span<const float> values_;
    std::span<const uint8_t> candidate_;
    std::vector<int64_t> tileBest_;  // pixel index of each tile's best, -1 if none
    std::vector<int32_t> tree_;      // tournament tree of tile indices, leaves from leafBase_
    size_t leafBase_ = 1;
};

}  // namespace nephele
