#include "nephele/fit/heights.h"

#include "nephele/fit/fit.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/io/georef.h"
#include "nephele/io/image_io.h"
#include "nephele/io/png.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace nephele {
namespace {

TEST(CloudTopHeights, ConstructedTemperatures) {
    PhysicalBand band{4, 1, {288.15, 255.65, 223.15, 150.0}, {1, 1, 1, 1}, "K", {}};
    InfraredOptions o;
    Image t = brightnessTemperatureC(band, "t.nc", o);
    EXPECT_NEAR(t.pixels[0], 15.0f, 1e-4);
    EXPECT_NEAR(t.pixels[1], -17.5f, 1e-4);
    o.surfaceC = 15.0;
    const std::vector<float> cap{16.0f};  // one row
    Image z = cloudTopHeightsKm(t, *o.surfaceC, o, cap);
    EXPECT_NEAR(z.pixels[0], 0.0f, 1e-5);        // the surface itself
    EXPECT_NEAR(z.pixels[1], 32.5 / 6.5, 1e-4);  // 5 km
    EXPECT_NEAR(z.pixels[2], 65.0 / 6.5, 1e-4);  // 10 km
    EXPECT_NEAR(z.pixels[3], 16.0f, 1e-5);       // capped at the tropopause
    o.lapseRateKPerKm = 5.0;
    EXPECT_NEAR(cloudTopHeightsKm(t, 15.0, o, cap).pixels[1], 6.5f, 1e-4);
    // Cold = bright.
    Image i = intensityFromTemperature(t, o);
    EXPECT_LT(i.pixels[0], i.pixels[1]);
    EXPECT_NEAR(i.pixels[1], (40 + 17.5) / 130.0, 1e-5);
}

TEST(CloudTopHeights, UnitsAreNeverGuessed) {
    PhysicalBand band{1, 1, {-20}, {1}, "", {}};
    try {
        brightnessTemperatureC(band, "bt.nc", {});
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("bt.nc: states no temperature units"), std::string::npos);
    }
    InfraredOptions c;
    c.units = TemperatureUnit::celsius;
    EXPECT_FLOAT_EQ(brightnessTemperatureC(band, "bt.nc", c).pixels[0], -20.0f);
    PhysicalBand nan{1, 1, {0}, {0}, "K", {}};
    EXPECT_THROW(brightnessTemperatureC(nan, "nan.nc", {}), Error);  // all invalid
}

// Spearman rank correlation (ties broken by order: the temperatures are continuous).
double spearman(const std::vector<double>& a, const std::vector<double>& b) {
    auto ranks = [](const std::vector<double>& v) {
        std::vector<size_t> idx(v.size());
        std::iota(idx.begin(), idx.end(), 0);
        std::sort(idx.begin(), idx.end(), [&](size_t i, size_t j) { return v[i] < v[j]; });
        std::vector<double> out(v.size());
        for (size_t k = 0; k < idx.size(); ++k) out[idx[k]] = double(k);
        return out;
    };
    std::vector<double> ra = ranks(a), rb = ranks(b);
    double n = double(ra.size()), mean = (n - 1) / 2, num = 0, da = 0, db = 0;
    for (size_t k = 0; k < ra.size(); ++k) {
        num += (ra[k] - mean) * (rb[k] - mean);
        da += (ra[k] - mean) * (ra[k] - mean);
        db += (rb[k] - mean) * (rb[k] - mean);
    }
    return num / std::sqrt(da * db);
}

// One variable of a NetCDF file in the order the file stores it (GDAL's multidimensional API,
// which flips nothing), row-major, dims [row][column].
std::vector<double> storedVariable(const std::string& file, const std::string& var, size_t& rows, size_t& cols) {
    GDALAllRegister();
    std::unique_ptr<GDALDataset> ds(GDALDataset::Open(file.c_str(), GDAL_OF_MULTIDIM_RASTER));
    if (!ds) return {};
    auto array = ds->GetRootGroup()->OpenMDArray(var);
    if (!array || array->GetDimensionCount() != 2) return {};
    rows = size_t(array->GetDimensions()[0]->GetSize());
    cols = size_t(array->GetDimensions()[1]->GetSize());
    std::vector<double> v(rows * cols);
    const GUInt64 start[2] = {0, 0};
    const size_t count[2] = {rows, cols};
    if (!array->Read(start, count, nullptr, nullptr, GDALExtendedDataType::Create(GDT_Float64), v.data())) return {};
    return v;
}

