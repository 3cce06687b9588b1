// nephele animate IMAGE_OR_MODEL... -o DIR: frames (and a video) between satellite images
// taken hours apart (Sect. 4).
#include "commands.h"
#include "common_flags.h"

#include "nephele/animate.h"
#include "nephele/geo.h"
#include "nephele/error.h"
#include "nephele/file_io.h"
#include "nephele/progress.h"
#include "nephele/synthesis.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace fs = std::filesystem;

namespace {

struct AnimateArgs {
    std::vector<std::string> inputs;
    std::string outDir, flow = "auto", frames, video, sunPath;
    float influence = 50, matchDistance = 6;
    int framesPerInterval = 4;
    bool force = false;
    double intervalHours = 1.0, fps = 24;
    FitFlags fit;
    RenderFlags render;
    RunFlags run;
};

bool endsWith(const std::string& s, const std::string& e) {
    return s.size() >= e.size() && std::equal(e.rbegin(), e.rend(), s.rbegin(), [](char a, char b) {
               return std::tolower(static_cast<unsigned char>(a)) == std::tolower(static_cast<unsigned char>(b));
           });
}

int runAnimate(AnimateArgs& a) {
    auto scope = applyRunFlags(a.run);
    std::optional<std::pair<LatLon, LatLon>> sunPath;
    if (!a.sunPath.empty()) {
        const size_t colon = a.sunPath.find(':');
        try {
            if (colon == std::string::npos) throw Error("");
            sunPath = std::pair{parseLatLon(a.sunPath.substr(0, colon), "--sun-path"), parseLatLon(a.sunPath.substr(colon + 1), "--sun-path")};
        } catch (const Error&) {
            throw UsageError(fmt::format("--sun-path must be LAT0,LON0:LAT1,LON1 in degrees, got '{}'", a.sunPath));
        }
        if (a.render.view != "globe") throw UsageError("--sun-path goes with --view globe");
    }
    if (a.inputs.size() < 2 && !sunPath)
        throw UsageError("give at least two images or models, in time order (or one with --sun-path)");
    if (a.flow != "auto") readFlowFile(a.flow, 1, 1);  // a bad flow file fails before any fitting

    AnimationOptions ao;
    ao.outDir = a.outDir;
    ao.flow = a.flow;
    ao.influence = a.influence;
    ao.matchDistance = a.matchDistance;
    ao.framesPerInterval = a.framesPerInterval;
    ao.intervalHours = a.intervalHours;
    ao.video = a.video;
    ao.force = a.force;
    ao.fps = a.fps;
    ao.sunPath = sunPath;
    const int total = frameCount(int(a.inputs.size()), a.framesPerInterval);
    if (!a.frames.empty()) {
        char tail = 0;
        if (std::sscanf(a.frames.c_str(), "%d:%d%c", &ao.firstFrame, &ao.lastFrame, &tail) != 2 || ao.firstFrame < 0 ||
            ao.lastFrame < ao.firstFrame || ao.lastFrame >= total)
            throw UsageError(fmt::format("--frames must be A:B with 0 <= A <= B <= {}, got '{}'", total - 1, a.frames));
    }

    // 1. What the run reads and writes: model files are read now (their background images are
    //    inputs too); images are fitted into DIR/NAME.model.json. No output may be an input,
    //    with --force or not, and no two outputs may be one file.
    std::vector<std::optional<CloudModel>> given(a.inputs.size());
    std::vector<std::string> modelPaths(a.inputs.size());
    std::vector<FileRole> reads{{a.flow == "auto" ? "" : a.flow, "flow file"}, {a.render.ground, "ground (--ground)"}};
    std::vector<FileRole> writes = animationOutputFiles(ao, int(a.inputs.size()));
    for (size_t i = 0; i < a.inputs.size(); ++i) {
        const std::string& in = a.inputs[i];
        if (endsWith(in, ".json")) {
            given[i] = readModel(in);
            modelPaths[i] = in;
            reads.push_back({in, "model"});
            reads.push_back({backgroundImagePath(*given[i], in), "model's background image"});
        } else {
            const FitInputSpec spec = toFitInputSpec(a.fit, in);
            modelPaths[i] = (fs::path(a.outDir) / (fs::path(fileOfImageName(in)).stem().string() + ".model.json")).string();
            for (FileRole& r : fitInputFiles(spec)) reads.push_back({r.path, r.role + " of frame " + std::to_string(i)});
            for (FileRole& r : fitOutputFiles({modelPaths[i], "", "", ""}, spec)) writes.push_back({r.path, r.role + " of " + in});
        }
    }
    refuseOverwrite(reads, writes);
    std::error_code ec;
    fs::create_directories(a.outDir, ec);
    if (ec || !fs::is_directory(a.outDir)) throw fileError(a.outDir, "cannot create the output folder");
    if (!a.video.empty()) checkOutputPath(a.video);

    // 2. Models: read, or fit each image with the fit flags.
    std::vector<CloudModel> models;
    for (size_t i = 0; i < a.inputs.size(); ++i) {
        const std::string& in = a.inputs[i];
        if (given[i]) {
            models.push_back(std::move(*given[i]));
        } else {
            FitInputs inputs = loadFitInputs(toFitInputSpec(a.fit, in));
            FitResult r = fitMetaballs(inputs, toFitOptions(a.fit));
            spdlog::info("fitted {}: {} metaballs, PSNR {:.2f} dB, {:.2f} s", in, r.model.metaballs.size(), r.error.psnrDb, r.seconds);
            writeFitOutputs(r, inputs, {modelPaths[i], "", "", ""});
            models.push_back(std::move(r.model));
        }
    }

    // 3-5. Flow, matching, frames, video (the library does the work).
    ao.render = toRenderOptions(a.render, models.front());
    auto progress = std::make_shared<ProgressLine>(!a.run.quiet);
    ao.progress = [progress](int done, int count) {
        if (progress->due()) progress->show(fmt::format("animate: frame {}/{}", done, count));
    };
    AnimationReport rep = renderAnimation(models, a.inputs, modelPaths, loadRenderGround(a.render, models.front(), modelPaths.front()), ao);
    progress->finish();
    for (size_t i = 0; i < rep.intervals.size(); ++i) {
        const IntervalReport& r = rep.intervals[i];
        spdlog::info("interval {} ({} -> {}, {:.2f} h): {} moved (case 1), {} faded out (case 2), {} appeared (case 3)", i,
                     fs::path(r.from).filename().string(), fs::path(r.to).filename().string(), r.hours, r.match.moved,
                     r.match.faded, r.match.appeared);
    }
    if (rep.medianChange > 0)
        spdlog::info("frame-to-frame change (mean |difference| of 8-bit values): median {:.3f}, max {:.3f} ({:.2f}x the median)",
                     rep.medianChange, rep.maxChange, rep.maxChange / rep.medianChange);
    spdlog::info("wrote frames {}..{} of {} to {} ({:.2f} s per frame, {} kept from an earlier run){}", rep.firstFrame,
                 rep.lastFrame, rep.totalFrames, a.outDir, rep.secondsPerFrame, rep.keptFrames,
                 a.video.empty() ? "" : ", and " + a.video);
    return 0;
}

}  // namespace

