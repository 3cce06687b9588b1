#include "nephele/animate/flow.h"

#include "nephele/util/bilinear.h"

#include <algorithm>
#include <cmath>

namespace nephele {

Vec2 curveFlow(const std::vector<FlowCurve>& curves, float D, Vec2 q) {
    double sumA = 0, vx = 0, vy = 0;
    for (const FlowCurve& c : curves) {
        ClosestPoint cp = closestPoint(c, q);
        if (cp.distance > D) continue;
        double a = 1.0 - double(cp.distance / D) * double(cp.distance / D);  // Eq. 9
        sumA += a;
        vx += a * cp.tangent[0];
        vy += a * cp.tangent[1];
    }
    if (sumA <= 0) return {0, 0};
    return {float(vx / sumA), float(vy / sumA)};  // Eq. 10: w_k = a_k / sum a_j
}

Vec2 Flow::at(Vec2 q) const {
    if (!isDense()) return curveFlow(curves, influence, q);
    // Bilinear on pixel centres, clamped at the borders (in x, wrapped on a map that wraps).
    const BilinearTaps t = bilinearTaps(width, height, q[0] - 0.5f, q[1] - 0.5f, wraps);
    auto v = [&](int x, int y) { return dense[size_t(y) * size_t(width) + size_t(x)]; };
    Vec2 out;
    for (int c = 0; c < 2; ++c)
        out[c] = bilinear(t, v(t.x0, t.y0)[c], v(t.x1, t.y0)[c], v(t.x0, t.y1)[c], v(t.x1, t.y1)[c]);
    return out;
}

float wrapX(float x, int width) {
    if (width <= 0) return x;
    const float w = float(width);
    float r = std::fmod(x, w);
    if (r < 0) r += w;
    return r < w ? r : 0.0f;  // fmod of a tiny negative x can round up to w
}

float wrapDx(float d, int width) {
    if (width <= 0) return d;
    const float w = float(width);
    d = std::fmod(d, w);
    return d > 0.5f * w ? d - w : d < -0.5f * w ? d + w : d;
}

Vec2 advect(const Flow& flow, Vec2 q, float fraction, int steps) {
    int n = std::max(1, int(std::ceil(std::abs(fraction) * float(steps))));
    float h = fraction / float(n);
    for (int i = 0; i < n; ++i) {
        Vec2 k1 = flow.at(q);
        Vec2 mid{q[0] + 0.5f * h * k1[0], q[1] + 0.5f * h * k1[1]};
        Vec2 k2 = flow.at(mid);
        q = {q[0] + h * k2[0], q[1] + h * k2[1]};
    }
    return q;
}

}  // namespace nephele