// The goal of issue 15: with --heights ir, every FINAL metaball (moved by Gauss-Newton, added by
// refill) has its top at the cloud-top height of the brightness temperature under its centre,
// read from the file as it is stored (north first), not as GDAL's classic API flips it.
TEST(CloudTopHeights, ColderTopsSitHigherOnTheGoesFile) {
    const std::string file = test::testData("real/goes16_abi_ir_bt_latlon_20200918_1950Z.nc");
    size_t rows = 0, cols = 0, latRows = 0, latCols = 0;
    const std::vector<double> bt = storedVariable(file, "Infrared", rows, cols);
    const std::vector<double> lat = storedVariable(file, "latitude", latRows, latCols);
    ASSERT_EQ(rows, 300u);
    ASSERT_EQ(cols, 300u);
    ASSERT_EQ(lat.size(), bt.size());
    ASSERT_GT(lat[0], lat[299 * 300]);  // the file is stored north first

    FitInputSpec spec;
    spec.image = "NETCDF:\"" + file + "\":Infrared";
    spec.heights = HeightsMode::ir;
    spec.infrared.units = TemperatureUnit::celsius;
    FitInputs in = loadFitInputs(spec);
    ASSERT_TRUE(in.cloudTopsKm.has_value());
    // nephele's row 0 is the north, as the file stores it, and the cap follows the latitude.
    const std::vector<double> rowLat = imageRowLatitudes(spec.image);
    ASSERT_EQ(rowLat.size(), 300u);
    EXPECT_NEAR(rowLat.front(), 28.4, 0.2);
    EXPECT_NEAR(rowLat.back(), 1.6, 0.2);
    ASSERT_EQ(in.tropopauseKm.size(), 300u);
    EXPECT_NEAR(in.tropopauseKm.back(), 16.5, 1e-4);
    EXPECT_LT(in.tropopauseKm.front(), 16.0f);  // 28 degrees: past the subtropical break

    FitOptions o;
    o.maxMetaballs = 3000;
    FitResult r = fitMetaballs(in, o);
    ASSERT_GT(r.model.metaballs.size(), 2500u);
    std::vector<double> temps, tops;
    size_t matched = 0;
    for (const Metaball& m : r.model.metaballs) {
        const double top = (m.center[2] + r.model.verticalScale * m.radius) * r.model.pixelSizeKm;
        EXPECT_GE(m.center[2], 0.0f);
        // The row and column under the centre (Gauss-Newton may move a centre past the edge).
        const size_t y = size_t(std::clamp(int(std::floor(m.center[1])), 0, int(rows) - 1)),
                     x = size_t(std::clamp(int(std::floor(m.center[0])), 0, int(cols) - 1));
        EXPECT_LE(top, in.tropopauseKm[y] + 1e-3);
        const double t = bt[y * cols + x];
        if (!std::isfinite(t)) continue;
        temps.push_back(t);
        tops.push_back(top);
        // The top is the cloud top of the stored pixel (or above it, for a metaball on the ground).
        const double expected = std::clamp((in.surfaceTemperatureC - t) / 6.5, 0.0, double(in.tropopauseKm[y]));
        if (std::abs(top - expected) < 1e-3 || (m.center[2] == 0.0f && top > expected)) ++matched;
    }
    ASSERT_GT(temps.size(), 2500u);
    const double rho = spearman(temps, tops);
    std::printf("rank correlation of stored temperature and final top height: %.3f over %zu metaballs\n", rho,
                temps.size());
    EXPECT_LE(rho, -0.8);
    EXPECT_GE(double(matched), 0.99 * double(temps.size()));
}

