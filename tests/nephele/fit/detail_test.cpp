// The detail field (model version 2, issue 15 item 2) and the defaults that keep thin cloud
// (item 1), on the bundled Irma frame: the goals, measured by code of the test's own.
#include "nephele/fit/detail.h"

#include "nephele/core/volume.h"
#include "nephele/fit/classify.h"
#include "nephele/fit/fit.h"
#include "nephele/util/base64.h"
#include "nephele/util/file_io.h"
#include "test_util.h"

#include <cmath>
#include <complex>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace nephele {
namespace {

using nlohmann::json;

// Eq. 6 of the whole model rebuilt from the JSON alone (double precision, footprints by brute
// force over their boxes), the detail field decoded from its uint16 codes and step.
std::vector<double> rebuildWithDetail(const json& m, double background) {
    const int w = m["width"], h = m["height"];
    const double kappa1 = m["synthesis"]["kappa1"], gain = m["synthesis"]["gain"];
    std::vector<double> sum(size_t(w) * h, 0.0);
    for (const json& b : m["metaballs"]) {
        const double cx = b["center"][0], cy = b["center"][1], R = b["radius"], q = b["density"];
        for (int y = std::max(0, int(cy - R) - 1); y <= std::min(h - 1, int(cy + R) + 1); ++y)
            for (int x = std::max(0, int(cx - R) - 1); x <= std::min(w - 1, int(cx + R) + 1); ++x) {
                const double d2 = (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy);
                if (d2 >= R * R) continue;
                const double eta = std::sqrt(1 - d2 / (R * R));
                sum[size_t(y) * w + x] += q * R * (16.0 / 945.0) * std::pow(eta, 5) * (35 + 24 * eta * eta);
            }
    }
    std::vector<double> d(sum.size(), 1.0);
    if (m.contains("detail")) {
        const std::vector<uint8_t> bytes = *base64Decode(m["detail"]["data"].get<std::string>());
        const double step = m["detail"]["step"];
        for (size_t i = 0; i < d.size(); ++i) d[i] = double(bytes[2 * i] | bytes[2 * i + 1] << 8) * float(step);
    }
    std::vector<double> img(sum.size());
    for (size_t i = 0; i < img.size(); ++i) img[i] = kappa1 * background + d[i] * gain * sum[i];
    return img;
}

double psnr(const Image& target, const std::vector<double>& img) {
    double s = 0;
    size_t n = 0;
    for (size_t i = 0; i < img.size(); ++i)
        if (target.valid[i]) {
            s += (target.pixels[i] - img[i]) * (target.pixels[i] - img[i]);
            ++n;
        }
    return 10 * std::log10(double(n) / s);
}

// Power in radial frequency bands [lo, hi) cycles/pixel of an N x N crop at (x0, y0): mean
// removed, Hann window, a separable DFT (rows, then columns) written here.
std::vector<double> bandPower(const std::vector<double>& img, int width, int x0, int y0, int n,
                              const std::vector<std::pair<double, double>>& bands) {
    std::vector<std::complex<double>> a(size_t(n) * n);
    double mean = 0;
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) mean += img[size_t(y0 + y) * width + x0 + x];
    mean /= double(n) * n;
    auto hann = [&](int i) { return 0.5 - 0.5 * std::cos(2 * std::numbers::pi * i / (n - 1)); };
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
            a[size_t(y) * n + x] = (img[size_t(y0 + y) * width + x0 + x] - mean) * hann(x) * hann(y);
    std::vector<std::complex<double>> tw(size_t(n) * n);
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j) tw[size_t(k) * n + j] = std::polar(1.0, -2 * std::numbers::pi * k * j / n);
    std::vector<std::complex<double>> row(static_cast<size_t>(n));
    for (int pass = 0; pass < 2; ++pass) {
        for (int r = 0; r < n; ++r) {
            for (int k = 0; k < n; ++k) {
                std::complex<double> s = 0;
                for (int j = 0; j < n; ++j)
                    s += (pass == 0 ? a[size_t(r) * n + j] : a[size_t(j) * n + r]) * tw[size_t(k) * n + j];
                row[size_t(k)] = s;
            }
            for (int k = 0; k < n; ++k) (pass == 0 ? a[size_t(r) * n + k] : a[size_t(k) * n + r]) = row[size_t(k)];
        }
    }
    std::vector<double> power(bands.size(), 0.0);
    for (int v = 0; v < n; ++v)
        for (int u = 0; u < n; ++u) {
            const double fu = (u <= n / 2 ? u : u - n) / double(n), fv = (v <= n / 2 ? v : v - n) / double(n);
            const double f = std::hypot(fu, fv);
            for (size_t b = 0; b < bands.size(); ++b)
                if (f >= bands[b].first && f < bands[b].second) power[b] += std::norm(a[size_t(v) * n + u]);
        }
    return power;
}