Command makeAnimateCommand(CLI::App& root) {
    auto args = std::make_shared<AnimateArgs>();
    CLI::App* app = root.add_subcommand("animate", "Animate clouds between satellite images taken hours apart (Sect. 4)");
    app->add_option("INPUT", args->inputs,
                    "Two or more images (fitted with the fit flags) or model files, in time order; one with --sun-path")
        ->required();
    app->add_option("-o,--output", args->outDir, "Folder for frame_0000.png, ... and animation.json")->required();
    app->add_option("--flow", args->flow, "Flow: curves FILE.json or FILE.svg (Sect. 4.2), or auto (optical flow)")->capture_default_str();
    app->add_option("--flow-influence", args->influence, "D of Eq. 9: a curve moves metaballs within this many pixels")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app->add_option("--match-distance", args->matchDistance, "Largest distance (pixels) between an advected metaball and its match")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app->add_option("--frames-per-interval", args->framesPerInterval, "Frames between two consecutive inputs")
        ->check(CLI::Range(1, 10000))
        ->capture_default_str();
    app->add_option("--interval-hours", args->intervalHours, "Hours between inputs (when their names carry no YYYYMMDD_HHMMZ stamp)")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app->add_option("--frames", args->frames, "Render only frames A to B (inclusive), e.g. for a render farm");
    app->add_flag("--force", args->force, "Re-render frames that already exist in the folder (default: keep them and resume)");
    app->add_option("--video", args->video, "Also encode the frames as an H.264 MP4 with ffmpeg");
    app->add_option("--fps", args->fps, "Video frame rate")->check(CLI::PositiveNumber)->capture_default_str();
    app->add_option("--sun-path", args->sunPath,
                    "Globe view: the sub-solar point moves from LAT0,LON0 to LAT1,LON1 over the frames (e.g. 10,20:10,-160 "
                    "turns day into night); one model is then enough, --frames-per-interval frames");
    addFitFlags(*app, args->fit);
    addRenderFlags(*app, args->render);
    addRunFlags(*app, args->run);
    return {app, [args] { return runAnimate(*args); }};
}

}  // namespace nephele::cli
