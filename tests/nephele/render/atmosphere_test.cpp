#include "nephele/render/atmosphere.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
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

// integrateAir takes its samples four at a time: it is the midpoint rule written one sample at a
// time (the code before 2026-12-25, here with Atmosphere's own functions) within float rounding
// and simd::exp's error (about 2e-7 on these rays, growing with the optical depth; bound 2e-6),
// for step counts that fill four lanes, leave some empty, or use one.
TEST(Atmosphere, AirIntegralIsTheMidpointRuleOneSampleAtATime) {
    const TransmittanceTable& table = earthTransmittance();
    const Atmosphere& a = table.atmosphere();
    auto reference = [&](Vec3 o, Vec3 d, float t0, float t1, Vec3 sun, int steps) {
        AirLight out;
        const float c = dot(d, sun), pr = rayleighPhase(c), pm = miePhase(c, a.mieG), dt = (t1 - t0) / float(steps);
        Vec3 depth{0, 0, 0};
        for (int i = 0; i < steps; ++i) {
            const Vec3 p = o + d * (t0 + (float(i) + 0.5f) * dt);
            const float r = length(p), h = r - a.groundRadiusKm;
            const AirDensity air = a.density(h);
            const Vec3 ext = a.extinction(air), half = depth + ext * (0.5f * dt);
            const Vec3 sunT = table.at(h, dot(p, sun) / r);
            const Vec3 scatter = a.rayleigh(air) * pr + Vec3{1, 1, 1} * (a.mie(air) * pm);
            const Vec3 T{std::exp(-half.x), std::exp(-half.y), std::exp(-half.z)};
            out.radiance =
                out.radiance + Vec3{T.x * sunT.x * scatter.x, T.y * sunT.y * scatter.y, T.z * sunT.z * scatter.z} * dt;
            depth = depth + ext * dt;
        }
        out.transmittance = {std::exp(-depth.x), std::exp(-depth.y), std::exp(-depth.z)};
        return out;
    };
    const Vec3 sun = normalize(Vec3{0.3f, -1, 0.4f});  // behind the eye: the day side
    const Vec3 eye{0, -42157.0f, 0};                   // geostationary, looking at the Earth and its limb
    double worst = 0;
    int groundRays = 0, limbRays = 0;
    // Three rays to the ground; two through the limb (passing 28 and 51 km above the ground).
    for (float aim : {0.0f, 0.1f, 0.14f, 0.1452f, 0.1458f})
        for (int steps : {1, 3, 4, 6, 7, 12, 13}) {
            const Vec3 d = normalize(Vec3{aim, 1, 0.05f});
            float t0 = 0, t1 = 0;
            ASSERT_TRUE(intersectSphere(eye, d, 6371.0f + 60, t0, t1)) << aim;
            float g0 = 0, g1 = 0;
            if (intersectSphere(eye, d, 6371.0f, g0, g1)) {
                t1 = g0;  // to the ground
                ++groundRays;
            } else {
                ++limbRays;
            }
            const AirLight got = integrateAir(table, eye, d, t0, t1, sun, steps);
            const AirLight want = reference(eye, d, t0, t1, sun, steps);
            for (int ch = 0; ch < 3; ++ch) {
                const float g = ch == 0 ? got.radiance.x : ch == 1 ? got.radiance.y : got.radiance.z;
                const float w = ch == 0 ? want.radiance.x : ch == 1 ? want.radiance.y : want.radiance.z;
                const float gt = ch == 0 ? got.transmittance.x : ch == 1 ? got.transmittance.y : got.transmittance.z;
                const float wt = ch == 0 ? want.transmittance.x : ch == 1 ? want.transmittance.y : want.transmittance.z;
                ASSERT_GT(w, 0.0f) << aim << " " << steps;
                worst = std::max({worst, std::abs(double(g) / w - 1), std::abs(double(gt) - wt)});
            }
        }
    EXPECT_EQ(groundRays, 3 * 7);
    EXPECT_EQ(limbRays, 2 * 7);
    EXPECT_LT(worst, 2e-6);
    std::printf("integrateAir against one sample at a time: worst relative difference %.2e\n", worst);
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