TEST(Tropopause, ZonalClimatology) {
    EXPECT_DOUBLE_EQ(zonalTropopauseKm(0), 16.5);
    EXPECT_DOUBLE_EQ(zonalTropopauseKm(15), 16.5);
    EXPECT_DOUBLE_EQ(zonalTropopauseKm(-15), 16.5);  // symmetric
    EXPECT_DOUBLE_EQ(zonalTropopauseKm(60), 10.0);
    EXPECT_DOUBLE_EQ(zonalTropopauseKm(-90), 9.0);
    EXPECT_NEAR(zonalTropopauseKm(45), 11.5, 1e-9);  // linear between the table's rows
    for (int a = 1; a <= 90; ++a) EXPECT_LE(zonalTropopauseKm(a), zonalTropopauseKm(a - 1));
    EXPECT_GT(zonalTropopauseKm(20) - zonalTropopauseKm(40), 4.0);  // the subtropical break

    std::string source;
    TropopauseOptions o;
    const std::vector<double> lat{60, 20};
    std::vector<float> rows = tropopauseByRow(o, lat, 2, source);
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_FLOAT_EQ(rows[0], 10.0f);
    EXPECT_FLOAT_EQ(rows[1], 16.5f);
    EXPECT_NE(source.find("Seidel"), std::string::npos);
    rows = tropopauseByRow(o, {}, 3, source);  // no latitude
    EXPECT_EQ(rows, std::vector<float>(3, float(kDefaultTropopauseKm)));
    o.km = 12;
    EXPECT_EQ(tropopauseByRow(o, lat, 2, source), std::vector<float>(2, 12.0f));  // the flag wins
    o.cap = false;
    EXPECT_TRUE(tropopauseByRow(o, lat, 2, source).empty());
    o = {};
    o.km = -1;
    EXPECT_THROW(tropopauseByRow(o, lat, 2, source), Error);
}

// Sect. 3.2 stacks without bound; nephele keeps the stacking but caps the tops. On the bundled
// Irma frame (overlays masked, 8 km pixels as the demo fits it) the paper's stacking puts tops
// far above the tropopause; the cap keeps every top at it, and the image (Eq. 6 integrates each
// column, so heights do not enter it) is the same.
TEST(Tropopause, StackingIsBoundedOnIrma) {
    const std::string frame = test::sample("irma_goes13_ir_20170907_1215Z.png");
    test::TempDir dir;
    const std::string mask = dir.file("mask.png");
    writePng(mask, makeOverlayMask({frame}, noaaSectorOverlays()));
    FitInputSpec spec;
    spec.image = frame;
    spec.mask = mask;
    spec.pixelSizeKm = 8.0;
    FitOptions o;
    o.maxMetaballs = 3000;
    for (FitMethod method : {FitMethod::refined, FitMethod::paper}) {
        o.method = method;
        FitInputs capped = loadFitInputs(spec);
        ASSERT_EQ(capped.tropopauseKm, std::vector<float>(size_t(capped.target.height), 16.5f));  // PNG: no latitude
        FitInputSpec pure = spec;
        pure.tropopause.cap = false;
        FitInputs unbounded = loadFitInputs(pure);
        EXPECT_TRUE(unbounded.tropopauseKm.empty());
        FitResult a = fitMetaballs(capped, o), b = fitMetaballs(unbounded, o);
        static constexpr double ps[] = {50, 99, 100};
        const std::vector<double> ta = topHeightPercentilesKm(a.model, ps), tb = topHeightPercentilesKm(b.model, ps);
        std::printf("%s: tops p50/p99/max %.1f/%.1f/%.1f km capped, %.1f/%.1f/%.1f km unbounded\n", toString(method),
                    ta[0], ta[1], ta[2], tb[0], tb[1], tb[2]);
        EXPECT_GT(tb[2], 20.0);  // the paper's stacking overshoots the tropopause
        EXPECT_LE(ta[2], 16.5 + 1e-3);
        EXPECT_GT(ta[2], 15.0);  // still stacked up to it
        for (const Metaball& m : a.model.metaballs) EXPECT_GE(m.center[2], 0.0f);
        EXPECT_EQ(a.model.metaballs.size(), b.model.metaballs.size());
        EXPECT_NEAR(a.error.psnrDb, b.error.psnrDb, 1e-9);
        const nlohmann::json report = fitReport(a, capped);
        EXPECT_DOUBLE_EQ(report["heights"]["tops_km"]["max"].get<double>(), ta[2]);
        EXPECT_NE(report["heights"]["tropopause"].get<std::string>().find("16.5"), std::string::npos);
    }
}

}  // namespace
}  // namespace nephele
