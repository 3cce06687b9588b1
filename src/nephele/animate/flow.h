// flow.h: the atmosphere's flow between two images (Sect. 4.2) as a velocity field: the
// user's curves weighted by Eq. 9-10 (curves: core/curve.h; their files: io/flow_file.h), or a
// dense optical flow (optical_flow.h). Velocities are in source pixels per interval.
#pragma once

#include "nephele/core/curve.h"

#include <vector>

namespace nephele {

// Eq. 9-10: v = sum_k w_k v_k over the curves within D of q (one term a curve, however many
// segments it has), with a_k = 1 - (d_k/D)^2 and w_k = a_k / sum_j a_j; zero where no curve is
// within D.
Vec2 curveFlow(const std::vector<FlowCurve>& curves, float influence, Vec2 q);

// A velocity field: curves (Eq. 9-10) or a dense grid (optical flow), in pixels per interval.
struct Flow {
    std::vector<FlowCurve> curves;
    float influence = 50;       // D of Eq. 9, pixels
    int width = 0, height = 0;  // dense grid size (0: curves)
    std::vector<Vec2> dense;    // velocity at pixel centres
    bool wraps = false;         // a whole-Earth map: x wraps at the left and right edges

    bool isDense() const { return width > 0; }
    Vec2 at(Vec2 q) const;
};

// x moved into [0, width) when the map wraps (width > 0); x itself otherwise.
float wrapX(float x, int width);
// A difference in x the short way round, in [-width / 2, width / 2], when the map wraps
// (width > 0); d itself otherwise.
float wrapDx(float d, int width);

// Moves q through the flow for `fraction` of an interval (negative: backwards in time) with
// midpoint (RK2) steps, `steps` per whole interval.
Vec2 advect(const Flow& flow, Vec2 q, float fraction, int steps = 8);

}  // namespace nephele
