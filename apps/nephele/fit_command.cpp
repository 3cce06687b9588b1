// nephele fit IMAGE -o MODEL.json: fit metaballs to one satellite image (Sect. 2-3).
#include "commands.h"
#include "common_flags.h"

#include "nephele/fit.h"

#include <memory>

#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

struct FitArgs {
    std::string image;
    FitOutputPaths out;
    FitFlags fit;
    RunFlags run;
};

int runFit(const FitArgs& a) {
    auto scope = applyRunFlags(a.run);
    FitOutputPaths paths = a.out;
    checkFitOutputs(paths);  // fail now, not after a long fit
    FitInputs inputs = loadFitInputs(toFitInputSpec(a.fit, a.image));
    FitOptions options = toFitOptions(a.fit);
    options.progress = makeFitProgress(a.run.quiet, options.maxMetaballs);
    spdlog::info("{}: {}x{} pixels, {} masked; pixel size {:.4g} km ({})", a.image, inputs.target.width,
                 inputs.target.height, inputs.target.size() - inputs.target.validCount(), inputs.pixelSizeKm,
                 inputs.pixelSizeSource);
    FitResult result = fitMetaballs(inputs, options);
    options.progress = nullptr;
    writeFitOutputs(result, inputs, paths);
    spdlog::info("fit ({}): threshold {:.4f}{}, background {}, {} metaballs, MSE {:.4e}, PSNR {:.2f} dB, {:.2f} s",
                 result.model.source.method, result.threshold, result.thresholdEstimated ? " (estimated)" : "",
                 result.backgroundValue ? fmt::format("{:.4f}{}", *result.backgroundValue,
                                                      result.backgroundEstimated ? " (estimated)" : "")
                                        : inputs.backgroundName,
                 result.model.metaballs.size(), result.error.mse, result.error.psnrDb, result.seconds);
    spdlog::info("wrote {}", paths.model);
    return 0;
}

}  // namespace

Command makeFitCommand(CLI::App& root) {
    auto args = std::make_shared<FitArgs>();
    CLI::App* app = root.add_subcommand("fit", "Fit metaballs to one satellite image (Dobashi et al. 1999, Sect. 2-3)");
    app->add_option("IMAGE", args->image, "Satellite image: PNG, JPEG, GIF, TIFF/GeoTIFF, or NETCDF:\"file.nc\":variable")
        ->required();
    app->add_option("-o,--output", args->out.model, "Model file to write (JSON)")->required();
    app->add_option("--report", args->out.report, "Also write a JSON report: size, metaballs, MSE, PSNR, seconds, ...");
    app->add_option("--synth", args->out.synth, "Also write the synthesized image of Eq. 6 (PNG)");
    app->add_option("--residual", args->out.residual, "Also write the signed residual (PNG; red = under-fit, blue = over-fit)");
    addFitFlags(*app, args->fit);
    addRunFlags(*app, args->run);
    return {app, [args] { return runFit(*args); }};
}

}  // namespace nephele::cli
