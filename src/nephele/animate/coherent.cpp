#include "nephele/animate/coherent.h"

#include "nephele/animate/optical_flow.h"
#include "nephele/core/synthesis.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

Flow flowFromModel(const CloudModel& previous, const Image& previousBackground, const Image& next) {
    if (previous.width != next.width || previous.height != next.height)
        throw Error(fmt::format("a {}x{} model cannot start the fit of a {}x{} image", previous.width, previous.height,
                                next.width, next.height));
    Image synth = makeImage(previous.width, previous.height);
    synth.pixels = synthesizeWithDetail(previous, previousBackground.pixels);
    return opticalFlow(synth, next, previous.projection.wraps());
}

uint32_t assignMissingIds(std::vector<Metaball>& balls) {
    uint32_t largest = 0;
    for (const Metaball& b : balls) largest = std::max(largest, b.id);
    for (Metaball& b : balls)
        if (b.id == 0) b.id = ++largest;
    return largest + 1;
}

FitStart advectedStart(const CloudModel& previous, const Flow& flow, uint32_t firstNewId) {
    std::vector<Metaball> balls = previous.metaballs;
    const uint32_t next = assignMissingIds(balls);
    const int wrapWidth = previous.wrapWidth();
    std::vector<uint8_t> inside(balls.size(), 0);
    tbb::parallel_for(size_t(0), balls.size(), [&](size_t i) {
        Metaball& b = balls[i];
        const Vec2 p = advect(flow, {b.center[0], b.center[1]}, 1.0f);
        b.center[0] = wrapX(p[0], wrapWidth);
        b.center[1] = p[1];
        inside[i] = b.center[0] >= 0 && b.center[0] <= float(previous.width) && b.center[1] >= 0 &&
                    b.center[1] <= float(previous.height);
    });
    FitStart start;
    for (size_t i = 0; i < balls.size(); ++i)
        if (inside[i]) start.metaballs.push_back(balls[i]);
    start.nextId = std::max(firstNewId, next);
    return start;
}

void checkStartModel(const CloudModel& previous, const std::string& previousName, const FitInputs& inputs) {
    if (previous.width != inputs.target.width || previous.height != inputs.target.height)
        throw fileError(
            previousName,
            fmt::format("is a {}x{} model but {} is {}x{} pixels: --init needs a model of the same frame",
                        previous.width, previous.height, inputs.imageName, inputs.target.width, inputs.target.height));
    if (previous.projection != inputs.projection)
        throw fileError(previousName, fmt::format("has another map projection than {}: --init needs a model of the "
                                                  "same frame",
                                                  inputs.imageName));
    if (std::abs(previous.pixelSizeKm - inputs.pixelSizeKm) > 1e-9 * previous.pixelSizeKm)
        throw fileError(
            previousName,
            fmt::format("has {:g} km pixels but {} has {:g} km ({}): give the same --pixel-size", previous.pixelSizeKm,
                        inputs.imageName, inputs.pixelSizeKm, inputs.pixelSizeSource));
}

FitResult fitFromModel(const CloudModel& previous, const std::string& previousName, const Image& previousBackground,
                       const FitInputs& inputs, FitOptions options, uint32_t firstNewId) {
    checkStartModel(previous, previousName, inputs);
    options.start = advectedStart(previous, flowFromModel(previous, previousBackground, inputs.target), firstNewId);
    return fitMetaballs(inputs, options);
}

SequenceModels fitCoherentSequence(const std::vector<std::string>& inputs, const FitInputSpec& spec,
                                   const FitOptions& options, const std::string& outDir,
                                   const std::function<void(const std::string& input, const FitResult& result)>& fitted,
                                   bool keepTargets) {
    // The next new id of the run: one past every id seen, so that no id names two metaballs
    // of one sequence. The first image is fitted as an independent fit is, its metaballs given
    // ids 1, 2, ...
    uint32_t nextId = 1;
    auto start = [&](const CloudModel* previous, const Image& previousBackground,
                     const FitInputs& next) -> std::optional<FitStart> {
        if (!previous) return FitStart{{}, nextId};
        // A sequence shares one frame: refused as renderAnimation refuses it, before fitting.
        const std::string& before = previous->source.image;
        if (previous->width != next.target.width || previous->height != next.target.height)
            throw fileError(
                next.imageName,
                fmt::format("is {}x{} pixels but {} is {}x{}: a sequence must share one frame", next.target.width,
                            next.target.height, before, previous->width, previous->height));
        checkStartModel(*previous, before.empty() ? "the previous model" : before, next);
        return advectedStart(*previous, flowFromModel(*previous, previousBackground, next.target), nextId);
    };
    auto seen = [&](const std::string& input, const FitResult& r) {
        for (const Metaball& b : r.model.metaballs) nextId = std::max(nextId, b.id + 1);
        if (fitted) fitted(input, r);
    };
    return fitSequence(inputs, spec, options, outDir, seen, start, keepTargets);
}

}  // namespace nephele
