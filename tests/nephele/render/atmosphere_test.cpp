#include "nephele/render/atmosphere.h"

#include <atomic>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

namespace nephele {
namespace {

TEST(Atmosphere, VerticalOpticalDepthMatchesTheClosedForm) {
    // Straight up, the exponential profiles integrate to beta H (1 - exp(-top / H)) and the
    // ozone tent to its area (half-width x 1).
    const Atmosphere& a = earthAtmosphere();
    const Vec3 tau = opticalDepthToTop(a, 0, 1, 20000);
    for (int c = 0; c < 3; ++c) {
        double rayleigh = a.rayleighScattering[c] * a.rayleighScaleKm * (1 - std::exp(-a.topKm / a.rayleighScaleKm));
        double mie = a.mieExtinction * a.mieScaleKm * (1 - std::exp(-a.topKm / a.mieScaleKm));
        double ozone = a.ozoneAbsorption[c] * a.ozoneHalfWidthKm;
        EXPECT_NEAR(tau[c], rayleigh + mie + ozone, 1e-4 * (rayleigh + mie + ozone)) << c;
    }
}

TEST(Atmosphere, TransmittanceTableMatchesNumericalIntegration) {
    const TransmittanceTable& table = earthTransmittance();
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> height(0, 50), mu(-0.05f, 1);
    int checked = 0;
    for (int n = 0; n < 300; ++n) {
        const float h = height(rng), m = mu(rng);
        const float horizon = -std::sqrt(1 - std::pow(6371.0f / (6371.0f + h), 2.0f));
        if (m < horizon + 0.02f) continue;  // the table blends across the Earth's shadow edge
        const Vec3 tau = opticalDepthToTop(earthAtmosphere(), h, m, 20000);
        const Vec3 t = table.at(h, m);
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(t[c], std::exp(-tau[c]), 0.01f * std::exp(-tau[c]) + 2e-4f) << h << " " << m;
        ++checked;
    }
    EXPECT_GT(checked, 200);
}

TEST(Atmosphere, TheTablesNodesAreSimpsonsRuleConverged) {
    // The table's integral at every node against 4,000 steps (converged: within 1e-8 of 20,000 on
    // these nodes; the closed form above checks the rule itself): within 1.2e-4 in transmittance
    // (measured: 9.0e-5 at most, a ray grazing the top through the ozone profile's corners; 64
    // steps give 2.95e-4 and fail, and so does the trapezoid rule with these 128). The step count
    // is rounded up to even for Simpson's pairs.
    const Atmosphere& a = earthAtmosphere();
    const TransmittanceTable& table = earthTransmittance();
    table.computeAll();
    std::atomic<int> checked{0}, outside{0};
    tbb::parallel_for(0, TransmittanceTable::kAltitudes, [&](int i) {
        for (int j = 0; j < TransmittanceTable::kDirections; ++j) {
            const float u = float(i) / float(TransmittanceTable::kAltitudes - 1), h = u * u * a.topKm;
            const float x = -1.0f + 2.0f * float(j) / float(TransmittanceTable::kDirections - 1), mu = x * std::abs(x);
            const Vec3 tau = opticalDepthToTop(a, h, mu, 4000);
            if (!std::isfinite(tau.x)) continue;
            const Vec3 node = table.node(i, j);
            for (int c = 0; c < 3; ++c) outside += std::abs(node[c] - std::exp(-tau[c])) > 1.2e-4f ? 1 : 0;
            ++checked;
        }
    });
    EXPECT_EQ(outside.load(), 0);
    EXPECT_GT(checked.load(), 30000);
    const Vec3 odd = opticalDepthToTop(a, 3, 0.2f, kTransmittanceSteps - 1),
               even = opticalDepthToTop(a, 3, 0.2f, kTransmittanceSteps);
    EXPECT_EQ(odd.x, even.x);
    EXPECT_EQ(odd.z, even.z);
}

TEST(Atmosphere, LowSunIsRedderThanHighSun) {
    const TransmittanceTable& table = earthTransmittance();
    const Vec3 zenith = table.at(0, 1), low = table.at(0, std::sin(5.0f * 3.14159265f / 180));
    EXPECT_GT(low.x / low.z, 3 * zenith.x / zenith.z);  // R/B ratio
    EXPECT_GT(zenith.z, 0.7f);                          // the overhead sun is nearly white
}

TEST(Atmosphere, TheSkyOverheadIsBluerThanTheSunAtTheHorizon) {
    const TransmittanceTable& table = earthTransmittance();
    const Vec3 ground{0, 0, 6371.0f}, up{0, 0, 1};
    const Vec3 sun = normalize(Vec3{1, 0, 1});  // 45 degrees up
    float t0 = 0, t1 = 0;
    ASSERT_TRUE(intersectSphere(ground, up, 6371.0f + 60, t0, t1));
    const AirLight sky = integrateAir(table, ground, up, 0, t1, sun, 256);
    EXPECT_GT(sky.radiance.z, 1.5f * sky.radiance.x);  // blue sky
    const Vec3 sunAtHorizon = table.at(0, 0.01f);
    EXPECT_GT(sky.radiance.z / sky.radiance.x, 4 * sunAtHorizon.z / sunAtHorizon.x);
    EXPECT_GT(sunAtHorizon.x, sunAtHorizon.z);  // the setting sun is red
}

TEST(Atmosphere, NoDirectSunlightOnTheNightSide) {
    const TransmittanceTable& table = earthTransmittance();
    // 120 degrees from the sub-solar point: the sun is 30 degrees below the horizon.
    for (float h : {0.0f, 2.0f, 10.0f, 20.0f}) {
        const Vec3 t = sunlightAt(table, h, std::cos(120.0f * 3.14159265f / 180));
        EXPECT_EQ(t.x + t.y + t.z, 0.0f) << h;
    }
    EXPECT_GT(sunlightAt(table, 0, 0.5f).x, 0.5f);
}

TEST(Atmosphere, PhaseFunctionsIntegrateToOne) {
    for (float g : {0.0f, 0.8f}) {
        double sum = 0;
        const int n = 20000;
        for (int i = 0; i < n; ++i) {
            double c = -1 + (i + 0.5) * 2.0 / n;
            sum += 2 * 3.14159265358979 * (g == 0 ? rayleighPhase(float(c)) : miePhase(float(c), g)) * 2.0 / n;
        }
        EXPECT_NEAR(sum, 1.0, 1e-3) << g;
    }
}

}  // namespace
}  // namespace nephele
