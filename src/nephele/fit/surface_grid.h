// surface_grid.h: where a new metaball's centre goes in height (Sect. 3.2, Fig. 2): the nearest
// intersection of the pixel's vertical viewing ray with the metaballs already placed.
#pragma once

#include "nephele/core/metaball.h"

#include <cstdint>
#include <span>
#include <vector>

namespace nephele {

// Height under image point (x, y) of the nearest (highest) intersection of the vertical ray
// with balls, each a spheroid of vertical semi-axis verticalScale * R; baseHeight if none.
float nearestSurfaceHeight(std::span<const Metaball> balls, float x, float y, float baseHeight, float verticalScale);

// The same query in O(1) per metaball nearby: metaballs bucketed by the cell of their centre,
// cells at least maxRadius wide, so covering metaballs lie in the 3 x 3 neighbouring cells.
// Sect. 3.2 bounded (beyond the paper): the centre height z lowered so that the top,
// z + verticalScale R, is at most the cap of the row under the centre (capPxByRow, pixels, one a
// row; empty: no cap), and never below the ground.
float cappedCentreHeight(float z, float x, float y, float radius, float verticalScale,
                         std::span<const float> capPxByRow);

class SurfaceGrid {
public:
    SurfaceGrid(int width, int height, float maxRadius);
    void insert(const Metaball& ball, uint32_t index);
    float surfaceHeight(std::span<const Metaball> balls, float x, float y, float baseHeight, float verticalScale) const;

private:
    float cell_;
    int nx_, ny_;
    std::vector<std::vector<uint32_t>> cells_;
};

}  // namespace nephele
