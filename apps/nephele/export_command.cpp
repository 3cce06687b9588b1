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
    if (model.projection.isGeostationary())
        spdlog::warn(
            "{} is a geostationary disk: the grid is in the disk's pixel space (x, y = the pixel whose line of sight "
            "the column is, as km of the sub-satellite pixel; z = height along it), not put on the sphere; nephele "
            "mosaic makes it a whole-Earth map",
            a.model);
    VdbExportStats s = exportVdb(model, a.output, a.options);
    spdlog::info(
        "wrote {}: grid 'density' = extinction in 1/km ({:.4g}/km per unit density), {} active voxels of {:.3g} x "
        "{:.3g} x {:.3g} km, max {:.4g}/km, integral {:.1f}% of Eq. 1's",
        a.output, s.extinction, s.activeVoxels, s.voxelKm, s.voxelKm, s.voxelZKm, s.maxExtinction, 100 * s.massKept);
    if (s.massKept < 0.9f || s.massKept > 1.1f)
        spdlog::warn(
            "{}: the {:.3g} km high voxels sample the metaballs coarsely (the grid's integral is {:.0f}% of Eq. 1's "
            "above the ground): a smaller --voxel-size follows the cloud more closely",
            a.output, s.voxelZKm, 100 * s.massKept);
    return 0;
}

}  // namespace

Command makeExportCommand(CLI::App& root) {
    auto args = std::make_shared<ExportArgs>();
    CLI::App* app =
        root.add_subcommand("export", "Export the density field (Eq. 1) as an OpenVDB volume for Blender or Houdini");
    app->add_option("MODEL", args->model, "Model file written by nephele fit")->required();
    app->add_option("-o,--output", args->output, "OpenVDB file to write (.vdb)")->required();
    app->add_option("--voxel-size", args->options.voxelKm,
                    "Cubic voxels of this size in km, as OpenVDB's vdb_render needs (default: the renderer's lattice: "
                    "the pixel size horizontally, vertically from the thinnest common metaballs: flat voxels). The "
                    "progress line gives the grid's integral over Eq. 1's: how closely the voxels follow the cloud");
    app->add_option("--extinction", args->options.extinction,
                    "The grid holds Eq. 1's density times C, the extinction in 1/km (default: the renderer's "
                    "default extinction for the model, nephele render's --extinction; 1: the bare density)");
    addRunFlags(*app, args->run);
    return {app, [args] { return runExport(*args); }};
}

}  // namespace nephele::cli
