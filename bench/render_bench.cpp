// Render benchmarks: a 1280x720 oblique view (sun 20 degrees) of models fitted (refined) to the
// bundled Irma frame with 1000, 6000 and 30000 metaballs; a 1024x1024 globe of the bundled
// global cloud map fitted on the sphere with 8000 metaballs (noon and terminator); 5 repetitions.
// Run: build-bench/bench/nephele_render_bench
#include "nephele/fit/fit.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/render/ground.h"
#include "nephele/render/render.h"

#include <map>

#include <benchmark/benchmark.h>

namespace {

using namespace nephele;

const CloudModel& irmaModel(int metaballs) {
    static std::map<int, CloudModel> cache;
    auto it = cache.find(metaballs);
    if (it != cache.end()) return it->second;
    std::string frame = std::string(NEPHELE_SOURCE_DIR) + "/data/samples/irma_goes13_ir_20170907_1215Z.png";
    OverlayMaskOptions mo;
    mo.paletteIndices = parseIndexList("0-9");
    mo.bottomRows = 13;
    FitInputSpec spec;
    spec.image = frame;
    spec.pixelSizeKm = 8.0;
    FitInputs in = loadFitInputs(spec);
    applyMask(in.target, makeOverlayMask({frame}, mo), "overlay mask");
    FitOptions o;
    o.maxMetaballs = metaballs;
    o.tolerance = 1e-9;
    return cache[metaballs] = fitMetaballs(in, o).model;
}

void renderOblique(benchmark::State& state) {
    const CloudModel& model = irmaModel(int(state.range(0)));
    RgbImage ground = groundFromBackground(makeImage(model.width, model.height, *model.synthesis.backgroundValue));
    RenderOptions o;
    o.sunElevationDeg = 20;
    o.sunAzimuthDeg = 110;
    RenderResult r;
    for (auto _ : state) r = renderModel(model, ground, o);
    state.counters["metaballs"] = double(model.metaballs.size());
    state.counters["lattice_mnodes"] = double(r.stats.nodes) / 1e6;
}
BENCHMARK(renderOblique)
    ->Arg(1000)
    ->Arg(6000)
    ->Arg(30000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(5)
    ->UseRealTime();

const CloudModel& globeModel() {
    static const CloudModel model = [] {
        FitInputSpec spec;
        spec.image = std::string(NEPHELE_SOURCE_DIR) + "/data/samples/global_clouds_xplanetclouds_2048x1024.png";
        spec.projection.kind = MapProjection::Kind::equirectangular;
        FitOptions o;
        o.maxMetaballs = 8000;
        return fitMetaballs(loadFitInputs(spec), o).model;
    }();
    return model;
}

// Arg 0: noon over the Atlantic; 1: the terminator (sun 80 degrees from the view's centre).
void renderGlobeView(benchmark::State& state) {
    const CloudModel& model = globeModel();
    static const RgbImage ground =
        loadGround(std::string(NEPHELE_SOURCE_DIR) + "/data/samples/background_nasa_bmng_august_2048x1024.png");
    RenderOptions o;
    o.view = View::globe;
    o.width = o.height = 1024;
    o.fovDeg = 0;
    o.globe.eyeLatDeg = 10;
    o.globe.eyeLonDeg = -40;
    o.globe.sunLatDeg = 10;
    o.globe.sunLonDeg = state.range(0) == 0 ? -40 : 40;
    RenderResult r;
    for (auto _ : state) r = renderModel(model, ground, o);
    state.counters["metaballs"] = double(model.metaballs.size());
    state.counters["lattice_mnodes"] = double(r.stats.nodes) / 1e6;
}
BENCHMARK(renderGlobeView)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
