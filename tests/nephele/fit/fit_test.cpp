#include "nephele/fit/fit.h"

#include "nephele/core/geo.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/io/background_file.h"
#include "nephele/io/png.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "test_util.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <nlohmann/json.hpp>

namespace nephele {
namespace {

using nlohmann::json;

// The real frame with its overlays masked, as the demo fits it.
FitInputSpec irmaSpec(const test::TempDir& dir) {
    const OverlayMaskOptions mo = noaaSectorOverlays();
    std::string frame = test::sample("irma_goes13_ir_20170907_1215Z.png");
    writePng(dir.file("mask.png"), makeOverlayMask({frame}, mo));
    FitInputSpec spec;
    spec.image = frame;
    spec.mask = dir.file("mask.png");
    spec.pixelSizeKm = 8.0;
    return spec;
}

// Eq. 6 rebuilt from the JSON alone, in double precision, by code that shares nothing with
// the library's synthesis: what an independent program would do with the model file.
std::vector<double> rebuildFromJson(const json& m, const std::vector<double>& background) {
    int w = m["width"], h = m["height"];
    double kappa1 = m["synthesis"]["kappa1"], gain = m["synthesis"]["gain"];
    std::vector<double> img(size_t(w) * h);
    for (size_t i = 0; i < img.size(); ++i) img[i] = kappa1 * background[i];
    for (const json& b : m["metaballs"]) {
        double cx = b["center"][0], cy = b["center"][1], R = b["radius"], q = b["density"];
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                double d2 = (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy);
                if (d2 >= R * R) continue;
                double eta = std::sqrt(1 - d2 / (R * R));
                img[size_t(y) * w + x] += gain * q * R * (16.0 / 945.0) * std::pow(eta, 5) * (35 + 24 * eta * eta);
            }
    }
    return img;
}

TEST(Fit, ModelFileRebuildsTheReportedMse) {
    test::TempDir dir;
    FitInputs in = loadFitInputs(irmaSpec(dir));
    FitOptions o;
    o.maxMetaballs = 400;
    FitResult r = fitMetaballs(in, o);
    FitOutputPaths paths{dir.file("m.json"), dir.file("r.json"), dir.file("s.png"), dir.file("res.png")};
    writeFitOutputs(r, in, paths);

    json model = json::parse(readFile(paths.model));
    json report = json::parse(readFile(paths.report));
    EXPECT_EQ(model["format"], "nephele.clouds");
    EXPECT_EQ(model["metaballs"].size(), 400u);
    std::vector<double> bg(in.target.size(), double(model["synthesis"]["background"]["value"]));
    std::vector<double> img = rebuildFromJson(model, bg);
    double sum = 0;
    size_t n = 0;
    for (size_t i = 0; i < img.size(); ++i) {
        if (!in.target.valid[i]) continue;
        double d = in.target.pixels[i] - img[i];
        sum += d * d;
        ++n;
    }
    EXPECT_EQ(size_t(report["pixels_counted"]), n);
    EXPECT_NEAR(sum / double(n), double(report["mse"]), 1e-6 * double(report["mse"]));
    EXPECT_NEAR(double(report["psnr_db"]), 10 * std::log10(double(n) / sum), 1e-3);
    for (const char* key :
         {"width", "height", "metaballs", "mse", "psnr_db", "seconds", "method", "threshold", "background"})
        EXPECT_TRUE(report.contains(key)) << key;
    EXPECT_TRUE(std::filesystem::exists(paths.synth));
    EXPECT_TRUE(std::filesystem::exists(paths.residual));
}

TEST(Fit, BackgroundImageIsResampledStoredAndRebuilt) {
    test::TempDir dir;
    // A synthetic scene: a gradient background plus one metaball, and the background at half size.
    const int w = 40, h = 30;
    std::vector<double> scene, half;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) scene.push_back(40 + x);
    for (int y = 0; y < h / 2; ++y)
        for (int x = 0; x < w / 2; ++x) half.push_back(40 + 2 * x + 0.5);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double d2 = (x - 20) * (x - 20) + (y - 15) * (y - 15);
            if (d2 < 36) scene[size_t(y) * w + x] += 150 * (1 - d2 / 36);
        }
    test::writeRaster(dir.file("scene.png"), w, h, 1, "Byte", scene);
    test::writeRaster(dir.file("bg.png"), w / 2, h / 2, 1, "Byte", half);
    FitInputSpec spec;
    spec.image = dir.file("scene.png");
    spec.background = dir.file("bg.png");
    FitInputs in = loadFitInputs(spec);
    ASSERT_TRUE(in.background.has_value());
    EXPECT_EQ(in.background->width, w);
    FitOptions o;
    o.maxMetaballs = 50;
    FitResult r = fitMetaballs(in, o);
    EXPECT_FALSE(r.backgroundValue.has_value());
    writeFitOutputs(r, in, {dir.file("m.json"), "", "", ""});
    CloudModel back = readModel(dir.file("m.json"));
    EXPECT_EQ(back.synthesis.backgroundImage, "m.background.png");
    Image bg = loadBackground(back, dir.file("m.json"));
    EXPECT_EQ(bg.pixels, in.background->pixels);  // exactly what the fit used
    EXPECT_EQ(synthesize(back, bg.pixels), r.synthesized);
}

