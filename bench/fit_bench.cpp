// Fit benchmarks on real images. Run: build-bench/bench/nephele_bench
//   --benchmark_filter=Quality   the README table: 4 methods x 3 images at 6000 metaballs
//   --benchmark_filter=Scale     refined fit of a full disk at 512^2 ... 5500^2, one metaball per 75 px
// Images come from data/samples (Irma, the global map) and, for Teddy and the full disk, from
// the shared data set beside the checkout (NEPHELE_SHARED_DATA, default ../shared/data/real);
// missing ones are skipped.
#include "nephele/fit/fit.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/util/error.h"
#include "nephele/util/plot.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>

#include <benchmark/benchmark.h>
#include <sys/resource.h>

namespace {

using namespace nephele;

std::string sharedData(const std::string& name) {
    const char* env = std::getenv("NEPHELE_SHARED_DATA");
    std::string dir = env ? env : std::string(NEPHELE_SOURCE_DIR) + "/../shared/data/real";
    return dir + "/" + name;
}

// The three images of the README table, each at 720x480 to 1024x512-sized pixel counts.
const FitInputs& inputs(const std::string& which) {
    static std::map<std::string, FitInputs> cache;
    auto it = cache.find(which);
    if (it != cache.end()) return it->second;
    FitInputSpec spec;
    if (which == "irma") {
        // The bundled frame with its overlays (palette 0-9, label bar) masked.
        std::string frame = std::string(NEPHELE_SOURCE_DIR) + "/data/samples/irma_goes13_ir_20170907_1215Z.png";
        OverlayMaskOptions mo;
        mo.paletteIndices = parseIndexList("0-9");
        mo.bottomRows = 13;
        spec.image = frame;
        spec.pixelSizeKm = 8.0;
        FitInputs in = loadFitInputs(spec);
        applyMask(in.target, makeOverlayMask({frame}, mo), "overlay mask");
        return cache[which] = std::move(in);
    }
    if (which == "teddy") {
        spec.image = sharedData("teddy_goes16_abi_visible_20200918_1950Z.png");  // 1400^2 at 1 km
        spec.load.resampleTo = std::pair{700, 700};
    } else {
        spec.image =
            std::string(NEPHELE_SOURCE_DIR) + "/data/samples/global_clouds_xplanetclouds_2048x1024.png";  // bundled
        spec.load.resampleTo = std::pair{1024, 512};
    }
    return cache[which] = loadFitInputs(spec);
}

void fitQuality(benchmark::State& state, FitMethod method, std::string image) {
    if (image == "teddy" && !std::filesystem::exists(sharedData("teddy_goes16_abi_visible_20200918_1950Z.png"))) {
        state.SkipWithError("shared data not found");
        for (auto _ : state) {
        }
        return;
    }
    const FitInputs& in = inputs(image);
    FitOptions o;
    o.method = method;
    o.maxMetaballs = int(state.range(0));
    o.maxRadius = 32;
    o.tolerance = 1e-9;
    FitResult r;
    for (auto _ : state) r = fitMetaballs(in, o);
    state.counters["metaballs"] = double(r.model.metaballs.size());
    state.counters["mse"] = r.error.mse;
    state.counters["psnr_db"] = r.error.psnrDb;
    state.counters["pixels"] = double(in.target.size());
}

#define QUALITY(method, image)                                                              \
    BENCHMARK_CAPTURE(fitQuality, method##_##image, FitMethod::method, std::string(#image)) \
        ->Arg(6000)                                                                         \
        ->Unit(benchmark::kMillisecond)                                                     \
        ->Iterations(1)                                                                     \
        ->Repetitions(5)                                                                    \
        ->UseRealTime()
QUALITY(paper, irma);
QUALITY(grid, irma);
QUALITY(mp, irma);
QUALITY(refined, irma);
QUALITY(paper, teddy);
QUALITY(grid, teddy);
QUALITY(mp, teddy);
QUALITY(refined, teddy);
QUALITY(paper, global);
QUALITY(grid, global);
QUALITY(mp, global);
QUALITY(refined, global);

// PSNR against metaball count (the curve in the README) on the Irma frame; main() writes the
// points to psnr_curve.csv and plots them to psnr_curve.png with gnuplot when it is installed.
struct CurvePoint {
    std::string method;
    int metaballs;
    double psnr, seconds;
};
std::vector<CurvePoint>& curve() {
    static std::vector<CurvePoint> points;
    return points;
}

void fitCurve(benchmark::State& state, FitMethod method) {
    const FitInputs& in = inputs("irma");
    FitOptions o;
    o.method = method;
    o.maxMetaballs = int(state.range(0));
    o.tolerance = 1e-9;
    FitResult r;
    for (auto _ : state) r = fitMetaballs(in, o);
    state.counters["metaballs"] = double(r.model.metaballs.size());
    state.counters["psnr_db"] = r.error.psnrDb;
    curve().push_back({toString(method), int(r.model.metaballs.size()), r.error.psnrDb, r.seconds});
}
BENCHMARK_CAPTURE(fitCurve, paper, FitMethod::paper)
    ->Arg(250)
    ->Arg(500)
    ->Arg(1000)
    ->Arg(2000)
    ->Arg(4000)
    ->Arg(8000)
    ->Arg(16000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(fitCurve, grid, FitMethod::grid)
    ->Arg(250)
    ->Arg(500)
    ->Arg(1000)
    ->Arg(2000)
    ->Arg(4000)
    ->Arg(8000)
    ->Arg(16000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(fitCurve, mp, FitMethod::mp)
    ->Arg(250)
    ->Arg(500)
    ->Arg(1000)
    ->Arg(2000)
    ->Arg(4000)
    ->Arg(8000)
    ->Arg(16000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(fitCurve, refined, FitMethod::refined)
    ->Arg(250)
    ->Arg(500)
    ->Arg(1000)
    ->Arg(2000)
    ->Arg(4000)
    ->Arg(8000)
    ->Arg(16000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

// Scale: a real full disk (GK-2A, 2000^2, alpha 0 off the disk) resampled to N x N, one
// metaball per 75 pixels. Peak memory is the process's maximum resident size so far.
void fitScale(benchmark::State& state) {
    std::string disk = sharedData("gk2a_ami_ir_enhanced_disk_20231208_0300Z.png");
    if (!std::filesystem::exists(disk)) {
        state.SkipWithError("shared data not found");
        for (auto _ : state) {
        }
        return;
    }
    const int n = int(state.range(0));
    FitInputSpec spec;
    spec.image = disk;
    spec.load.resampleTo = std::pair{n, n};
    FitInputs in = loadFitInputs(spec);
    FitOptions o;
    o.method = FitMethod::refined;
    o.maxMetaballs = int(int64_t(n) * n / 75);
    o.tolerance = 1e-9;
    FitResult r;
    for (auto _ : state) r = fitMetaballs(in, o);
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    state.counters["metaballs"] = double(r.model.metaballs.size());
    state.counters["psnr_db"] = r.error.psnrDb;
    state.counters["peak_rss_mb"] = double(ru.ru_maxrss) / 1024.0;
}
BENCHMARK(fitScale)
    ->Arg(512)
    ->Arg(1024)
    ->Arg(2048)
    ->Arg(4096)
    ->Arg(5500)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

void writeCurve() {
    if (curve().empty()) return;
    std::FILE* f = std::fopen("psnr_curve.csv", "w");
    if (!f) return;
    std::fprintf(f, "method,metaballs,psnr_db,seconds\n");
    for (const CurvePoint& p : curve())
        std::fprintf(f, "%s,%d,%.4f,%.4f\n", p.method.c_str(), p.metaballs, p.psnr, p.seconds);
    std::fclose(f);
    std::printf("wrote psnr_curve.csv\n");
    std::vector<PlotSeries> series;
    for (const char* m : {"paper", "grid", "mp", "refined"}) {
        PlotSeries s{m, {}, {}};
        for (const CurvePoint& p : curve())
            if (p.method == m) s.x.push_back(p.metaballs), s.y.push_back(p.psnr);
        series.push_back(s);
    }
    PlotOptions po;
    po.title = "Irma IR 1215Z (720x480, overlays masked): PSNR against metaball count";
    po.xLabel = "metaballs";
    po.yLabel = "PSNR (dB)";
    po.logX = true;
    try {
        writeLinePlot("psnr_curve.png", series, po);
        std::printf("wrote psnr_curve.png\n");
    } catch (const Error& e) {
        std::printf("%s\n", e.what());
    }
}

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    writeCurve();
    return 0;
}
