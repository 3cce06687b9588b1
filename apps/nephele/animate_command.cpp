// nephele animate IMAGE_OR_MODEL... -o DIR: frames (and a video) between satellite images
// taken hours apart (Sect. 4).
#include "commands.h"
#include "common_flags.h"

#include "nephele/animate/animate.h"
#include "nephele/animate/coherent.h"
#include "nephele/core/geo.h"
#include "nephele/core/synthesis.h"
#include "nephele/io/background_file.h"
#include "nephele/io/flow_file.h"
#include "nephele/io/image_io.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "nephele/util/progress.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

namespace nephele::cli {

namespace fs = std::filesystem;

namespace {

struct AnimateArgs {
    std::vector<std::string> inputs;
    std::string frames, sunPath;
    bool independent = false;    // fit each image on its own (today's fits, for comparison)
    AnimationOptions animation;  // bound to the flags; render options and frames set after parsing
    FitFlags fit;
    RenderFlags render;
    RunFlags run;
};

int runAnimate(AnimateArgs& a) {
    auto scope = applyRunFlags(a.run);
    AnimationOptions& ao = a.animation;
    checkAnimationOptions(ao);
    checkRenderRequest(a.render);
    if (!a.sunPath.empty()) {
        const size_t colon = a.sunPath.find(':');
        try {
            if (colon == std::string::npos) throw Error("");
            ao.sunPath = std::pair{parseLatLon(a.sunPath.substr(0, colon), "--sun-path"),
                                   parseLatLon(a.sunPath.substr(colon + 1), "--sun-path")};
        } catch (const Error&) {
            throw UsageError(fmt::format("--sun-path must be LAT0,LON0:LAT1,LON1 in degrees, got '{}'", a.sunPath));
        }
        if (a.render.view != "globe") throw UsageError("--sun-path goes with --view globe");
    }
    if (a.inputs.size() < 2 && !ao.sunPath)
        throw UsageError("give at least two images or models, in time order (or one with --sun-path)");
    if (!ao.times.empty() && ao.times.size() != a.inputs.size())
        throw UsageError(fmt::format("--times gives {} time stamps for {} inputs: give one for each", ao.times.size(),
                                     a.inputs.size()));
    if (ao.flow != "auto") readFlowFile(ao.flow, 1, 1);  // a bad flow file fails before any fitting
    const int total = frameSchedule(a.inputs, ao).total();
    if (!a.frames.empty()) {
        char tail = 0;
        if (std::sscanf(a.frames.c_str(), "%d:%d%c", &ao.firstFrame, &ao.lastFrame, &tail) != 2 || ao.firstFrame < 0 ||
            ao.lastFrame < ao.firstFrame || ao.lastFrame >= total)
            throw UsageError(fmt::format("--frames must be A:B with 0 <= A <= B <= {}, got '{}'", total - 1, a.frames));
    }

    // 1. What the run reads and writes: model files (their background images are inputs too),
    //    and the models fitted into DIR/NAME.model.json. No output may be an input, with
    //    --force or not, and no two outputs may be one file.
    const FitInputSpec spec = toFitInputSpec(a.fit, "");
    const FitOptions& fitOptions = checkedFitOptions(a.fit);
    if (!a.independent && fitOptions.method != FitMethod::refined && fitOptions.method != FitMethod::mp)
        throw UsageError(
            fmt::format("coherent fits (the default) go with --method refined or mp, not {}: give "
                        "--independent to fit each image with it",
                        toString(fitOptions.method)));
    std::vector<FileRole> reads{{ao.flow == "auto" ? "" : ao.flow, "flow file"},
                                {a.render.ground == "none" ? std::string() : a.render.ground, "ground (--ground)"}};
    std::vector<FileRole> writes = animationOutputFiles(ao, a.inputs);
    for (size_t i = 0; i < a.inputs.size(); ++i) {
        const std::string& in = a.inputs[i];
        if (isModelFile(in)) {
            reads.push_back({in, "model"});
            reads.push_back({backgroundImagePath(readModel(in), in), "model's background image"});
        } else {
            const FitInputSpec frame = toFitInputSpec(a.fit, in);
            for (FileRole& r : fitInputFiles(frame))
                reads.push_back({r.path, r.role + " of frame " + std::to_string(i)});
            for (FileRole& r : fitOutputFiles({sequenceModelPath(ao.outDir, in), "", "", ""}, frame))
                writes.push_back({r.path, r.role + " of " + in});
        }
    }
    refuseOverwrite(reads, writes);
    createOutputFolder(ao.outDir);
    if (!ao.video.empty()) checkOutputPath(ao.video);

    // 2. Models: read, or fit each image with the fit flags: coherently (each from the one
    //    before, moved along the flow) unless --independent.
    double fitSeconds = 0;
    auto fitted = [&](const std::string& in, const FitResult& r) {
        fitSeconds += r.seconds;
        if (r.startMetaballs > 0)
            spdlog::info("fitted {}: {} metaballs ({} carried over of {}), PSNR {:.2f} dB, {:.2f} s", in,
                         r.model.metaballs.size(), r.carriedMetaballs, r.startMetaballs, r.error.psnrDb, r.seconds);
        else
            spdlog::info("fitted {}: {} metaballs, PSNR {:.2f} dB, {:.2f} s", in, r.model.metaballs.size(),
                         r.error.psnrDb, r.seconds);
    };
    SequenceModels seq = a.independent ? fitSequence(a.inputs, spec, fitOptions, ao.outDir, fitted, {}, true)
                                       : fitCoherentSequence(a.inputs, spec, fitOptions, ao.outDir, fitted, true);
    const bool anyFitted =
        std::any_of(a.inputs.begin(), a.inputs.end(), [](const std::string& in) { return !isModelFile(in); });
    if (anyFitted) ao.fits = a.independent ? "independent" : "coherent";
    ao.sources = std::move(seq.targets);
    ao.fitSeconds = fitSeconds;

    // 3-5. Flow, matching, frames, video (the library does the work).
    ao.render = toRenderOptions(a.render, seq.models.front());
    auto progress = std::make_shared<ProgressLine>(!a.run.quiet);
    ao.progress = [progress](const AnimationProgress& p) {
        if (progress->due()) progress->show(fmt::format("animate: frame {}/{}", p.done, p.total));
    };
    AnimationReport rep = renderAnimation(seq.models, a.inputs, seq.paths,
                                          loadRenderGround(a.render, seq.models.front(), seq.paths.front()), ao);
    progress->finish();
    for (size_t i = 0; i < rep.intervals.size(); ++i) {
        const IntervalReport& r = rep.intervals[i];
        const double na = double(std::max<size_t>(1, r.match.bOfA.size()));
        spdlog::info(
            "interval {} ({} -> {}, {:.2f} h): {} moved (case 1; {:.1f}%, {} by identity), {} faded out (case 2), {} "
            "appeared (case 3)",
            i, fs::path(r.from).filename().string(), fs::path(r.to).filename().string(), r.hours, r.match.moved,
            100.0 * r.match.moved / na, r.match.byId, r.match.faded, r.match.appeared);
        if (r.gap)
            spdlog::warn(
                "interval {} spans {:.2f} h, over 1.5 times the others': a frame is missing (the flow spans "
                "the whole gap)",
                i, r.hours);
    }
    if (rep.flickerSource > 0)
        spdlog::info(
            "flicker (median |change| over cloud pixels, image plane): frames {:.4f}, source along the flow "
            "{:.4f} ({:.2f}x)",
            rep.flickerModel, rep.flickerSource, rep.flickerModel / rep.flickerSource);
    if (anyFitted) spdlog::info("stage: fits {:.2f} s", fitSeconds);
    for (const auto& [stage, seconds] : rep.stageSeconds) spdlog::info("stage: {} {:.2f} s", stage, seconds);
    if (rep.medianChange > 0)
        spdlog::info(
            "frame-to-frame change (mean |difference| of 8-bit values): median {:.3f}, max {:.3f} ({:.2f}x the median)",
            rep.medianChange, rep.maxChange, rep.maxChange / rep.medianChange);
    spdlog::info("wrote frames {}..{} of {} to {} ({:.2f} s per frame, {} kept from an earlier run){}", rep.firstFrame,
                 rep.lastFrame, rep.totalFrames, ao.outDir, rep.secondsPerFrame, rep.keptFrames,
                 ao.video.empty() ? "" : ", and " + ao.video);
    return 0;
}

}  // namespace

Command makeAnimateCommand(CLI::App& root) {
    auto args = std::make_shared<AnimateArgs>();
    CLI::App* app =
        root.add_subcommand("animate", "Animate clouds between satellite images taken hours apart (Sect. 4)");
    app->add_option("INPUT", args->inputs,
                    "Two or more images (fitted with the fit flags) or model files, in time order; one with --sun-path")
        ->required();
    app->add_option("-o,--output", args->animation.outDir, "Folder for frame_0000.png, ... and animation.json")
        ->required();
    app->add_option("--flow", args->animation.flow,
                    "Flow: curves FILE.json or FILE.svg (Sect. 4.2), or auto (optical flow)")
        ->capture_default_str();
    app->add_option("--flow-influence", args->animation.influence,
                    "D of Eq. 9: a curve moves metaballs within this many pixels")
        ->capture_default_str();
    app->add_option("--match-distance", args->animation.matchDistance,
                    "Largest distance (pixels) between an advected metaball and its match")
        ->capture_default_str();
    app->add_option("--frames-per-interval", args->animation.framesPerInterval, "Frames between two consecutive inputs")
        ->capture_default_str();
    app->add_option("--interval-hours", args->animation.intervalHours,
                    "Hours between inputs (when their names carry no YYYYMMDD_HHMMZ stamp)")
        ->capture_default_str();
    app->add_option("--times", args->animation.times,
                    "Time stamps of the inputs, one each, YYYYMMDD_HHMMZ, comma-separated (for names without them; "
                    "the intervals' hours and gaps come from them)")
        ->delimiter(',');
    app->add_option("--frames", args->frames, "Render only frames A to B (inclusive), e.g. for a render farm");
    app->add_flag("--force", args->animation.force,
                  "Re-render frames that already exist in the folder (default: keep them and resume)");
    app->add_option("--video", args->animation.video, "Also encode the frames as an H.264 MP4 with ffmpeg");
    app->add_option("--fps", args->animation.fps, "Video frame rate")->capture_default_str();
    app->add_option(
        "--sun-path", args->sunPath,
        "Globe view: the sub-solar point moves from LAT0,LON0 to LAT1,LON1 over the frames (e.g. 10,20:10,-160 "
        "turns day into night); one model is then enough, --frames-per-interval frames");
    app->add_flag("--models", args->animation.models,
                  "Also write each frame's interpolated model beside its PNG (frame_NNNN.json, with "
                  "frame_NNNN.background.png when the backgrounds are images)");
    app->add_flag("--vdb", args->animation.vdb,
                  "Also write each frame's density as an OpenVDB volume (frame_NNNN.vdb, as nephele export writes it, "
                  "one extinction for the sequence): an animated volume for Blender or Houdini");
    app->add_flag("--independent", args->independent,
                  "Fit each image on its own (default: coherent fits, each image's fit starting from the metaballs "
                  "of the one before moved along the flow, so that they carry over with their identity)");
    addFitFlags(*app, args->fit);
    addRenderFlags(*app, args->render);
    addRunFlags(*app, args->run);
    return {app, [args] { return runAnimate(*args); }};
}

}  // namespace nephele::cli
