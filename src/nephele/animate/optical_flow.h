// optical_flow.h: the flow between two images computed from the images themselves (beyond the
// paper, which had the user draw curves): OpenCV's DIS optical flow.
#pragma once

#include "nephele/animate/flow.h"
#include "nephele/core/image.h"

namespace nephele {

// Dense optical flow from a to b (OpenCV's DIS, medium preset) on their intensities; masked
// pixels take their neighbours' flow. With wraps (whole-Earth maps) the images are widened by
// columns of their other edge first, so clouds crossing the date line are followed across it.
// Throws Error if the sizes differ.
Flow opticalFlow(const Image& a, const Image& b, bool wraps = false);

}  // namespace nephele
