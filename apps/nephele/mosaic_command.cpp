// nephele mosaic DISK.json... -o WORLD.json: geostationary disks made one whole-Earth model.
#include "commands.h"
#include "common_flags.h"

#include "nephele/io/background_file.h"
#include "nephele/io/mosaic_files.h"
#include "nephele/util/file_io.h"

#include <memory>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

namespace nephele::cli {

namespace {

struct MosaicArgs {
    std::vector<std::string> models;
    std::string output, report;
    MosaicOptions options;
    RunFlags run;
};

int runMosaic(const MosaicArgs& a) {
    auto scope = applyRunFlags(a.run);
    if (!hasExtension(a.output, ".json")) throw UsageError("-o must name a .json model file");
    checkMosaicOptions(a.options);
    refuseOverwrite(mosaicInputFiles(a.models),
                    {{a.output, "model"}, {backgroundFileFor(a.output), "model's background"}, {a.report, "report"}});
    checkOutputPath(a.output);
    if (!a.report.empty()) checkOutputPath(a.report);
    MosaicResult r = mosaicModelFiles(a.models, a.options);
    for (const MosaicPart& p : r.parts)
        spdlog::info("{}: {} of {} metaballs kept; it leads on {:.1f} % of the Earth's surface", p.name,
                     p.metaballsKept, p.metaballsIn, 100.0 * p.leadArea);
    writeMosaic(a.output, r);
    if (!a.report.empty()) writeFileAtomic(a.report, mosaicReport(r, a.options).dump(2) + "\n");
    spdlog::info(
        "wrote {}: a {}x{} whole-Earth model ({:.2f} km pixels), {} metaballs; {:.1f} % of the surface "
        "seen by no disk",
        a.output, r.model.width, r.model.height, r.model.pixelSizeKm, r.model.metaballs.size(), 100.0 * r.unseenArea);
    return 0;
}

}  // namespace

Command makeMosaicCommand(CLI::App& root) {
    auto args = std::make_shared<MosaicArgs>();
    CLI::App* app = root.add_subcommand(
        "mosaic",
        "Make one whole-Earth model of geostationary disks, each fitted with --projection geostationary: each point "
        "from the satellite that sees it most directly, seams blended (docs/geostationary.md)");
    app->add_option("MODEL", args->models, "Geostationary model files (nephele fit --projection geostationary)")
        ->required();
    app->add_option("-o,--output", args->output, "The whole-Earth model to write (its background image beside it)")
        ->required();
    app->add_option("--width", args->options.width,
                    fmt::format("Width of the 2:1 map in pixels (default: the finest disk's pixel size, at most {})",
                                kMaxMosaicWidth));
    app->add_option("--seam", args->options.seamDeg,
                    "Width of the blend between two satellites, in degrees of satellite zenith angle")
        ->capture_default_str();
    app->add_option("--report", args->report, "Also write a JSON report: per disk its metaballs and the area it leads");
    addRunFlags(*app, args->run);
    return {app, [args] { return runMosaic(*args); }};
}

}  // namespace nephele::cli
