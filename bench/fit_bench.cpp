// Fit benchmarks on the bundled real Irma frame (720x480, overlays masked), 5 repetitions each.
// Run: build/bench/nephele_bench   (median, mean and spread are printed per benchmark)
#include "nephele/fit.h"
#include "nephele/overlay_mask.h"

#include <benchmark/benchmark.h>

namespace {

using namespace nephele;

const FitInputs& irmaInputs() {
    static const FitInputs inputs = [] {
        std::string frame = std::string(NEPHELE_SAMPLES) + "/irma_goes13_ir_20170907_1215Z.png";
        OverlayMaskOptions mo;
        mo.paletteIndices = parseIndexList("0-9");
        mo.bottomRows = 13;
        Image mask = makeOverlayMask({frame}, mo);
        FitInputSpec spec;
        spec.image = frame;
        spec.pixelSizeKm = 8.0;
        FitInputs in = loadFitInputs(spec);
        applyMask(in.target, mask, "overlay mask");
        return in;
    }();
    return inputs;
}

// The paper's method (Sect. 3.3) at 6000 metaballs and R* = 32, as in the README table.
void BM_PaperFitIrma(benchmark::State& state) {
    const FitInputs& in = irmaInputs();
    FitOptions o;
    o.method = FitMethod::paper;
    o.maxMetaballs = int(state.range(0));
    o.maxRadius = 32;
    o.tolerance = 1e-9;
    FitResult r;
    for (auto _ : state) r = fitMetaballs(in, o);
    state.counters["metaballs"] = double(r.model.metaballs.size());
    state.counters["mse"] = r.error.mse;
    state.counters["psnr_db"] = r.error.psnrDb;
}
BENCHMARK(BM_PaperFitIrma)->Arg(6000)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
