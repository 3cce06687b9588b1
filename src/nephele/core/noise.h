// noise.h: 3D detail below the pixel (issue 15 item 3): noise erosion of the cloud density in the
// style of production cloud renderers (Schneider 2015, "The real-time volumetric cloudscapes of
// Horizon Zero Dawn": Perlin-Worley fBm), for close views. Beyond the paper.
//
// The density rho at p becomes rho * g, where g depends on a seeded, periodic Perlin-Worley
// field u(p) in [0, 1] (rank-transformed, so u is uniform), on how thin the cloud is at the
// noise's scale s (x = 1 - exp(-c rho s), the opacity of one noise cell) and on the amount a:
//
//     f = max(0, 1 - k u),  k = 2 a (1 - x),     g = f(u1) f(u2) / E_u[f]^2
//
// with u1 and u2 two independent readings of the field (two scales, so that it has no period),
// so thin cloud (x near 0) is eroded into wisps and billows while dense cloud (x near 1) keeps its
// density, and E_u[g] = 1 at every point: the erosion preserves the mean density, and with it the
// mean optical depth of every column (the satellite view) over areas larger than s. The expectation
// has a closed form for uniform u: E[f] = 1 - k/2 for k <= 1, 1/(2k) above.
//
// Tops turn cauliflower by a vertical warp of each column, z -> w(z) with w' > 0: the density at
// z is rho(w(z)) w'(z), which moves the tops up and down by a fraction of s and keeps every
// column's integral exactly (a change of variables).
//
// Detail below a pixel of the image is only seen where a pixel of the render is smaller than it:
// the amount fades out as the render's pixel footprint grows from s/2 to 1.5 s, so a satellite view
// at the image's resolution, whose pixels are larger than the noise, is unchanged.
#pragma once

#include "nephele/core/model.h"
#include "nephele/core/volume.h"
#include "nephele/util/simd.h"
#include "nephele/util/vec3.h"

#include <cstdint>
#include <vector>

namespace nephele {

class NoiseErosion {
public:
    // settings.amount in [0, 1], scale in km > 0; extinction c per km per unit density.
    NoiseErosion(const DetailNoise& settings, float scaleKm, float extinction);

    bool active() const { return amount_ > 0; }
    float scaleKm() const { return scale_; }
    // The amount left at a render pixel footprint of footprintKm (all of it below s/2, 0 above 1.5 s).
    float amountAt(float footprintKm) const;
    // The same for any amount and scale, for a caller deciding whether the noise is needed at all.
    static float fadedAmount(float amount, float scaleKm, float footprintKm);
    // The most the vertical warp moves density up or down, km.
    float maxWarpKm() const;
    // The largest ray step (km) where the noise is seen: half its scale.
    float stepKm() const { return 0.5f * scale_; }
    // rho times the erosion factor g at p for the amount a (amountAt of the footprint).
    float erode(float rho, Vec3 p, float a) const;
    // The vertical warp of column (p.x, p.y): the height w(p) whose base density appears at p,
    // and its slope dw/dz (> 0, so the column's integral is unchanged: rho(w) dw = rho(w(z)) w' dz).
    // v(p), the warp's reading of the field in [0, 1], in value.
    float warp(Vec3 p, float a, float& slope, float& value) const;
    // The density at p with the noise: the lattice's, warped vertically (cauliflower tops), then
    // eroded (wispy thin cloud). a: amountAt of the footprint.
    float density(const Lattice& rho, Vec3 p, float a) const;
    // The optical depth toward the sun that the noise adds (or, negative, removes) within one
    // scale s of p: c s times the noise's change of density at p + 0.5 s sun (the midpoint rule).
    // A lighting detail (the noise's own shadows), zero on average.
    float sunDepthOffset(const Lattice& rho, Vec3 p, Vec3 sun, float a) const;
    // The erosion factor g for thinness x = 1 - exp(-c rho s), uniform value u and amount a.
    static float factor(float x, float u, float a);
    // density and sunDepthOffset at four points at once (p = (x, y, z), one a lane, each with its
    // amount a > 0; the flat views' march). The same arithmetic in the same order, lane by lane,
    // but for the exponential (simd::exp, within 1.5e-7 of libm's): equal to the scalar ones
    // within float rounding. Where a lane's lookups could pass 2^30 tile nodes (points about
    // 3e8 nodes from the origin: beyond any model), or a coordinate is not finite, the four are
    // done one at a time by the scalar ones.
    simd::F density(const Lattice& rho, simd::F x, simd::F y, simd::F z, simd::F a) const;
    simd::F sunDepthOffset(const Lattice& rho, simd::F x, simd::F y, simd::F z, Vec3 sun, simd::F a) const;

private:
    simd::F erode(simd::F rho, simd::F x, simd::F y, simd::F z, simd::F a) const;
    // The erosion's strength k = 2 a (1 - x) for the thinness x of rho, and rho eroded at (x, y, z)
    // for k > 0: one point (float) or four (simd::F), the same code (noise.cpp).
    template <class T>
    T strength(T rho, T a) const;
    template <class T>
    T eroded(T rho, T x, T y, T z, T k) const;
    const float* tile_ = nullptr;             // noiseTile(seed): kTile^3 values of u, cached for the process
    float amount_, scale_, extinctionScale_;  // extinctionScale_ = c s
    float toTile_ = 0, warpToTile_ = 0;       // tile nodes per km at the erosion's and the warp's scale
};

// The tile of rank-transformed Perlin-Worley fBm for seed (n^3 values, periodic), made once per
// seed in a process and shared; public for tests.
const std::vector<float>& noiseTile(uint32_t seed, int& n);

}  // namespace nephele
