// nephele background IMAGE... -o BG.png: a cloud-free background from a sequence.
#include "commands.h"
#include "common_flags.h"

#include "nephele/fit/background.h"
#include "nephele/io/image_io.h"
#include "nephele/io/png.h"
#include "nephele/util/file_io.h"

#include <memory>

#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

struct BackgroundArgs {
    std::vector<std::string> images;
    std::string output, mask;
    BackgroundOptions options;
    int64_t maxPixels = LoadOptions{}.maxPixels;
    RunFlags run;
};

int runBackground(const BackgroundArgs& a) {
    auto scope = applyRunFlags(a.run);
    std::vector<FileRole> reads{{fileOfImageName(a.mask), "mask"}};
    for (const std::string& image : a.images) reads.push_back({fileOfImageName(image), "image"});
    refuseOverwrite(reads, {{a.output, "background"}});
    checkOutputPath(a.output);
    LoadOptions load;
    load.maxPixels = a.maxPixels;
    std::vector<Image> images;
    for (const std::string& path : a.images) {
        images.push_back(loadImage(path, load));
        if (!a.mask.empty()) applyMask(images.back(), loadImage(a.mask, load), a.mask);
    }
    Image bg = compositeBackground(images, a.images, a.options);
    writePng16(a.output, bg);
    spdlog::info("wrote {}: {}x{}, the {:g}th percentile of {} images ({} pixels masked in all)", a.output, bg.width,
                 bg.height, a.options.percentile, images.size(), bg.size() - bg.validCount());
    return 0;
}

}  // namespace

Command makeBackgroundCommand(CLI::App& root) {
    auto args = std::make_shared<BackgroundArgs>();
    CLI::App* app =
        root.add_subcommand("background", "Build a cloud-free background from a sequence of images of one region");
    app->add_option("IMAGE", args->images, "Images of the same region (any format nephele fit reads)")->required();
    app->add_option("-o,--output", args->output, "Background to write (16-bit grey PNG), for nephele fit --background")
        ->required();
    app->add_option("--percentile", args->options.percentile, "Per-pixel percentile over time (0 = minimum)")
        ->check(CLI::Range(0.0f, 100.0f))
        ->capture_default_str();
    app->add_option("--mask", args->mask, "Image whose non-zero pixels are ignored in every frame (overlays)");
    app->add_option("--max-pixels", args->maxPixels, "Refuse images with more pixels than this")
        ->check(CLI::PositiveNumber);
    addRunFlags(*app, args->run);
    return {app, [args] { return runBackground(*args); }};
}

}  // namespace nephele::cli
