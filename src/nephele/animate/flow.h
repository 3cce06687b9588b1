// flow.h: the atmosphere's flow between two images (Sect. 4.2): user-drawn cubic Bezier curves
// (Eq. 9-10), as JSON or as SVG paths drawn over the image, or a dense optical flow computed
// from the two images (beyond the paper). Velocities are in source pixels per interval.
#pragma once

#include "nephele/core/image.h"

#include <array>
#include <iosfwd>
#include <string>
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

// Eq. 9-10: v = sum_k w_k v_k over the curves within D of q (one term a curve, however many
// segments it has), with a_k = 1 - (d_k/D)^2 and w_k = a_k / sum_j a_j; zero where no curve is
// within D.
Vec2 curveFlow(const std::vector<FlowCurve>& curves, float influence, Vec2 q);

// Reads curves from JSON: {"format": "nephele.flow", "version": 1, "curves": [[[x, y] x (3n+1)], ...]}
// (each curve n >= 1 cubic segments sharing end points). Throws Error naming the file.
std::vector<FlowCurve> readFlowJson(const std::string& path);
std::vector<FlowCurve> readFlowJson(std::istream& in, const std::string& name);

// Reads every <path> of an SVG drawn over an image of imageWidth x imageHeight pixels: the
// viewBox (or width/height) maps to the image's pixels; translate/matrix transforms of the path
// and its groups apply. Path commands M, L, H, V, C, S, Z and their relative forms; lines become
// cubic segments. Each path is one curve; a path that lifts the pen (a later M away from where
// it is) gives one curve for each connected piece. Throws Error naming the file.
std::vector<FlowCurve> readFlowSvg(const std::string& path, int imageWidth, int imageHeight);
std::vector<FlowCurve> readFlowSvgText(const std::string& text, const std::string& name, int imageWidth, int imageHeight);
// The segments of one SVG path's d attribute, in its own coordinates. Throws Error (no file).
std::vector<Bezier> parseSvgPath(const std::string& d);

// A velocity field: curves (Eq. 9-10) or a dense grid (optical flow), in pixels per interval.
struct Flow {
    std::vector<FlowCurve> curves;
    float influence = 50;  // D of Eq. 9, pixels
    int width = 0, height = 0;   // dense grid size (0: curves)
    std::vector<Vec2> dense;     // velocity at pixel centres
    bool wraps = false;          // a whole-Earth map: x wraps at the left and right edges

    bool isDense() const { return width > 0; }
    Vec2 at(Vec2 q) const;
};

// Dense optical flow from a to b (OpenCV's DIS, medium preset) on their intensities; masked
// pixels take their neighbours' flow. With wraps (whole-Earth maps) the images are widened by
// columns of their other edge first, so clouds crossing the date line are followed across it.
// Throws Error if the sizes differ.
Flow opticalFlow(const Image& a, const Image& b, bool wraps = false);

// x moved into [0, width) when the map wraps (width > 0); x itself otherwise.
float wrapX(float x, int width);
// A difference in x the short way round, in [-width / 2, width / 2], when the map wraps
// (width > 0); d itself otherwise.
float wrapDx(float d, int width);

// Moves q through the flow for `fraction` of an interval (negative: backwards in time) with
// midpoint (RK2) steps, `steps` per whole interval.
Vec2 advect(const Flow& flow, Vec2 q, float fraction, int steps = 8);

}  // namespace nephele
