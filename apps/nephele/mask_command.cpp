// nephele mask IMAGE... -o MASK.png: a mask of burnt-in overlays for --mask.
#include "commands.h"
#include "common_flags.h"

#include "nephele/core/image.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/io/image_io.h"
#include "nephele/io/png.h"
#include "nephele/util/file_io.h"

#include <memory>

#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

struct MaskArgs {
    std::vector<std::string> images;
    std::string output;
    std::string indices;
    OverlayMaskOptions options;
    RunFlags run;
};

int runMask(MaskArgs& a) {
    auto scope = applyRunFlags(a.run);
    std::vector<FileRole> reads;
    for (const std::string& image : a.images) reads.push_back({fileOfImageName(image), "image"});
    refuseOverwrite(reads, {{a.output, "mask"}});
    checkOutputPath(a.output);
    if (!a.indices.empty()) a.options.paletteIndices = parseIndexList(a.indices);
    Image mask = makeOverlayMask(a.images, a.options);
    writePng(a.output, mask);
    size_t masked = 0;
    for (float v : mask.pixels) masked += v > 0;
    spdlog::info("wrote {}: {}x{}, {} pixels masked ({:.1f}%)", a.output, mask.width, mask.height, masked,
                 100.0 * masked / double(mask.size()));
    return 0;
}

}  // namespace

Command makeMaskCommand(CLI::App& root) {
    auto args = std::make_shared<MaskArgs>();
    CLI::App* app = root.add_subcommand(
        "mask", "Build a --mask of burnt-in overlays (coastlines, grid, labels) from palette images of one sector");
    app->add_option("IMAGE", args->images, "One or more palette images of the same sector (their overlays are merged)")
        ->required();
    app->add_option("-o,--output", args->output, "Mask to write (PNG; 255 = ignore)")->required();
    app->add_option("--palette-indices", args->indices, "Palette entries that are overlay colours, e.g. 0-9");
    app->add_option("--bottom-rows", args->options.bottomRows, "Also mask this many rows at the bottom (a label bar)")
        ->check(CLI::NonNegativeNumber);
    app->add_option("--top-rows", args->options.topRows, "Also mask this many rows at the top")
        ->check(CLI::NonNegativeNumber);
    app->add_option("--grow", args->options.grow, "Widen the mask by this many pixels")->check(CLI::Range(0, 64));
    addRunFlags(*app, args->run);
    return {app, [args] { return runMask(*args); }};
}

}  // namespace nephele::cli
