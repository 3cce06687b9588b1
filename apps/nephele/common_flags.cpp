#include "common_flags.h"

#include "nephele/progress.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/global_control.h>

namespace nephele::cli {

void addFitFlags(CLI::App& app, FitFlags& f) {
    app.add_option("--method", f.method,
                   "Fitting method: refined (nephele's: exact densities, joint refit, Gauss-Newton), "
                   "paper (the Sect. 3.3 search of Dobashi et al.), or mp (matching pursuit + NNLS baseline)")
        ->check(CLI::IsMember({"refined", "paper", "mp"}))
        ->capture_default_str();
    auto* bg = app.add_option("--background", f.background,
                              "Cloud-free image of the same scene (resampled if its size differs) used as Ib");
    app.add_option("--background-value", f.backgroundValue,
                   "Constant background intensity Ib in [0,1] (default: median of the non-cloud pixels)")
        ->check(CLI::Range(0.0f, 1.0f))
        ->excludes(bg);
    app.add_option("--threshold", f.threshold, "Cloud if intensity > T, on [0,1] intensities (default: Otsu's threshold)")
        ->check(CLI::Range(0.0f, 1.0f));
    app.add_option("--tolerance", f.tolerance, "Stop when the MSE (Eq. 2) falls below this")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app.add_option("--max-metaballs", f.maxMetaballs, "Stop at this many metaballs")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app.add_option("--max-radius", f.maxRadius, "Largest metaball radius R*, in pixels")
        ->check(CLI::Range(1.0f, 4096.0f))
        ->capture_default_str();
    app.add_option("--density-step", f.densityStep,
                   "Density step w of the paper's search (default: each metaball's initial density / 256)")
        ->check(CLI::PositiveNumber);
    app.add_option("--base-height", f.baseHeight,
                   fmt::format("Height of the base plane of Sect. 3.2, in pixels above the ground (default: {} km)",
                               kDefaultBaseKm))
        ->check(CLI::NonNegativeNumber);
    app.add_option("--vertical-scale", f.verticalScale,
                   fmt::format("Vertical semi-axis of each metaball as a fraction of its radius (default: {} km "
                               "at radius R*, at most 1: clouds are far wider than tall)",
                               kDefaultMaxHalfThicknessKm))
        ->check(CLI::PositiveNumber);
    app.add_option("--pixel-size", f.pixelSizeKm,
                   fmt::format("Ground size of a pixel in km (default: from the file's georeferencing, else {} km)",
                               kDefaultPixelSizeKm))
        ->check(CLI::PositiveNumber);
    app.add_option("--mask", f.mask, "Image whose non-zero pixels are ignored (overlays such as coastlines)");
    app.add_option("--max-pixels", f.maxPixels, "Refuse images with more pixels than this")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
}

FitOptions toFitOptions(const FitFlags& f) {
    FitOptions o;
    o.method = parseFitMethod(f.method);
    o.threshold = f.threshold;
    o.backgroundValue = f.backgroundValue;
    o.tolerance = f.tolerance;
    o.maxMetaballs = f.maxMetaballs;
    o.maxRadius = f.maxRadius;
    o.densityStep = f.densityStep;
    o.baseHeight = f.baseHeight;
    o.verticalScale = f.verticalScale;
    return o;
}

FitInputSpec toFitInputSpec(const FitFlags& f, const std::string& image) {
    FitInputSpec s;
    s.image = image;
    s.mask = f.mask;
    s.background = f.background;
    s.pixelSizeKm = f.pixelSizeKm;
    s.load.maxPixels = f.maxPixels;
    return s;
}

void addRunFlags(CLI::App& app, RunFlags& f) {
    app.add_option("--threads", f.threads, "Worker threads (0 = all cores); results do not depend on it")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app.add_flag("--quiet,-q", f.quiet, "Print only warnings and errors; no progress line");
}

std::shared_ptr<void> applyRunFlags(const RunFlags& f) {
    spdlog::set_level(f.quiet ? spdlog::level::warn : spdlog::level::info);
    if (f.threads > 0)
        return std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(f.threads));
    return nullptr;
}

std::function<void(const FitProgress&)> makeFitProgress(bool quiet, int maxMetaballs) {
    auto line = std::make_shared<ProgressLine>(!quiet);
    return [line, maxMetaballs](const FitProgress& p) {
        if (!line->due()) return;
        double rate = p.seconds > 0 ? p.metaballs / p.seconds : 0.0;
        line->show(fmt::format("fit: {}/{} metaballs  MSE {:.3e}  PSNR {:.2f} dB  {:.0f} metaballs/s", p.metaballs,
                               maxMetaballs, p.mse, p.mse > 0 ? 10 * std::log10(1 / p.mse) : 99.0, rate));
    };
}

}  // namespace nephele::cli