// Fits with at most `threads` workers and returns the text of the model file written to path.
std::string fittedModelText(const FitInputs& in, const FitOptions& o, int threads, const std::string& path) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
    FitResult r = fitMetaballs(in, o);
    writeFitOutputs(r, in, {path, "", "", ""});
    return readFile(path);
}

// The Irma frame, fitted with the method under test.
class FitIrma : public ::testing::TestWithParam<FitMethod> {
protected:
    FitOptions options(int maxMetaballs) const {
        FitOptions o;
        o.method = GetParam();
        o.maxMetaballs = maxMetaballs;
        return o;
    }
    test::TempDir dir;
    FitInputs in = loadFitInputs(irmaSpec(dir));
};

class FitThreads : public FitIrma {};

TEST_P(FitThreads, SameModelForAnyThreadCount) {
    const FitOptions o = options(300);
    EXPECT_TRUE(fittedModelText(in, o, 1, dir.file("one.json")) == fittedModelText(in, o, 2, dir.file("two.json")))
        << "the model files differ";
}
INSTANTIATE_TEST_SUITE_P(Methods, FitThreads,
                         ::testing::Values(FitMethod::paper, FitMethod::grid, FitMethod::refined, FitMethod::mp),
                         [](const ::testing::TestParamInfo<FitMethod>& p) { return std::string(toString(p.param)); });

// The parallel sweeps must not depend on the order in which the tiles of one colour run, which
// is what any thread count and schedule amounts to. This is checked in one thread, so no lucky
// schedule can hide a fault: built with -fassociative-math, the plain-loop version of the sweeps
// gave a different model with the tiles reversed.
class FitTileOrder : public FitIrma {};

TEST_P(FitTileOrder, SameModelWithTheTilesReversed) {
    FitOptions o = options(2000);
    const std::string forward = fittedModelText(in, o, 1, dir.file("forward.json"));
    o.reverseTileOrder = true;
    const std::string reversed = fittedModelText(in, o, 1, dir.file("reversed.json"));
    EXPECT_GT(nlohmann::json::parse(forward)["metaballs"].size(), 1500u);
    EXPECT_TRUE(forward == reversed) << "the model files differ";
}
INSTANTIATE_TEST_SUITE_P(Methods, FitTileOrder, ::testing::Values(FitMethod::refined, FitMethod::mp),
                         [](const ::testing::TestParamInfo<FitMethod>& p) { return std::string(toString(p.param)); });

TEST(Fit, PixelSizeFromFlagGeoreferencingOrDefault) {
    test::TempDir dir;
    test::writeGeoTiff(dir.file("g.tif"), 8, 8, 10, 0.04, 0.01);
    FitInputSpec spec;
    spec.image = dir.file("g.tif");
    FitInputs geo = loadFitInputs(spec);
    EXPECT_NEAR(geo.pixelSizeKm, 1.112, 0.01);
    spec.pixelSizeKm = 3.0;
    EXPECT_EQ(loadFitInputs(spec).pixelSizeKm, 3.0);
    test::writeRaster(dir.file("plain.png"), 4, 4, 1, "Byte", std::vector<double>(16, 9));
    FitInputSpec plain;
    plain.image = dir.file("plain.png");
    FitInputs d = loadFitInputs(plain);
    EXPECT_EQ(d.pixelSizeKm, kDefaultPixelSizeKm);
    EXPECT_NE(d.pixelSizeSource.find("default"), std::string::npos);
}

// Every file a fit writes is checked against every file it reads before any work: a GDAL name
// (NETCDF:"f.nc":var) counts as its file, and the background image written beside the model
// counts as an output.
TEST(Fit, OutputsThatAreInputsAreRefused) {
    test::TempDir dir;
    FitInputSpec spec;
    spec.image = "NETCDF:\"" + dir.file("goes.nc") + "\":CMI";
    auto refused = [&](const FitOutputPaths& paths) {
        try {
            checkFitOutputs(paths, spec);
        } catch (const UsageError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    EXPECT_NE(refused({dir.file("goes.nc"), "", "", ""}).find("is the input image " + dir.file("goes.nc")),
              std::string::npos);
    EXPECT_EQ(refused({dir.file("m.json"), "", "", ""}), "");
    spec.background = dir.file("m.background.png");
    EXPECT_NE(refused({dir.file("m.json"), "", "", ""})
                  .find("output " + dir.file("m.background.png") + " is the input background"),
              std::string::npos);
    EXPECT_EQ(refused({dir.file("n.json"), "", "", ""}), "");
    spec.mask = dir.file("mask.png");
    EXPECT_NE(refused({dir.file("n.json"), "", dir.file("mask.png"), ""}).find("is the input mask"), std::string::npos);
    EXPECT_NE(refused({dir.file("n.json"), dir.file("n.json"), "", ""}).find("(report) is also the model"),
              std::string::npos);
}

TEST(Fit, OutputChecksNameTheBadPath) {
    try {
        checkFitOutputs({"/no/such/dir/m.json", "", "", ""}, {});
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/no/such/dir"), std::string::npos);
    }
}

}  // namespace
}  // namespace nephele

