#include "nephele/io/background_file.h"

#include "nephele/io/png.h"

#include "nephele/io/image_io.h"
#include "nephele/util/error.h"

#include <filesystem>

#include <fmt/format.h>

namespace nephele {

std::string backgroundImagePath(const CloudModel& model, const std::string& modelPath) {
    if (model.synthesis.backgroundValue) return {};
    std::filesystem::path p(model.synthesis.backgroundImage);
    if (p.is_relative()) p = std::filesystem::path(modelPath).parent_path() / p;
    return p.string();
}

Image loadBackground(const CloudModel& model, const std::string& modelPath) {
    if (model.synthesis.backgroundValue) return makeImage(model.width, model.height, *model.synthesis.backgroundValue);
    const std::filesystem::path p = backgroundImagePath(model, modelPath);
    Image bg = loadImage(p.string());
    if (bg.width != model.width || bg.height != model.height)
        throw fileError(p.string(), fmt::format("background is {}x{} pixels but the model {} is {}x{}", bg.width,
                                                bg.height, modelPath, model.width, model.height));
    return bg;
}

std::string backgroundFileFor(const std::string& modelPath) {
    std::filesystem::path p(modelPath);
    return (p.parent_path() / (p.stem().string() + ".background.png")).string();
}

void writeModelFiles(const std::string& modelPath, CloudModel& model, const std::optional<Image>& background) {
    if (background) {
        const std::string bgPath = backgroundFileFor(modelPath);
        writePng16(bgPath, *background);
        model.synthesis.backgroundImage = std::filesystem::path(bgPath).filename().string();
    }
    writeModel(modelPath, model);
}

}  // namespace nephele
