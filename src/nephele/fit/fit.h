// fit.h: fitting metaballs to a satellite image (Sect. 2-3): inputs, options, the fit itself,
// and its outputs (model, report, synthesized and residual images).
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/core/synthesis.h"
#include "nephele/fit/detail.h"
#include "nephele/fit/fit_options.h"
#include "nephele/fit/heights.h"
#include "nephele/io/image_io.h"
#include "nephele/util/file_io.h"

#include <array>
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
    TropopauseOptions tropopause;  // the cap on cloud tops, in either heights mode
    std::string image;             // the satellite image (any GDAL raster name)
    std::string mask;              // optional: non-zero pixels are ignored (--mask)
    std::string background;        // optional: a cloud-free image, resampled to fit
    // --surface-map: with --background local on the sphere, an equirectangular map of the Earth's
    // surface colour whose dark pixels are water (waterFromSurfaceMap): water and land find their
    // clear-sky surface apart.
    std::string surfaceMap;
    std::optional<double> pixelSizeKm;  // --pixel-size; overrides the file's georeferencing
    LoadOptions load;
    MapProjection projection;  // equirectangular: a whole-Earth map (--projection)
    // --colour-table NAME|FILE: the image is colour-enhanced; its RGB is inverted back to the
    // table's values (brightness temperature for an infrared table, cold = bright).
    std::string colourTable;
    // --projection geostationary: --sub-lon (else the file's +proj=geos), --sat-height (in
    // projection.satHeightKm), --disk CX,CY,R pixels (else the alpha/NoData edge).
    std::optional<double> subLonDeg;
    std::optional<std::array<double, 3>> disk;
    std::optional<std::string> sweep;  // --sweep x|y (else the file's, else y)
    // --map-bounds WEST,SOUTH,EAST,NORTH: the image is an equidistant-cylindrical map of the disk
    // over these bounds (a GeoIPS static sector), resampled into the satellite's fixed grid
    // (fit/map_sector.h) before it is fitted.
    std::optional<std::array<double, 4>> mapBounds;
    // --colour-tolerance: 8-bit RGB distance beyond which a pixel is no colour of the table
    // (masked; more than kMaxFarColourFraction of the pixels so is an error).
    double colourTolerance = 6;
};

// The most of an image's pixels that may be far from every colour of its --colour-table.
inline constexpr double kMaxFarColourFraction = 0.05;

inline constexpr double kDefaultPixelSizeKm = 1.0;         // when neither the file nor the user says
inline constexpr double kDefaultBaseKm = 2.0;              // default base plane: a typical cloud base
inline constexpr double kDefaultMaxHalfThicknessKm = 6.0;  // default vertical semi-axis at R*

struct FitInputs {
    Image target;                     // intensities and valid mask (alpha, NoData, --mask)
    std::optional<Image> background;  // Ib at the target's size, quantised to 16 bits
    std::string imageName, maskName, backgroundName;
    double pixelSizeKm = kDefaultPixelSizeKm;
    std::string pixelSizeSource;       // "--pixel-size", the georeferencing, or "default"
    std::optional<Image> cloudTopsKm;  // ir heights: cloud-top height per pixel
    double surfaceTemperatureC = 0;    // ir heights: the T_surface used
    MapProjection projection;          // equirectangular maps wrap across their edges
    std::vector<float> tropopauseKm;   // the cap on metaball tops, km, one a row; empty: none
    std::string tropopauseSource;      // how it was chosen (tropopauseByRow)
    std::string colourTable;           // --colour-table: the table inverted, and how well it matched
    size_t colourFarPixels = 0;
    double colourMeanDistance = 0, colourMaxDistance = 0;
};

// Throws UsageError for flags that do not go together (--ir without --heights ir, --lon-west
// without --projection equirectangular, --pixel-size with it) or a value out of its range.
void checkFitInputSpec(const FitInputSpec& spec);

// Loads and checks the image, mask and background. Throws Error naming the file.
FitInputs loadFitInputs(const FitInputSpec& spec);
// What loadFitInputs does once the files are read, for images already in memory (the Python
// module's arrays): target is the image (ignored with ir heights and no spec.ir: the intensities
// then come from temperatureBand by the infrared rule), temperatureBand the brightness
// temperatures (needed with ir heights), mask the --mask image (non-zero = ignored; named
// spec.mask in messages). spec's background file, pixel size and projection apply as in
// loadFitInputs; spec.image and spec.ir name the images in messages and the model.
// rowLatDeg: the latitude of each row when known (from the file, or the DataArray's
// coordinates), for the tropopause by latitude; a whole-Earth map's come from its projection.
FitInputs fitInputsFromImages(Image target, std::optional<PhysicalBand> temperatureBand, std::optional<Image> mask,
                              const FitInputSpec& spec, std::span<const double> rowLatDeg = {});

struct FitResult {
    CloudModel model;
    std::vector<float> synthesized;  // Eq. 6 rebuilt from the final model's metaballs alone
    ErrorStats error;                // Eq. 2 over the valid pixels, metaballs alone
    ErrorStats detailError;          // Eq. 2 of the whole model, detail field included
    DetailStats detailStats;
    float threshold = 0;
    bool thresholdEstimated = false;
    std::optional<float> backgroundValue;  // set when Ib is a constant
    bool backgroundEstimated = false;
    size_t cloudPixels = 0;
    size_t validPixels = 0;
    int deletedMetaballs = 0;  // candidates whose search ended at density 0
    double seconds = 0;
    // A coherent fit (options.start): how many metaballs it started from (-1: an independent
    // fit), and how many of them the model holds, ids kept.
    int startMetaballs = -1;
    int carriedMetaballs = 0;
};

