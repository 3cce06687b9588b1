// paper_fit.h: the greedy fit of Dobashi et al. 1999, Sect. 2 steps 1-6 and Sect. 3.1-3.3, with
// the search of Sect. 3.3 as the paper walks it (--method paper) or as an exhaustive grid
// (--method grid).
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/metaball.h"
#include "nephele/fit/fit_options.h"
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
// the cloud pixel of largest residual, searching radius and density as Sect. 3.3 does: with
// options.method == paper by walkSect33 from q0 = (I_true - kappa1 Ib) / (g F(0, delta)), with
// grid by gridSearch from q0 = r / (g F(0, delta)).
// topCapPx: the tropopause of each row, pixels (cappedCentreHeight); empty: the paper's unbounded stacking.
GreedyOutcome fitPaper(const Image& target, std::span<const float> base, std::span<const uint8_t> cloud, float gain,
                       const FitOptions& options, std::span<const float> topCapPx = {});

// One metaball's radius and density. The radii are delta + k d for k < s1.size(); s1[k] and
// s2[k] are S1 = sum F r and S2 = sum F^2 over the footprint of radius k, so the change of Eq. 2
// for (R_k, q) is g^2 q^2 S2_k - 2 g q S1_k.
struct RadiusDensity {
    size_t radiusIndex = 0;
    double density = 0;     // 0: the metaball is deleted
    double deltaError = 0;  // the change of Eq. 2 that (R, q) gives; < 0 unless deleted
    int densitySteps = 0;   // densities tried after q0
};

// The walk of Sect. 3.3 and Fig. 3. For the density q0 the radius grows from delta by d while
// the error decreases (Fig. 3b); then the density falls by w and the radius walks again from
// delta (Fig. 3c), and so on while the error at the walked radius decreases; the last density
// that decreased it is kept (Fig. 3d). Density 0 is no metaball and changes nothing, so a walk
// whose error still decreases when the density would reach 0, or that ends without lowering the
// error, deletes the metaball ("a metaball is deleted if the density becomes zero during the
// search"). At most ceil(q0 / w) densities, each at most s1.size() radii.
RadiusDensity walkSect33(std::span<const double> s1, std::span<const double> s2, double gain, double q0, double w);

// Every pair (q0 - n w > 0, delta + k d) of the same lattice; the one of least error is kept,
// none (deleted) when no pair lowers the error.
RadiusDensity gridSearch(std::span<const double> s1, std::span<const double> s2, double gain, double q0, double w);

}  // namespace nephele
