#include "nephele/core/curve.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace nephele {

namespace {

Vec2 scale(Vec2 a, float s) { return {a[0] * s, a[1] * s}; }

}  // namespace

Vec2 Bezier::at(float t) const {
    float u = 1 - t;
    float b0 = u * u * u, b1 = 3 * u * u * t, b2 = 3 * u * t * t, b3 = t * t * t;
    return {b0 * p[0][0] + b1 * p[1][0] + b2 * p[2][0] + b3 * p[3][0],
            b0 * p[0][1] + b1 * p[1][1] + b2 * p[2][1] + b3 * p[3][1]};
}

Vec2 Bezier::tangent(float t) const {
    float u = 1 - t;
    float d0 = 3 * u * u, d1 = 6 * u * t, d2 = 3 * t * t;
    return {d0 * (p[1][0] - p[0][0]) + d1 * (p[2][0] - p[1][0]) + d2 * (p[3][0] - p[2][0]),
            d0 * (p[1][1] - p[0][1]) + d1 * (p[2][1] - p[1][1]) + d2 * (p[3][1] - p[2][1])};
}

float Bezier::length() const {
    constexpr int kIntervals = 64;  // even, for Simpson's rule
    auto speed = [&](int i) {
        Vec2 d = tangent(float(i) / kIntervals);
        return std::hypot(double(d[0]), double(d[1]));
    };
    double sum = speed(0) + speed(kIntervals);
    for (int i = 1; i < kIntervals; ++i) sum += (i % 2 ? 4.0 : 2.0) * speed(i);
    return float(sum / (3.0 * kIntervals));
}

FlowCurve::FlowCurve(const Bezier& segment) : FlowCurve(std::vector<Bezier>{segment}) {}

FlowCurve::FlowCurve(std::vector<Bezier> segments) : segments_(std::move(segments)) {
    double total = 0;
    for (const Bezier& b : segments_) {
        lengths_.push_back(b.length());
        total += lengths_.back();
    }
    length_ = float(total);
}

Vec2 FlowCurve::velocity(size_t k, float t) const {
    if (!(lengths_[k] > 0)) return {0, 0};
    return scale(segments_[k].tangent(t), length_ / lengths_[k]);
}

ClosestPoint closestPoint(const FlowCurve& curve, Vec2 q) {
    ClosestPoint best;
    best.distance = std::numeric_limits<float>::infinity();
    size_t bestK = 0;
    for (size_t k = 0; k < curve.segments().size(); ++k) {
        ClosestPoint cp = closestPoint(curve.segments()[k], q);
        if (cp.distance < best.distance) best = cp, bestK = k;  // the first segment on a tie (a joint)
    }
    if (!curve.segments().empty()) best.tangent = curve.velocity(bestK, best.t);
    return best;
}

ClosestPoint closestPoint(const Bezier& c, Vec2 q) {
    auto dist2 = [&](float t) {
        Vec2 b = c.at(t);
        return (b[0] - q[0]) * (b[0] - q[0]) + (b[1] - q[1]) * (b[1] - q[1]);
    };
    // Coarse sampling, then Newton steps on f(t) = |B(t) - q|^2 from the best sample.
    constexpr int kSamples = 32;
    float best = 0, bestD = dist2(0);
    for (int i = 1; i <= kSamples; ++i) {
        float t = float(i) / kSamples, d = dist2(t);
        if (d < bestD) bestD = d, best = t;
    }
    float t = best;
    for (int it = 0; it < 8; ++it) {
        Vec2 b = c.at(t), d1 = c.tangent(t);
        float u = 1 - t;
        Vec2 d2{6 * u * (c.p[2][0] - 2 * c.p[1][0] + c.p[0][0]) + 6 * t * (c.p[3][0] - 2 * c.p[2][0] + c.p[1][0]),
                6 * u * (c.p[2][1] - 2 * c.p[1][1] + c.p[0][1]) + 6 * t * (c.p[3][1] - 2 * c.p[2][1] + c.p[1][1])};
        float g = (b[0] - q[0]) * d1[0] + (b[1] - q[1]) * d1[1];
        float h = d1[0] * d1[0] + d1[1] * d1[1] + (b[0] - q[0]) * d2[0] + (b[1] - q[1]) * d2[1];
        if (h <= 0) break;
        float next = std::clamp(t - g / h, 0.0f, 1.0f);
        if (dist2(next) > dist2(t)) break;
        t = next;
    }
    ClosestPoint out;
    out.t = t;
    out.point = c.at(t);
    out.distance = std::sqrt(dist2(t));
    out.tangent = c.tangent(t);
    return out;
}

}  // namespace nephele
