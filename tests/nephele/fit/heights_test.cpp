#include "nephele/fit/heights.h"

#include "nephele/fit/fit.h"
#include "nephele/io/image_io.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include <algorithm>
#include <numeric>

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(CloudTopHeights, ConstructedTemperatures) {
    PhysicalBand band{4, 1, {288.15, 255.65, 223.15, 150.0}, {1, 1, 1, 1}, "K", {}};
    InfraredOptions o;
    Image t = brightnessTemperatureC(band, "t.nc", o);
    EXPECT_NEAR(t.pixels[0], 15.0f, 1e-4);
    EXPECT_NEAR(t.pixels[1], -17.5f, 1e-4);
    o.surfaceC = 15.0;
    Image z = cloudTopHeightsKm(t, *o.surfaceC, o);
    EXPECT_NEAR(z.pixels[0], 0.0f, 1e-5);        // the surface itself
    EXPECT_NEAR(z.pixels[1], 32.5 / 6.5, 1e-4);  // 5 km
    EXPECT_NEAR(z.pixels[2], 65.0 / 6.5, 1e-4);  // 10 km
    EXPECT_NEAR(z.pixels[3], 16.0f, 1e-5);       // capped at the tropopause
    o.lapseRateKPerKm = 5.0;
    EXPECT_NEAR(cloudTopHeightsKm(t, 15.0, o).pixels[1], 6.5f, 1e-4);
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

TEST(CloudTopHeights, ColderTopsSitHigherOnTheGoesFile) {
    FitInputSpec spec;
    spec.image = "NETCDF:\"" + test::testData("real/goes16_abi_ir_bt_latlon_20200918_1950Z.nc") + "\":Infrared";
    spec.heights = HeightsMode::ir;
    spec.infrared.units = TemperatureUnit::celsius;
    FitInputs in = loadFitInputs(spec);
    ASSERT_TRUE(in.cloudTopsKm.has_value());
    FitOptions o;
    o.maxMetaballs = 600;
    FitResult r = fitMetaballs(in, o);
    ASSERT_GT(r.model.metaballs.size(), 100u);
    PhysicalBand band = loadPhysicalBand(spec.image);
    std::vector<double> temps, tops;
    for (const Metaball& m : r.model.metaballs) {
        double top = (m.center[2] + r.model.verticalScale * m.radius) * r.model.pixelSizeKm;
        EXPECT_GE(m.center[2], 0.0f);
        EXPECT_LE(top, 16.0 + 1e-3);
        size_t i = size_t(std::floor(m.center[1])) * 300 + size_t(std::floor(m.center[0]));
        if (m.center[2] > 0 && band.valid[i]) temps.push_back(band.values[i]), tops.push_back(top);
    }
    // Spearman rank correlation between temperature and top height: strongly negative.
    auto ranks = [](const std::vector<double>& v) {
        std::vector<size_t> idx(v.size());
        std::iota(idx.begin(), idx.end(), 0);
        std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
        std::vector<double> out(v.size());
        for (size_t k = 0; k < idx.size(); ++k) out[idx[k]] = double(k);
        return out;
    };
    std::vector<double> rt = ranks(temps), rz = ranks(tops);
    double n = double(rt.size()), mean = (n - 1) / 2, num = 0, dt = 0, dz = 0;
    for (size_t k = 0; k < rt.size(); ++k) {
        num += (rt[k] - mean) * (rz[k] - mean);
        dt += (rt[k] - mean) * (rt[k] - mean);
        dz += (rz[k] - mean) * (rz[k] - mean);
    }
    double rho = num / std::sqrt(dt * dz);
    std::printf("rank correlation of temperature and cloud-top height: %.3f over %zu metaballs\n", rho, rt.size());
    EXPECT_LT(rho, -0.8);
}

}  // namespace
}  // namespace nephele