namespace nephele {
namespace {

TEST(Fit, DefaultBaseHeightAndVerticalScaleFollowThePixelSize) {
    FitInputs in;
    in.imageName = "flat";
    in.target = makeImage(8, 8, 0.2f);
    in.pixelSizeKm = 8.0;
    FitOptions o;
    o.maxRadius = 32;
    FitResult r = fitMetaballs(in, o);
    EXPECT_FLOAT_EQ(r.model.baseHeight, float(kDefaultBaseKm / 8.0));
    EXPECT_FLOAT_EQ(r.model.verticalScale, float(kDefaultMaxHalfThicknessKm / (32 * 8.0)));
    in.pixelSizeKm = 0.05;  // a fine image: the scale is capped at spheres
    EXPECT_FLOAT_EQ(fitMetaballs(in, o).model.verticalScale, 1.0f);
}

}  // namespace
}  // namespace nephele

namespace nephele {
namespace {

TEST(FitEquirectangular, ACloudAcrossTheDateLineIsFittedOnBothEdges) {
    // A 2:1 whole-Earth map with one bright disc centred on the left edge (the date line):
    // half of it shows at the left edge, half at the right.
    const int W = 128, H = 64;
    FitInputs in;
    in.target = makeImage(W, H, 0.1f);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            float dx = std::min(float(x) + 0.5f, float(W) - float(x) - 0.5f), dy = float(y) + 0.5f - 32;
            if (dx * dx + dy * dy < 100) in.target.pixels[size_t(y) * W + x] = 0.8f;
        }
    in.projection.kind = MapProjection::Kind::equirectangular;
    in.pixelSizeKm = mapPixelSizeKm(W);
    in.imageName = "map";
    FitOptions o;
    o.maxMetaballs = 200;
    o.maxRadius = 8;
    o.backgroundValue = 0.1f;
    FitResult r = fitMetaballs(in, o);
    EXPECT_EQ(r.model.projection.kind, MapProjection::Kind::equirectangular);
    EXPECT_EQ(r.model.width, W);
    bool left = false, right = false;
    for (const Metaball& b : r.model.metaballs) {
        EXPECT_GE(b.center[0], 0.0f);
        EXPECT_LT(b.center[0], float(W));
        left |= b.center[0] < 10;
        right |= b.center[0] > W - 10;
    }
    EXPECT_TRUE(left && right);
    // Both halves are reproduced: the error near each edge is as small as the whole map's.
    double edgeLeft = 0, edgeRight = 0;
    for (int y = 22; y < 42; ++y)
        for (int x = 0; x < 10; ++x) {
            edgeLeft += std::pow(r.synthesized[size_t(y) * W + x] - in.target.pixels[size_t(y) * W + x], 2.0);
            edgeRight += std::pow(
                r.synthesized[size_t(y) * W + (W - 1 - x)] - in.target.pixels[size_t(y) * W + (W - 1 - x)], 2.0);
        }
    EXPECT_GT(r.error.psnrDb, 25.0);
    EXPECT_LT(edgeLeft / 200, 0.01);
    EXPECT_LT(edgeRight / 200, 0.01);
    // The model file keeps the projection, and Eq. 6 rebuilt from it wraps the same way.
    std::ostringstream out;
    writeModel(out, r.model);
    std::istringstream back(out.str());
    CloudModel m = readModel(back, "map.json");
    EXPECT_EQ(m.projection.kind, MapProjection::Kind::equirectangular);
    EXPECT_EQ(m.projection.lonWestDeg, -180);
    std::vector<float> again = synthesize(m, std::vector<float>(size_t(W) * H, 0.1f));
    for (size_t i = 0; i < again.size(); ++i) ASSERT_NEAR(again[i], r.synthesized[i], 1e-4f);
}

TEST(FitEquirectangular, AMapThatIsNotTwoToOneIsRefused) {
    test::TempDir dir;
    test::writeRaster(dir.file("map.png"), 100, 80, 1, "Byte", std::vector<double>(8000, 50));
    FitInputSpec spec;
    spec.image = dir.file("map.png");
    spec.projection.kind = MapProjection::Kind::equirectangular;
    EXPECT_THROW(loadFitInputs(spec), Error);
}

}  // namespace
}  // namespace nephele
