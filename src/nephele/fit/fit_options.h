// fit_options.h: what a fit is asked to do (method, threshold, budget, the search's steps)
// and the progress it reports; below fit.h and the methods (paper_fit, refined_fit) alike.
#pragma once

#include "nephele/core/metaball.h"
#include "nephele/core/model.h"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace nephele {

// paper: the walk of Sect. 3.3 as the paper does it; grid: the same greedy fit with every
// (density, radius) pair of the walk's lattice tried; refined: nephele's fit (docs/fitting.md);
// mp: matching pursuit with exact densities and a final NNLS refit, the baseline refined is
// measured against.
enum class FitMethod { paper, grid, refined, mp };
inline constexpr FitMethod kFitMethods[] = {FitMethod::refined, FitMethod::paper, FitMethod::grid, FitMethod::mp};
const char* toString(FitMethod method);
// Parses "paper", "grid", "refined" or "mp"; throws Error otherwise.
FitMethod parseFitMethod(const std::string& name);

// How a fit fills the model's detail field: none keeps the paper's pure metaballs; residual sets
// D(i, j) = (I(i, j) - kappa1 Ib) / (gain sum_k q_k F) wherever metaballs cover the pixel, in
// [0, kDetailMaxFactor] on the file's steps (1 where they do not, or the pixel is masked).
enum class DetailMode { none, residual };
const char* toString(DetailMode mode);
// Parses "none" or "residual"; throws UsageError otherwise.
DetailMode parseDetailMode(const std::string& name);

struct FitProgress {
    int metaballs = 0;
    double mse = 0;
    double seconds = 0;
};

// A coherent fit (an animation's frame k+1, `nephele fit --init`): the fit starts from these
// metaballs (frame k's, moved along the flow) instead of an empty model. It refits their densities,
// drops those that reach zero (cloud that vanished), fills the budget by the greedy pass where
// cloud appeared, and runs the method's rounds (refit, Gauss-Newton, drop and refill) as an
// independent fit does. Metaballs keep their ids; new ones get ids nextId, nextId + 1, ...
// Only the refined and mp methods start from metaballs.
struct FitStart {
    std::vector<Metaball> metaballs;
    uint32_t nextId = 1;
};

struct FitOptions {
    FitMethod method = FitMethod::refined;
    std::optional<float> threshold;        // cloud if intensity > threshold; default: estimateClearSky
    std::optional<float> backgroundValue;  // constant Ib when there is no background image; default: estimated
    double tolerance = 1e-4;               // stop when MSE < tolerance (Eq. 2)
    int maxMetaballs = 10000;              // stop at this many metaballs
    float maxRadius = 32;                  // R*, pixels
    float initialRadius = 1;               // delta, pixels (Sect. 3.3)
    float radiusStep = 1;                  // d, pixels
    std::optional<float> densityStep;      // w (paper, grid); default: each metaball's initial density / 256
    // Base plane, pixels above the ground (Sect. 3.2); default kDefaultBaseKm / pixel size.
    std::optional<float> baseHeight;
    // Vertical semi-axis / radius, recorded in the model; default: a metaball of radius R* is
    // kDefaultMaxHalfThicknessKm thick above and below its centre (at most 1).
    std::optional<float> verticalScale;
    DetailMode detail = DetailMode::residual;          // the model's detail field (version 2), or none
    DetailNoise noise;                                 // noise erosion settings recorded in the model
    std::function<void(const FitProgress&)> progress;  // called after each metaball
    // For tests of determinism: the parallel sweeps of `refined` and `mp` run the tiles of each
    // colour last to first. The model must not change (docs/reliability.md, "Determinism").
    bool reverseTileOrder = false;
    std::optional<FitStart> start;  // a coherent fit's first metaballs; none: an independent fit
};

// The most densities one metaball's search of Sect. 3.3 may try (paper, grid). Intensities are
// on [0, 1], so an initial density is at most 1 / (g F(0, delta)) and a step w gives at most
// that / w densities; --density-step is refused below minDensityStep.
inline constexpr int kMaxDensitySteps = 4096;
double minDensityStep(const FitOptions& options);
// Throws Error naming --density-step when it is not finite and positive, or smaller than
// minDensityStep (with the paper or grid method).
void checkDensityStep(const FitOptions& options);
// The checks of every fit option (the ranges `nephele fit --help` states, then checkDensityStep),
// for callers that do not parse the command line (the Python module). Throws UsageError
// naming the flag: "--threshold must be in [0, 1], got 2"; also for a start (--init) with the
// paper or grid method.
void checkFitOptions(const FitOptions& options);

}  // namespace nephele
