// common_flags.h: flags shared by the commands that fit (fit, demo, and later animate).
#pragma once

#include "nephele/fit.h"

#include <CLI/CLI.hpp>

#include <memory>
#include <optional>
#include <string>

namespace nephele::cli {

struct FitFlags {
    std::string method = "refined";
    std::string background;
    std::optional<float> backgroundValue;
    std::optional<float> threshold;
    double tolerance = FitOptions{}.tolerance;
    int maxMetaballs = FitOptions{}.maxMetaballs;
    float maxRadius = FitOptions{}.maxRadius;
    std::optional<float> densityStep;
    std::optional<float> baseHeight;
    std::optional<float> verticalScale;
    std::optional<double> pixelSizeKm;
    std::string mask;
    int64_t maxPixels = LoadOptions{}.maxPixels;
};

// Adds the fit flags of DESIGN.md to app, bound to flags.
void addFitFlags(CLI::App& app, FitFlags& flags);
// The library's options and input spec from the parsed flags.
FitOptions toFitOptions(const FitFlags& flags);
FitInputSpec toFitInputSpec(const FitFlags& flags, const std::string& image);

// --threads N and --quiet, shared by every command.
struct RunFlags {
    int threads = 0;
    bool quiet = false;
};
void addRunFlags(CLI::App& app, RunFlags& flags);

// Applies --threads (0 = all cores) for as long as the returned object lives, and --quiet.
std::shared_ptr<void> applyRunFlags(const RunFlags& flags);

// A FitOptions::progress that prints count, MSE and rate on a terminal line.
std::function<void(const FitProgress&)> makeFitProgress(bool quiet, int maxMetaballs);

}  // namespace nephele::cli
