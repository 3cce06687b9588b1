// coherent.h: temporally coherent fits (issue 16, beyond the paper): frame k+1 is fitted starting
// from frame k's metaballs moved along the flow (Sect. 4.2), so that most metaballs carry over
// with their identity and the animation's matching (Sect. 4.1) follows them instead of pairing
// two independent fits by distance.
#pragma once

#include "nephele/animate/flow.h"
#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/fit/fit.h"

#include <cstdint>
#include <string>
#include <vector>

namespace nephele {

// The flow from `previous` to the image `next`: the optical flow from the previous model's
// whole Eq. 6 (detail included) over its background Ib to next's intensities (masked pixels take
// their neighbours' flow). Throws Error when the sizes differ.
Flow flowFromModel(const CloudModel& previous, const Image& previousBackground, const Image& next);

// Gives the metaballs without an id ids after the largest they hold (1, 2, ... when none has
// one), in their order; returns one past the largest id afterwards.
uint32_t assignMissingIds(std::vector<Metaball>& balls);

// previous's metaballs moved along the flow for one interval (centres advected, on a map that
// wraps kept on it; radius, density and height kept), those that leave the image dropped, as
// the start of the next frame's fit. Metaballs without an id get one first (1, 2, ... in order
// after the largest id the model holds); new metaballs of the fit get ids from
// max(firstNewId, the largest id + 1) on.
FitStart advectedStart(const CloudModel& previous, const Flow& flow, uint32_t firstNewId = 1);

// The checks that previous can start a fit of inputs (the same size, projection and pixel
// size): throws Error naming previousName otherwise.
void checkStartModel(const CloudModel& previous, const std::string& previousName, const FitInputs& inputs);

// A coherent fit of inputs from previous (nephele fit --init MODEL.json): checkStartModel, the
// flow (flowFromModel), advectedStart, then fitMetaballs with options.start set (the refined
// method's steps; result.startMetaballs and carriedMetaballs say how many carried over).
// firstNewId: as advectedStart's (a run's next id, so that ids never repeat within it).
FitResult fitFromModel(const CloudModel& previous, const std::string& previousName, const Image& previousBackground,
                       const FitInputs& inputs, FitOptions options, uint32_t firstNewId = 1);

// fitSequence with coherent fits: the first image fitted as an independent fit is, its metaballs
// given ids 1, 2, ...; each image after it starts from the model before it (fitted, or a model
// file of the list) as fitFromModel does. New ids never repeat within the run.
SequenceModels fitCoherentSequence(
    const std::vector<std::string>& inputs, const FitInputSpec& spec, const FitOptions& options,
    const std::string& outDir,
    const std::function<void(const std::string& input, const FitResult& result)>& fitted = {},
    bool keepTargets = false);

}  // namespace nephele
