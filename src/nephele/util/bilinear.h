// bilinear.h: bilinear interpolation on grids of pixel-centred samples, the one rule behind the
// ground samplers of both renderers and the dense flow field.
#pragma once

#include <algorithm>
#include <cmath>

namespace nephele {

// The four samples around (fx, fy) and the weights between them. fx, fy are in sample units
// with sample i's centre at i. y is clamped to [0, h - 1]; so is x, or, with wrapX (a
// whole-Earth map), it wraps with period w.
struct BilinearTaps {
    int x0 = 0, x1 = 0, y0 = 0, y1 = 0;
    float tx = 0, ty = 0;
};

inline BilinearTaps bilinearTaps(int w, int h, float fx, float fy, bool wrapX) {
    BilinearTaps t;
    fy = std::clamp(fy, 0.0f, float(h - 1));
    t.y0 = std::min(int(fy), std::max(0, h - 2));
    t.y1 = std::min(t.y0 + 1, h - 1);
    t.ty = fy - float(t.y0);
    if (wrapX) {
        fx -= std::floor(fx / float(w)) * float(w);
        t.x0 = std::min(int(fx), w - 1);
        t.x1 = (t.x0 + 1) % w;
    } else {
        fx = std::clamp(fx, 0.0f, float(w - 1));
        t.x0 = std::min(int(fx), std::max(0, w - 2));
        t.x1 = std::min(t.x0 + 1, w - 1);
    }
    t.tx = fx - float(t.x0);
    return t;
}

// The interpolated value from the samples at (x0, y0), (x1, y0), (x0, y1), (x1, y1).
inline float bilinear(const BilinearTaps& t, float v00, float v10, float v01, float v11) {
    const float top = v00 + t.tx * (v10 - v00), bottom = v01 + t.tx * (v11 - v01);
    return top + t.ty * (bottom - top);
}

}  // namespace nephele