TEST(DetailField, IrmaAtDefaultsMeetsTheGoals) {
    test::TempDir dir;
    FitInputs in = test::maskedIrmaFrame();
    FitOptions o;
    o.maxMetaballs = 6000;
    FitResult r = fitMetaballs(in, o);
    writeFitOutputs(r, in, {dir.file("m.json"), dir.file("r.json"), "", ""});
    const json model = json::parse(readFile(dir.file("m.json")));
    const json report = json::parse(readFile(dir.file("r.json")));
    EXPECT_EQ(model["version"], 2);
    ASSERT_TRUE(model.contains("detail"));

    // Item 1: the metaballs alone, at the defaults (threshold and background estimated).
    EXPECT_TRUE(report["threshold_estimated"]);
    EXPECT_GE(double(report["psnr_db"]), 31.0);
    // Item 2: the whole model, rebuilt from the file by the test's own code.
    const double bg = model["synthesis"]["background"]["value"];
    const std::vector<double> whole = rebuildWithDetail(model, bg);
    const double wholePsnr = psnr(in.target, whole);
    EXPECT_NEAR(wholePsnr, double(report["detail"]["psnr_db"]), 1e-3);
    EXPECT_GE(wholePsnr, 40.0);
    json alone = model;
    alone.erase("detail");
    const std::vector<double> metaballs = rebuildWithDetail(alone, bg);
    EXPECT_NEAR(psnr(in.target, metaballs), double(report["psnr_db"]), 1e-3);

    // Fine detail: band power of the synthesized image over the source's on a 256 x 256 crop of
    // the storm (masked overlay pixels take the synthesized value in both).
    std::vector<double> source(whole.size());
    for (size_t i = 0; i < source.size(); ++i) source[i] = in.target.valid[i] ? in.target.pixels[i] : whole[i];
    std::vector<double> aloneFilled = metaballs;
    for (size_t i = 0; i < source.size(); ++i)
        if (!in.target.valid[i]) aloneFilled[i] = whole[i];
    const std::vector<std::pair<double, double>> bands{{1.0 / 16, 1.0 / 8}, {1.0 / 8, 0.5}};
    const int W = in.target.width, x0 = 232, y0 = 112, n = 256;
    const std::vector<double> ps = bandPower(source, W, x0, y0, n, bands);
    const std::vector<double> pw = bandPower(whole, W, x0, y0, n, bands);
    const std::vector<double> pa = bandPower(aloneFilled, W, x0, y0, n, bands);
    for (size_t b = 0; b < bands.size(); ++b) {
        std::printf("band [%.4f, %.4f) cycles/px: detail ratio %.3f with the detail field, %.3f metaballs alone\n",
                    bands[b].first, bands[b].second, pw[b] / ps[b], pa[b] / ps[b]);
        EXPECT_GE(pw[b] / ps[b], 0.8);
        EXPECT_LE(pw[b] / ps[b], 1.25);
        EXPECT_LT(pa[b] / ps[b], 0.8);  // what the detail field is for: the metaballs alone lose it
    }
    std::printf("PSNR %.2f dB metaballs alone, %.2f dB with the detail field; model file %zu bytes\n",
                double(report["psnr_db"]), wholePsnr, readFile(dir.file("m.json")).size());
}

TEST(DetailField, NoneKeepsThePapersVersion1Model) {
    test::TempDir dir;
    FitInputs in = test::maskedIrmaFrame();
    FitOptions o;
    o.maxMetaballs = 300;
    o.detail = DetailMode::none;
    FitResult r = fitMetaballs(in, o);
    EXPECT_TRUE(r.model.detail.empty());
    EXPECT_EQ(r.detailError.mse, r.error.mse);
    writeFitOutputs(r, in, {dir.file("m.json"), "", "", ""});
    EXPECT_EQ(json::parse(readFile(dir.file("m.json")))["version"], 1);
    o.detail = DetailMode::residual;
    FitResult d = fitMetaballs(in, o);
    EXPECT_EQ(d.model.metaballs.size(), r.model.metaballs.size());  // the metaballs do not change
    EXPECT_EQ(d.error.mse, r.error.mse);
    EXPECT_LT(d.detailError.mse, 0.5 * r.error.mse);
}

