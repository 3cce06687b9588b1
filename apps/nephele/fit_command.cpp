// nephele fit IMAGE -o MODEL.json: fit metaballs to one satellite image (Sect. 2-3).
#include "commands.h"
#include "common_flags.h"

#include "nephele/animate/coherent.h"
#include "nephele/fit/fit.h"
#include "nephele/io/background_file.h"
#include "nephele/util/file_io.h"
#include "nephele/util/plot.h"

#include <cmath>

#include <memory>

#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace {

struct FitArgs {
    std::string image, plot;
    std::string init;  // --init: a coherent fit from this model (the frame before)
    FitOutputPaths out;
    FitFlags fit;
    RunFlags run;
};

int runFit(const FitArgs& a) {
    auto scope = applyRunFlags(a.run);
    const FitOutputPaths paths = a.out;
    const FitInputSpec spec = toFitInputSpec(a.fit, a.image);
    FitOptions options = checkedFitOptions(a.fit);  // before reading: a bad value is a usage error
    std::optional<CloudModel> init;
    std::vector<FileRole> initFiles;
    if (!a.init.empty()) {
        FitOptions withStart = options;
        withStart.start = FitStart{};
        checkFitOptions(withStart);  // --init with --method paper or grid
        init = readModel(a.init);
        initFiles = {{a.init, "model (--init)"},
                     {backgroundImagePath(*init, a.init), "--init model's background image"}};
    }
    checkFitOutputs(paths, spec, {{a.plot, "plot"}}, initFiles);  // fail now, not after a long fit
    if (!a.plot.empty()) checkOutputPath(a.plot);
    FitInputs inputs = loadFitInputs(spec);
    if (init) checkStartModel(*init, a.init, inputs);
    auto line = makeFitProgress(a.run.quiet, options.maxMetaballs);
    // The plot: the first greedy pass point by point (about 1% apart in count), then each later
    // report (the refined method's rounds) as a point.
    PlotSeries psnr{"PSNR, greedy pass (dB)", {}, {}}, mse{"MSE, greedy pass", {}, {}, true};
    PlotSeries rounds{"PSNR after each refinement round", {}, {}, false, true};
    bool firstPass = true;
    int lastCount = 0;
    options.progress = [&](const FitProgress& p) {
        line(p);
        if (a.plot.empty()) return;
        const double db = p.mse > 0 ? 10 * std::log10(1 / p.mse) : 99;
        if (firstPass && p.metaballs <= lastCount) firstPass = false;  // a report without growth: a round
        lastCount = p.metaballs;
        if (firstPass) {
            if (psnr.x.empty() || p.metaballs >= psnr.x.back() * 1.01 + 1) {
                psnr.x.push_back(p.metaballs), psnr.y.push_back(db);
                mse.x.push_back(p.metaballs), mse.y.push_back(p.mse);
            }
        } else if (rounds.x.empty() || p.metaballs >= rounds.x.back()) {
            rounds.x.push_back(p.metaballs), rounds.y.push_back(db);
        }
    };
    spdlog::info("{}: {}x{} pixels, {} masked; pixel size {:.4g} km ({})", a.image, inputs.target.width,
                 inputs.target.height, inputs.target.size() - inputs.target.validCount(), inputs.pixelSizeKm,
                 inputs.pixelSizeSource);
    FitResult result = init ? fitFromModel(*init, a.init, loadBackground(*init, a.init), inputs, options)
                            : fitMetaballs(inputs, options);
    options.progress = nullptr;
    if (init)
        spdlog::info("coherent fit from {}: {} of its {} metaballs (moved along the flow) carried over, {} new", a.init,
                     result.carriedMetaballs, result.startMetaballs,
                     result.model.metaballs.size() - size_t(result.carriedMetaballs));
    writeFitOutputs(result, inputs, paths);
    if (!a.plot.empty()) {
        PlotOptions po;
        po.title = fmt::format("{} ({}): PSNR against metaball count", a.image, result.model.source.method);
        po.xLabel = "metaballs";
        po.yLabel = "PSNR (dB)";
        po.y2Label = "MSE";
        po.logX = po.logY2 = true;
        std::vector<PlotSeries> series{psnr, mse};
        if (!rounds.x.empty()) series.push_back(rounds);
        writeLinePlot(a.plot, series, po);
    }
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
    app->add_option("IMAGE", args->image,
                    "Satellite image: PNG, JPEG, GIF, TIFF/GeoTIFF, or NETCDF:\"file.nc\":variable")
        ->required();
    app->add_option("-o,--output", args->out.model, "Model file to write (JSON)")->required();
    app->add_option("--init", args->init,
                    "A coherent fit: start from this model (the frame before), its metaballs moved along the optical "
                    "flow to this image, then refined, dropped and refilled; carried metaballs keep their ids "
                    "(model version 3). Same image size and --pixel-size; --method refined or mp");
    app->add_option("--report", args->out.report, "Also write a JSON report: size, metaballs, MSE, PSNR, seconds, ...");
    app->add_option("--synth", args->out.synth, "Also write the synthesized image of Eq. 6 (PNG)");
    app->add_option("--plot", args->plot,
                    "Also write a PNG plot of PSNR against metaball count during the fit (gnuplot)");
    app->add_option("--residual", args->out.residual,
                    "Also write the signed residual (PNG; red = under-fit, blue = over-fit)");
    addFitFlags(*app, args->fit);
    addRunFlags(*app, args->run);
    return {app, [args] { return runFit(*args); }};
}

}  // namespace nephele::cli
