// background_file.h: the background image a model refers to (Ib of Eq. 6), read relative to
// the model file's folder, and the name a fit gives it beside the model.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"

#include <optional>
#include <string>

namespace nephele {

// The background Ib of a model as an image of its size: its constant, or its background image
// read relative to the model file's folder. Throws Error naming the file.
Image loadBackground(const CloudModel& model, const std::string& modelPath);
// The file loadBackground reads (empty for a constant background).
std::string backgroundImagePath(const CloudModel& model, const std::string& modelPath);

// Where a fit writes the background image of a model written to modelPath: beside it, as
// NAME.background.png for NAME.json.
std::string backgroundFileFor(const std::string& modelPath);

// Writes the model file and, when background is given, that image beside it (backgroundFileFor,
// a 16-bit PNG), naming it in the model's synthesis.backgroundImage; each file atomically.
// Throws Error naming the file.
void writeModelFiles(const std::string& modelPath, CloudModel& model, const std::optional<Image>& background);

}  // namespace nephele
