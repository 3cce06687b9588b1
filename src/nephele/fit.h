// fit.h: fitting metaballs to a satellite image (Sect. 2-3): inputs, options, the fit itself,
// and its outputs (model, report, synthesized and residual images).
#pragma once

#include "nephele/heights.h"
#include "nephele/image.h"
#include "nephele/model.h"
#include "nephele/synthesis.h"

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace nephele {

// Where metaball centres go in height: the base plane and the surfaces of Sect. 3.2, or the
// cloud tops of an infrared brightness temperature (the centre's top at the pixel's top).
enum class HeightsMode { base, ir };

// What to read for a fit.
struct FitInputSpec {
    HeightsMode heights = HeightsMode::base;
    // With ir heights: the brightness temperatures; empty: the image itself is calibrated IR,
    // fitted with the infrared rule (cold = bright). Otherwise the image is fitted as it is.
    std::string ir;
    InfraredOptions infrared;
    std::string image;                     // the satellite image (any GDAL raster name)
    std::string mask;                      // optional: non-zero pixels are ignored (--mask)
    std::string background;                // optional: a cloud-free image, resampled to fit
    std::optional<double> pixelSizeKm;     // --pixel-size; overrides the file's georeferencing
    LoadOptions load;
    MapProjection projection;              // equirectangular: a whole-Earth map (--projection)
};

inline constexpr double kDefaultPixelSizeKm = 1.0;  // when neither the file nor the user says
inline constexpr double kDefaultBaseKm = 2.0;       // default base plane: a typical cloud base
inline constexpr double kDefaultMaxHalfThicknessKm = 6.0;  // default vertical semi-axis at R*

struct FitInputs {
    Image target;                          // intensities and valid mask (alpha, NoData, --mask)
    std::optional<Image> background;       // Ib at the target's size, quantised to 16 bits
    std::string imageName, maskName, backgroundName;
    double pixelSizeKm = kDefaultPixelSizeKm;
    std::string pixelSizeSource;           // "--pixel-size", the georeferencing, or "default"
    std::optional<Image> cloudTopsKm;      // ir heights: cloud-top height per pixel
    double surfaceTemperatureC = 0;        // ir heights: the T_surface used
    MapProjection projection;              // equirectangular maps wrap across their edges
};

// Loads and checks the image, mask and background. Throws Error naming the file.
FitInputs loadFitInputs(const FitInputSpec& spec);

// paper: the walk of Sect. 3.3 as the paper does it; grid: the same greedy fit with every
// (density, radius) pair of the walk's lattice tried; refined: nephele's fit (docs/fitting.md);
// mp: matching pursuit with exact densities and a final NNLS refit, the baseline refined is
// measured against.
enum class FitMethod { paper, grid, refined, mp };
const char* toString(FitMethod method);
// Parses "paper", "grid", "refined" or "mp"; throws Error otherwise.
FitMethod parseFitMethod(const std::string& name);

struct FitProgress {
    int metaballs = 0;
    double mse = 0;
    double seconds = 0;
};

struct FitOptions {
    FitMethod method = FitMethod::refined;
    std::optional<float> threshold;        // cloud if intensity > threshold; default: Otsu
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
    std::function<void(const FitProgress&)> progress;  // called after each metaball
    // For tests of determinism: the parallel sweeps of `refined` and `mp` run the tiles of each
    // colour last to first. The model must not change (docs/reliability.md, "Determinism").
    bool reverseTileOrder = false;
};

// The most densities one metaball's search of Sect. 3.3 may try (paper, grid). Intensities are
// on [0, 1], so an initial density is at most 1 / (g F(0, delta)) and a step w gives at most
// that / w densities; --density-step is refused below minDensityStep.
inline constexpr int kMaxDensitySteps = 4096;
double minDensityStep(const FitOptions& options);
// Throws Error naming --density-step when it is not finite and positive, or smaller than
// minDensityStep (with the paper or grid method).
void checkDensityStep(const FitOptions& options);

struct FitResult {
    CloudModel model;
    std::vector<float> synthesized;        // Eq. 6 rebuilt from the final model
    ErrorStats error;                      // Eq. 2 over the valid pixels
    float threshold = 0;
    bool thresholdEstimated = false;
    std::optional<float> backgroundValue;  // set when Ib is a constant
    bool backgroundEstimated = false;
    size_t cloudPixels = 0;
    size_t validPixels = 0;
    int deletedMetaballs = 0;              // candidates whose search ended at density 0
    double seconds = 0;
};

// Fits metaballs to inputs.target with the chosen method. Never throws for an image with no
// cloud pixel: the model then has no metaballs. A map that wraps (equirectangular) is fitted
// with columns from the other edge added on both sides, so footprints cross the edges as the
// periodic field of the model does; metaballs whose centres fall outside the map are dropped.
FitResult fitMetaballs(const FitInputs& inputs, const FitOptions& options);

// The --report contents: width, height, metaballs, mse, psnr_db, seconds, method, threshold,
// background, and more.
nlohmann::json fitReport(const FitResult& result, const FitInputs& inputs);

struct FitOutputPaths {
    std::string model;     // the model file; its background image goes beside it
    std::string report;    // optional
    std::string synth;     // optional: synthesized image (Eq. 6) as PNG
    std::string residual;  // optional: signed residual as a diverging RGB PNG
};

// Throws Error for an output path that cannot be written; call before fitting.
void checkFitOutputs(const FitOutputPaths& paths);
// Writes every output named in paths, each atomically. Sets the model's background image name.
void writeFitOutputs(FitResult& result, const FitInputs& inputs, const FitOutputPaths& paths);

// Signed residual target - synthesized as RGB: red where the image is brighter than the fit,
// blue where darker, full colour at |r| >= scale; masked pixels dark grey.
std::vector<uint8_t> residualRgb(const Image& target, std::span<const float> synthesized, float scale = 0.25f);

}  // namespace nephele
