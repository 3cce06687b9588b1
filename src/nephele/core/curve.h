// curve.h: cubic Bezier segments and the flow curves made of them (Sect. 4.2, Eq. 9-10), in
// source-image pixels: points, tangents, arc lengths, and the closest point to a pixel.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

namespace nephele {

using Vec2 = std::array<float, 2>;

// One cubic Bezier segment in source-image pixels, t in [0, 1].
struct Bezier {
    std::array<Vec2, 4> p;
    Vec2 at(float t) const;
    Vec2 tangent(float t) const;  // B'(t)
    float length() const;         // arc length (Simpson's rule on |B'(t)|, 64 intervals)
};

struct ClosestPoint {
    float t = 0;
    float distance = 0;
    Vec2 point{0, 0};
    Vec2 tangent{0, 0};
};
// The point of the segment closest to q (sampling, then Newton steps on |B(t) - q|^2); its
// tangent is B'(t).
ClosestPoint closestPoint(const Bezier& segment, Vec2 q);

// One flow curve of Eq. 9-10: n >= 1 cubic segments end to end, traced once per interval as a
// whole. Segment k takes the share len_k / L of the interval (L the curve's length), so its
// velocity is B_k'(t) L / len_k pixels per interval: a straight curve of length L moves a
// metaball by L per interval however it is split into segments.
struct FlowCurve {
    FlowCurve() = default;
    FlowCurve(const Bezier& segment);  // a curve of one segment
    explicit FlowCurve(std::vector<Bezier> segments);
    const std::vector<Bezier>& segments() const { return segments_; }
    float length() const { return length_; }
    // The velocity at parameter t of segment k: B_k'(t) L / len_k (0 on a segment of length 0).
    Vec2 velocity(size_t segment, float t) const;

private:
    std::vector<Bezier> segments_;
    std::vector<float> lengths_;
    float length_ = 0;
};

// The point of the whole curve closest to q; its tangent is the curve's velocity there.
ClosestPoint closestPoint(const FlowCurve& curve, Vec2 q);

}  // namespace nephele
