// nephele export MODEL.json -o FILE.vdb: the density field as an OpenVDB volume.
#include "commands.h"
#include "common_flags.h"

#include "nephele/core/model.h"
#include "nephele/io/vdb_export.h"
#include "nephele/util/file_io.h"

#include <memory>

#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

struct ExportArgs {
    std::string model, output;
    VdbExportOptions options;
    RunFlags run;
};

int runExport(const ExportArgs& a) {
    auto scope = applyRunFlags(a.run);
    checkVdbExportOptions(a.options);
    if (!hasExtension(a.output, ".vdb")) throw UsageError("-o must name a .vdb file");
    refuseOverwrite({{a.model, "model"}}, {{a.output, "volume"}});
    CloudModel model = readModel(a.model);
    if (model.projection.wraps())
        spdlog::warn(
            "{} is a whole-Earth map: the grid is in map space (x = longitude, y = latitude, both as equatorial "
            "km; z = height), not bent onto the sphere",
            a.model);
    VdbExportStats s = exportVdb(model, a.output, a.options);
    spdlog::info("wrote {}: grid 'density', {} active voxels of {:.3g} x {:.3g} x {:.3g} km, max density {:.4g}",
                 a.output, s.activeVoxels, s.voxelKm, s.voxelKm, s.voxelZKm, s.maxDensity);
    return 0;
}

}  // namespace

Command makeExportCommand(CLI::App& root) {
    auto args = std::make_shared<ExportArgs>();
    CLI::App* app =
        root.add_subcommand("export", "Export the density field (Eq. 1) as an OpenVDB volume for Blender or Houdini");
    app->add_option("MODEL", args->model, "Model file written by nephele fit")->required();
    app->add_option("-o,--output", args->output, "OpenVDB file to write (.vdb)")->required();
    app->add_option(
        "--voxel-size", args->options.voxelKm,
        "Horizontal voxel size in km (default: the pixel size; vertical from the thinnest common metaballs)");
    addRunFlags(*app, args->run);
    return {app, [args] { return runExport(*args); }};
}

}  // namespace nephele::cli
