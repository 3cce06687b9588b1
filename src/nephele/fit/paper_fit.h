// paper_fit.h: the greedy fit of Dobashi et al. 1999, Sect. 2 steps 1-6 and Sect. 3.1-3.3.
#pragma once

#include "nephele/core/image.h"
#include "nephele/fit/fit_options.h"
#include "nephele/core/metaball.h"
#include "nephele/fit/surface_grid.h"

#include <cstdint>
#include <span>
#include <vector>

namespace nephele {

struct GreedyOutcome {
    std::vector<Metaball> metaballs;
    int deleted = 0;
};

// base = kappa1 * Ib per pixel; cloud = 1 where a metaball may be centred. Adds metaballs at
// the cloud pixel of largest residual, searching radius and density as Sect. 3.3 does.
GreedyOutcome fitPaper(const Image& target, std::span<const float> base, std::span<const uint8_t> cloud,
                       float gain, const FitOptions& options);

}  // namespace nephele
