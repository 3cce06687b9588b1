// refined_fit.h: nephele's own fit (`--method refined`), which beats the paper's search on
// quality and speed: exact densities, radii chosen by the true decrease of Eq. 2, a joint
// non-negative refit of all densities, Gauss-Newton refinement of centres and radii, and reuse
// of the budget freed by metaballs whose density reaches zero. See docs/fitting.md.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/metaball.h"
#include "nephele/fit/fit_options.h"
#include "nephele/fit/paper_fit.h"

#include <cstdint>
#include <span>
#include <vector>

namespace nephele {

// Which stages run; all on for `refined`. Greedy + refit alone is the matching-pursuit
// baseline (`--method mp`).
struct RefinedStages {
    bool refine = true;  // Gauss-Newton sweeps over (centre, radius, density) of each metaball
    bool refill = true;  // drop metaballs at density 0 and add new ones in their place
    int rounds = 4;      // refit / refine / refill rounds after the first greedy pass
};

GreedyOutcome fitRefined(const Image& target, std::span<const float> base, std::span<const uint8_t> cloud, float gain,
                         const FitOptions& options, const RefinedStages& stages,
                         std::span<const float> topCapPx = {});  // as fitPaper's

// The density that minimises sum (r - gain q F)^2 over q >= 0 given S1 = sum F r and
// S2 = sum F^2: q = max(0, S1 / (gain S2)).
double optimalDensity(double s1, double s2, double gain);

// Joint non-negative least squares of the densities (Eq. 2 with centres and radii fixed), by
// cyclic coordinate descent: never raises the error, keeps every density >= 0.
std::vector<Metaball> refitDensities(const Image& target, std::span<const float> base, float gain,
                                     std::vector<Metaball> balls, int sweeps);

}  // namespace nephele