TEST(DetailField, FactorIsNonNegativeQuantisedAndOneWithoutCover) {
    Image t = makeImage(4, 1, 0.5f);
    t.pixels = {0.9f, 0.1f, 0.6f, 0.7f};
    t.valid = {1, 1, 1, 0};
    const std::vector<float> base(4, 0.2f), synth{0.4f, 0.4f, 0.2f, 0.4f};
    DetailStats s;
    DetailField d = fitDetail(t, base, synth, &s);
    EXPECT_FLOAT_EQ(d.factor[0], quantiseDetail(3.5f));  // (0.9 - 0.2) / (0.4 - 0.2)
    EXPECT_EQ(d.factor[1], 0.0f);                        // darker than Ib: no cloud, never negative
    EXPECT_EQ(d.factor[2], 1.0f);                        // no cover: nothing to modulate
    EXPECT_EQ(d.factor[3], 1.0f);                        // masked
    EXPECT_EQ(s.covered, 2u);
    EXPECT_EQ(s.clamped, 1u);
    EXPECT_EQ(s.uncovered, 1u);
    EXPECT_EQ(quantiseDetail(100.0f), kDetailMaxFactor);
    EXPECT_NEAR(quantiseDetail(1.23456f), 1.23456f, kDetailStep / 2);
}

TEST(DetailField, LatticeColumnsCarryTheFactor) {
    CloudModel m = test::squareModel(24, 0.5f, {{{12, 12, 5}, 6, 0.3f}, {{8, 14, 4}, 4, 0.2f}});
    Lattice plain = buildDensityLattice(m, {});
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 3.0f);
    m.detail.factor.resize(24 * 24);
    for (float& f : m.detail.factor) f = quantiseDetail(u(rng));
    Lattice with = buildDensityLattice(m, {});
    ASSERT_EQ(with.values.size(), plain.values.size());
    const std::vector<WorldBall> balls = worldBalls(m);
    for (int k = 0; k < with.nz; k += 2)
        for (int j = 0; j < with.ny; ++j)
            for (int i = 0; i < with.nx; ++i) {
                const Vec3 p =
                    with.origin + Vec3{with.voxel.x * float(i), with.voxel.y * float(j), with.voxel.z * float(k)};
                const float want = exactDensity(m, balls, p);
                EXPECT_NEAR(with.values[with.index(i, j, k)], want, 1e-5f + 1e-4f * want);
                // Bilinear between pixel centres: node (i, j) of 1 km spacing sits on pixel corners.
                EXPECT_NEAR(with.values[with.index(i, j, k)],
                            plain.values[plain.index(i, j, k)] * detailAt(m, p.x, p.y), 1e-6f);
            }
}

TEST(ClearSky, ThinCloudAboveTheClearPeakIsCloud) {
    // Clear sky: a peak at 0.3 (sigma 0.01); thin cloud at 0.38; thick cloud at 0.8.
    Image img = makeImage(200, 100);
    std::mt19937 rng(9);
    std::normal_distribution<float> clear(0.3f, 0.01f), thin(0.38f, 0.01f), thick(0.8f, 0.05f);
    for (size_t i = 0; i < img.size(); ++i)
        img.pixels[i] = std::clamp(i % 4 == 0 ? thick(rng) : i % 4 == 1 ? thin(rng) : clear(rng), 0.0f, 1.0f);
    const ClearSky c = estimateClearSky(img);
    EXPECT_NEAR(c.mode, 0.3f, 0.01f);
    EXPECT_NEAR(c.floor, 0.3f - 2.33f * 0.01f, 0.006f);  // the 1st percentile of the clear half
    EXPECT_GT(c.threshold, 0.31f);
    EXPECT_LT(c.threshold, 0.36f);
    // Otsu splits thick from the rest and calls the thin cloud clear sky.
    EXPECT_GT(estimateThreshold(img), 0.45f);
}

}  // namespace
}  // namespace nephele
