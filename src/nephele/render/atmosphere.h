// atmosphere.h: single scattering of sunlight by air molecules (Rayleigh) and aerosols (Mie) in
// a spherical atmosphere of exponential density, after Nishita, Sirai, Tadamura and Nakamae 1993
// ("Display of the Earth taking into account atmospheric scattering"), with the coefficients and
// the precomputed transmittance of Bruneton and Neyret 2008 / Bruneton 2017. See docs/globe.md.
#pragma once

#include "nephele/util/vec3.h"

#include <atomic>
#include <memory>
#include <mutex>
#include <vector>

namespace nephele {

// Coefficients per km at sea level for red, green, blue (680, 550, 440 nm), as in Bruneton 2017.
// The air's density profiles at one height, relative to the ground's: Rayleigh's and Mie's
// exponentials, and ozone's tent.
struct AirDensity {
    float rayleigh = 1, mie = 1, ozone = 0;
};

struct Atmosphere {
    Vec3 rayleighScattering{5.802e-3f, 13.558e-3f, 33.1e-3f};
    float rayleighScaleKm = 8.0f;
    float mieScattering = 3.996e-3f, mieExtinction = 4.440e-3f;
    float mieScaleKm = 1.2f, mieG = 0.8f;
    // Ozone absorbs (a tent of density 1 at 25 km falling to 0 at 10 and 40 km): the blue of twilight.
    Vec3 ozoneAbsorption{0.650e-3f, 1.881e-3f, 0.085e-3f};
    float ozoneCentreKm = 25.0f, ozoneHalfWidthKm = 15.0f;
    float groundRadiusKm = 6371.0f, topKm = 60.0f;

    Vec3 extinction(float heightKm) const;  // per km
    // The profiles at a height, and from them the extinction and the scattering (per km), for a
    // caller that needs several of them there.
    AirDensity density(float heightKm) const;
    Vec3 extinction(const AirDensity& d) const;
    Vec3 rayleigh(const AirDensity& d) const;  // scattering
    float mie(const AirDensity& d) const;      // scattering
};

const Atmosphere& earthAtmosphere();

// Phase functions (per steradian): Rayleigh 3/(16 pi) (1 + c^2); Mie by Cornette and Shanks 1992.
float rayleighPhase(float cosTheta);
float miePhase(float cosTheta, float g);

// Optical depth from altitude heightKm along cos(zenith) = mu to the top of the atmosphere, by
// Simpson's rule with `steps` steps (rounded up to even); infinite where the ray meets the
// ground. The reference the table is tested against (with 20,000 steps).
Vec3 opticalDepthToTop(const Atmosphere& atmosphere, float heightKm, float mu, int steps);

// The table's steps per entry: Simpson's rule with 128 steps is within 9.0e-5 of the
// transmittance of 20,000 steps at every node (the trapezoid rule with 256, used before: 6.9e-5;
// the worst node of both a ray grazing the top of the atmosphere through the ozone profile's
// corners), at half the cost.
inline constexpr int kTransmittanceSteps = 128;

// Transmittance to the top of the atmosphere, tabulated over altitude and mu (0 below the
// horizon: the Earth's shadow), read with bilinear interpolation. Each altitude row is computed
// the first time a lookup needs it (thread-safe): a flat view near the ground needs two rows of
// the 96, the globe all of them.
class TransmittanceTable {
public:
    explicit TransmittanceTable(const Atmosphere& atmosphere);
    Vec3 at(float heightKm, float mu) const;
    const Atmosphere& atmosphere() const { return atmosphere_; }
    // Computes every row now, in parallel (the globe reads them all): at() then reads the table
    // without asking each row whether it is done.
    void computeAll() const;

    // The table's nodes, for a consumer that interpolates them itself as at() does (the browser
    // viewer's globe): row i is the height u^2 topKm with u = i / (kAltitudes - 1), column j the
    // direction mu = x |x| with x = -1 + 2 j / (kDirections - 1).
    static constexpr int kAltitudes = 96, kDirections = 512;
    Vec3 node(int i, int j) const { return row(i)[j]; }

private:
    static constexpr int kH = kAltitudes, kMu = kDirections;
    const Vec3* row(int i) const;
    Atmosphere atmosphere_;
    mutable std::vector<Vec3> table_;
    std::unique_ptr<std::once_flag[]> rowDone_;
    mutable std::atomic<bool> complete_{false};  // every row done (computeAll)
};
const TransmittanceTable& earthTransmittance();

// Sunlight (a fraction per channel of the sunlight above the atmosphere) that reaches a point at
// heightKm with the sun at cos(zenith) = muSun. 0 on the night side.
inline Vec3 sunlightAt(const TransmittanceTable& table, float heightKm, float muSun) {
    return table.at(heightKm, muSun);
}

// Air light along the segment [t0, t1] of the ray origin + t dir (planet-centred km): the
// sunlight scattered once toward the origin (radiance per unit solar irradiance) and the
// transmittance of the segment.
struct AirLight {
    Vec3 radiance, transmittance{1, 1, 1};
};
AirLight integrateAir(const TransmittanceTable& table, Vec3 origin, Vec3 dir, float t0, float t1, Vec3 sun, int steps);

// Ray-sphere intersection (centre 0): the two distances along dir (unit); false if it misses.
bool intersectSphere(Vec3 origin, Vec3 dir, float radius, float& t0, float& t1);

}  // namespace nephele