// Fits metaballs to inputs.target with the chosen method. Never throws for an image with no
// cloud pixel: the model then has no metaballs. A map that wraps (equirectangular) is fitted
// with columns from the other edge added on both sides, so footprints cross the edges as the
// periodic field of the model does; metaballs whose centres fall outside the map are dropped.
FitResult fitMetaballs(const FitInputs& inputs, const FitOptions& options);

// The --report contents: width, height, metaballs, mse, psnr_db, seconds, method, threshold,
// background, heights (mode, tropopause, top-height percentiles), and more.
nlohmann::json fitReport(const FitResult& result, const FitInputs& inputs);

// Metaball tops (centre + vertical_scale R) in km: the p-th percentiles (nearest rank) for each
// p of ps (0..100); zeros for a model without metaballs.
std::vector<double> topHeightPercentilesKm(const CloudModel& model, std::span<const double> ps);

struct FitOutputPaths {
    std::string model;     // the model file; its background image goes beside it
    std::string report;    // optional
    std::string synth;     // optional: synthesized image (Eq. 6) as PNG
    std::string residual;  // optional: signed residual as a diverging RGB PNG
};

// The files a fit reads (image, IR, mask, background) and writes (model, the background image
// written beside it, report, synthesized and residual images), named for refuseOverwrite.
std::vector<FileRole> fitInputFiles(const FitInputSpec& spec);
std::vector<FileRole> fitOutputFiles(const FitOutputPaths& paths, const FitInputSpec& spec);

// Call before fitting: throws Error for an output path that cannot be written, and UsageError
// (refuseOverwrite) for an output that is one of the inputs or another output. extraOutputs:
// what the caller writes besides (the CLI's --plot), checked with the others.
// extraInputs: what the caller reads besides (fit --init's model and its background).
void checkFitOutputs(const FitOutputPaths& paths, const FitInputSpec& spec, std::vector<FileRole> extraOutputs = {},
                     std::vector<FileRole> extraInputs = {});
// Writes every output named in paths, each atomically. Sets the model's background image name.
void writeFitOutputs(FitResult& result, const FitInputs& inputs, const FitOutputPaths& paths);

// spec.background for a sequence: the per-pixel low percentile over its own images
// (compositeBackground, as `nephele background` makes it), for fitSequence; a single fit
// refuses it.
inline constexpr const char* kBackgroundAuto = "auto";
// --background local: the image's own clear-sky surface around each pixel (localBackground).
inline constexpr const char* kBackgroundLocal = "local";

// --background auto's Ib for a sequence: the per-pixel 10th percentile (compositeBackground) of
// the images among inputs (model files skipped), each loaded with spec (its image replaced, its
// background ignored), quantised to 16 bits, 0 where every frame is masked. UsageError with fewer
// than two images; a warning where the composite is cloud (the pixels cloudy in every frame).
// loaded, when given, gets each input's FitInputs (none for a model file), so that they need not
// be read again. sequenceCompositeName: the name a fit's report gives it.
Image sequenceComposite(const std::vector<std::string>& inputs, const FitInputSpec& spec,
                        std::vector<std::optional<FitInputs>>* loaded = nullptr);
std::string sequenceCompositeName(const std::vector<std::string>& inputs);

// A sequence for an animation: each image fitted with the same spec (its image replaced) and
// options into outDir/NAME.model.json (sequenceModelPath), with its background image beside it;
// inputs ending in .json are model files and are read instead. With spec.background "auto" the
// images' own composite is every fit's Ib (UsageError with fewer than two images; a warning
// where the composite is cloud, the pixels cloudy in every frame). fitted(input, result) is called
// after each fit. Throws Error naming the file.
// startFrom (a coherent sequence: animate's fitCoherentSequence): the start of each image's fit
// from the model before it (fitted or read; null for the first input), its background Ib and the
// image's inputs; none (or no startFrom): the image is fitted independently. With keepTargets, targets[i]
// is the image fitted (intensities, valid mask; an empty Image for a model file), for the flicker
// measure of an animation.
struct SequenceModels {
    std::vector<CloudModel> models;
    std::vector<std::string> paths;  // where each model's file is (its background is relative to it)
    std::vector<Image> targets;      // with keepTargets
};
using SequenceStart = std::function<std::optional<FitStart>(const CloudModel* previous, const Image& previousBackground,
                                                            const FitInputs& next)>;
std::string sequenceModelPath(const std::string& outDir, const std::string& image);
bool isModelFile(const std::string& input);
SequenceModels fitSequence(const std::vector<std::string>& inputs, const FitInputSpec& spec, const FitOptions& options,
                           const std::string& outDir,
                           const std::function<void(const std::string& input, const FitResult& result)>& fitted = {},
                           const SequenceStart& startFrom = {}, bool keepTargets = false);

// Signed residual target - synthesized as RGB: red where the image is brighter than the fit,
// blue where darker, full colour at |r| >= scale; masked pixels dark grey.
std::vector<uint8_t> residualRgb(const Image& target, std::span<const float> synthesized, float scale = 0.25f);

}  // namespace nephele
