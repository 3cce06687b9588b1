// nephele animate IMAGE_OR_MODEL... -o DIR: frames (and a video) between satellite images
// taken hours apart (Sect. 4).
#include "commands.h"
#include "common_flags.h"

#include "nephele/animate.h"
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
    std::string outDir, flow = "auto", frames, video;
    float influence = 50, matchDistance = 6;
    int framesPerInterval = 4;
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
    if (a.inputs.size() < 2) throw UsageError("give at least two images or models, in time order");
    std::error_code ec;
    fs::create_directories(a.outDir, ec);
    if (ec || !fs::is_directory(a.outDir)) throw fileError(a.outDir, "cannot create the output folder");
    if (!a.video.empty()) checkOutputPath(a.video);

    // 1. Models: read, or fit each image with the fit flags.
    std::vector<CloudModel> models;
    std::vector<std::string> modelPaths;
    for (const std::string& in : a.inputs) {
        if (endsWith(in, ".json")) {
            models.push_back(readModel(in));
            modelPaths.push_back(in);
        } else {
            FitInputs inputs = loadFitInputs(toFitInputSpec(a.fit, in));
            FitResult r = fitMetaballs(inputs, toFitOptions(a.fit));
            spdlog::info("fitted {}: {} metaballs, PSNR {:.2f} dB, {:.2f} s", in, r.model.metaballs.size(), r.error.psnrDb, r.seconds);
            std::string path = (fs::path(a.outDir) / (fs::path(in).stem().string() + ".model.json")).string();
            writeFitOutputs(r, inputs, {path, "", "", ""});
            models.push_back(std::move(r.model));
            modelPaths.push_back(path);
        }
        const CloudModel& m = models.back();
        if (m.width != models.front().width || m.height != models.front().height)
            throw fileError(in, fmt::format("is {}x{} pixels but {} is {}x{}: a sequence must share one frame", m.width,
                                            m.height, a.inputs.front(), models.front().width, models.front().height));
    }

    // 2. Flow and matching, interval by interval.
    const int W = models.front().width, H = models.front().height;
    std::vector<Bezier> curves;
    if (a.flow != "auto") {
        curves = endsWith(a.flow, ".svg") ? readFlowSvg(a.flow, W, H) : readFlowJson(a.flow);
        for (const Bezier& b : curves)
            for (const Vec2& p : b.p)
                if (p[0] < -W || p[0] > 2 * W || p[1] < -H || p[1] > 2 * H)
                    throw fileError(a.flow, fmt::format("a curve point ({:.1f}, {:.1f}) lies far outside the {}x{} image", p[0], p[1], W, H));
    }
    std::vector<Interval> intervals;
    nlohmann::json report = {{"inputs", a.inputs}, {"flow", a.flow}, {"frames_per_interval", a.framesPerInterval}};
    for (size_t i = 0; i + 1 < models.size(); ++i) {
        Flow flow;
        if (a.flow == "auto") {
            std::vector<float> bgA = loadBackground(models[i], modelPaths[i]).pixels;
            std::vector<float> bgB = loadBackground(models[i + 1], modelPaths[i + 1]).pixels;
            Image sa = makeImage(W, H), sb = makeImage(W, H);
            sa.pixels = synthesize(models[i], bgA);
            sb.pixels = synthesize(models[i + 1], bgB);
            flow = opticalFlow(sa, sb);
        } else {
            flow.curves = curves;
            flow.influence = a.influence;
        }
        intervals.push_back(planInterval(models[i], models[i + 1], std::move(flow), a.matchDistance));
        const Match& m = intervals.back().match;
        double hours = hoursBetweenNames(a.inputs[i], a.inputs[i + 1]).value_or(a.intervalHours);
        spdlog::info("interval {} ({} -> {}, {:.2f} h): {} moved (case 1), {} faded out (case 2), {} appeared (case 3)", i,
                     fs::path(a.inputs[i]).filename().string(), fs::path(a.inputs[i + 1]).filename().string(), hours,
                     m.moved, m.faded, m.appeared);
        report["intervals"].push_back({{"from", a.inputs[i]}, {"to", a.inputs[i + 1]}, {"hours", hours},
                                       {"case1_moved", m.moved}, {"case2_faded", m.faded}, {"case3_appeared", m.appeared}});
    }

    // 3. One camera, extinction and lattice spacing for every frame, from the first model (the
    //    camera framing the highest clouds of the sequence), so frames do not flicker.
    RenderOptions ro = toRenderOptions(a.render, models.front());
    CloudModel tallest = models.front();
    for (const CloudModel& m : models)
        if (cloudTopKm(m) > cloudTopKm(tallest)) tallest = m;
    ro.camera = renderCamera(tallest, ro);
    if (!ro.extinction) ro.extinction = defaultExtinction(models.front());
    Spacing sp = latticeSpacing(models.front(), ro.volume);
    ro.volume.voxelKm = sp.horizontal;
    ro.volume.voxelZKm = sp.vertical;
    RgbImage ground = loadRenderGround(a.render, models.front(), modelPaths.front());

    // 4. Frames.
    const int total = frameCount(int(models.size()), a.framesPerInterval);
    int first = 0, last = total - 1;
    if (!a.frames.empty()) {
        char tail = 0;
        if (std::sscanf(a.frames.c_str(), "%d:%d%c", &first, &last, &tail) != 2 || first < 0 || last < first || last >= total)
            throw UsageError(fmt::format("--frames must be A:B with 0 <= A <= B <= {}, got '{}'", total - 1, a.frames));
    }
    ProgressLine progress(!a.run.quiet);
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::vector<uint8_t>> shown;  // tone-mapped frames, for the popping measure
    for (int f = first; f <= last; ++f) {
        FrameTime ft = frameTime(f, int(models.size()), a.framesPerInterval);
        CloudModel frameModel = interpolateModel(intervals[size_t(ft.interval)], ft.s);
        RenderResult r = renderModel(frameModel, ground, ro);
        std::string path = (fs::path(a.outDir) / fmt::format("frame_{:04d}.png", f)).string();
        std::vector<uint8_t> rgb = toneMap(r.radiance, ro.exposureEv);
        writePngRgb(path, r.radiance.width, r.radiance.height, rgb);
        shown.push_back(std::move(rgb));
        if (progress.due())
            progress.show(fmt::format("animate: frame {}/{} ({} metaballs)", f - first + 1, last - first + 1, frameModel.metaballs.size()));
    }
    progress.finish();
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const int rendered = last - first + 1;

    // Popping: the mean absolute change between consecutive frames, largest against median.
    std::vector<double> changes;
    for (size_t k = 1; k < shown.size(); ++k) {
        double sum = 0;
        for (size_t i = 0; i < shown[k].size(); ++i) sum += std::abs(int(shown[k][i]) - int(shown[k - 1][i]));
        changes.push_back(sum / double(shown[k].size()));
    }
    report["frames"] = {{"first", first}, {"last", last}, {"total", total}};
    report["seconds_per_frame"] = seconds / rendered;
    if (changes.size() >= 2) {
        std::vector<double> sorted = changes;
        std::sort(sorted.begin(), sorted.end());
        double median = sorted[sorted.size() / 2], largest = sorted.back();
        report["frame_change"] = {{"median", median}, {"max", largest}, {"max_over_median", median > 0 ? largest / median : 0.0}};
        spdlog::info("frame-to-frame change (mean |difference| of 8-bit values): median {:.3f}, max {:.3f} ({:.2f}x the median)",
                     median, largest, median > 0 ? largest / median : 0.0);
    }
    if (!a.video.empty()) {
        writeVideo(a.outDir, first, a.fps, a.video);
        report["video"] = a.video;
    }
    writeFileAtomic((fs::path(a.outDir) / "animation.json").string(), report.dump(2) + "\n");
    spdlog::info("wrote {} frames ({}..{}) to {} in {:.1f} s ({:.2f} s per frame){}", rendered, first, last, a.outDir,
                 seconds, seconds / rendered, a.video.empty() ? "" : ", and " + a.video);
    return 0;
}

}  // namespace

Command makeAnimateCommand(CLI::App& root) {
    auto args = std::make_shared<AnimateArgs>();
    CLI::App* app = root.add_subcommand("animate", "Animate clouds between satellite images taken hours apart (Sect. 4)");
    app->add_option("INPUT", args->inputs, "Two or more images (fitted with the fit flags) or model files, in time order")->required();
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
    app->add_option("--video", args->video, "Also encode the frames as an H.264 MP4 with ffmpeg");
    app->add_option("--fps", args->fps, "Video frame rate")->check(CLI::PositiveNumber)->capture_default_str();
    addFitFlags(*app, args->fit);
    addRenderFlags(*app, args->render);
    addRunFlags(*app, args->run);
    return {app, [args] { return runAnimate(*args); }};
}

}  // namespace nephele::cli
