// detail.h: the detail field of model version 2 (beyond the paper): what the metaball budget
// cannot hold, carried into the volume as a per-column factor on the metaball density, so that
// Eq. 6 of the whole model reproduces the image at full resolution (docs/fitting.md, "Detail").
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/fit/fit_options.h"

#include <span>

namespace nephele {

// Metaball cover below this (in intensity units, gain sum q F) leaves D at 1: there is nothing
// to modulate, and a factor there would only amplify the tail of a footprint.
inline constexpr float kDetailMinCover = 1.0f / 4096.0f;

struct DetailStats {
    size_t covered = 0;    // valid pixels with metaball cover (D fitted)
    size_t clamped = 0;    // of those, pixels whose D hit 0 or kDetailMaxFactor
    size_t uncovered = 0;  // valid pixels brighter than kappa1 Ib by more than 1/255 with no cover
};

// The field for target (its valid mask), base = kappa1 Ib per pixel and synthesized = Eq. 6 of
// the metaballs alone (base included), all of target's size. Quantised as the file stores it.
DetailField fitDetail(const Image& target, std::span<const float> base, std::span<const float> synthesized,
                      DetailStats* stats = nullptr);

}  // namespace nephele
