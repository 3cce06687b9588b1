// flow_file.h: flow curves drawn by a user (Sect. 4.2), read from nephele's JSON flow file or
// from the paths of an SVG drawn over the image (tinyxml2).
#pragma once

#include "nephele/core/curve.h"

#include <iosfwd>
#include <string>
#include <vector>

namespace nephele {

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
std::vector<FlowCurve> readFlowSvgText(const std::string& text, const std::string& name, int imageWidth,
                                       int imageHeight);
// The segments of one SVG path's d attribute, in its own coordinates. Throws Error (no file).
std::vector<Bezier> parseSvgPath(const std::string& d);

// Flow curves from a .svg (paths drawn over a width x height image) or a nephele.flow JSON file.
std::vector<FlowCurve> readFlowFile(const std::string& path, int width, int height);

}  // namespace nephele
