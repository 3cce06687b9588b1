// Render benchmarks: a 1280x720 oblique view (sun 20 degrees) of models fitted (refined) to the
// bundled Irma frame with 1000, 6000 and 30000 metaballs, 5 repetitions each.
// Run: build-bench/bench/nephele_render_bench
#include "nephele/fit.h"
#include "nephele/overlay_mask.h"
#include "nephele/render.h"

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
BENCHMARK(renderOblique)->Arg(1000)->Arg(6000)->Arg(30000)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
