// common_flags.h: flags shared by the commands that fit (fit, demo, and later animate).
#pragma once

#include "nephele/fit/fit.h"
#include "nephele/io/image_io.h"
#include "nephele/render/render.h"
#include "nephele/util/limits.h"

#include <CLI/CLI.hpp>

#include <future>
#include <memory>
#include <optional>
#include <string>

namespace nephele::cli {

// The fit flags, bound to the library's own structs: what to fit and how. Only the image is
// left empty (each command names its own).
struct FitFlags {
    FitOptions options;
    FitInputSpec input;
};

// Adds the fit flags of DESIGN.md to app, bound to flags.
void addFitFlags(CLI::App& app, FitFlags& flags);
// The fit options, checked: a --density-step that would make the Sect. 3.3 search too long is
// a UsageError.
const FitOptions& checkedFitOptions(const FitFlags& flags);
// The input spec for image, checked for flags that do not go together (throws UsageError).
FitInputSpec toFitInputSpec(const FitFlags& flags, const std::string& image);

// The render flags of DESIGN.md, shared by render and animate.
// The request in words (render_options.h, checked there by toRenderOptions) and the ground.
struct RenderFlags : RenderRequest {
    std::string ground;
};
void addRenderFlags(CLI::App& app, RenderFlags& flags);
// The ground: none (black), --ground FILE, else the model's background (read relative to
// modelPath).
RgbImage loadRenderGround(const RenderFlags& flags, const CloudModel& model, const std::string& modelPath);
// The --ground FILE read on another thread, started now (the render command reads the model
// meanwhile); an empty future where the ground is none or the model's background.
std::future<RgbImage> startGroundRead(const RenderFlags& flags);

// --threads N, --quiet, --verbose and --memory-budget, shared by every command.
struct RunFlags {
    int threads = 0;
    bool quiet = false, verbose = false;
    double memoryBudgetGiB = double(kDefaultMemoryBudget) / double(kGiB);
};
void addRunFlags(CLI::App& app, RunFlags& flags);

// Checks --threads and --memory-budget (the library's checkRunOptions: UsageError, exit 2)
// and applies --threads (0 = all cores) for as long as the returned object lives, --quiet,
// --verbose and --memory-budget.
std::shared_ptr<void> applyRunFlags(const RunFlags& flags);

// A FitOptions::progress that prints count, MSE and rate on a terminal line.
std::function<void(const FitProgress&)> makeFitProgress(bool quiet, int maxMetaballs);

}  // namespace nephele::cli
