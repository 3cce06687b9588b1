// slab_factor.h: the exact-slab correction of the column model's multiple scattering
// (docs/light-check.md, "The exact-slab table"). The two-stream (Eddington) column is right in
// its fluxes but not in the angular shape of the light it sends toward the eye: toward the
// zenith a homogeneous slab's column terms must be multiplied by 0.86-0.93 under a 10 degree sun
// (too bright) and by 1.05-1.2 at 30-90 degrees (too dark) to be exact, and off the zenith the
// factor depends on the view's azimuth from the sun. The table holds, for the default optics
// (Henyey-Greenstein g = 0.8, albedo 1), the factor by which the column terms (the forward peak's
// light scattered by the smooth part and the column's diffuse source; not single scattering,
// which is exact) must be multiplied for one homogeneous slab's radiance toward the eye to be the
// Monte Carlo one (scripts/slab_mc.cpp, scripts/make_slab_table.py), over the sun's cosine, the
// slab's optical thickness, the view's cosine and its azimuth. Other optics, and views from
// below, get 1.
#pragma once

#include <array>
#include <vector>

namespace nephele {

// The table's thicknesses: tc = 2^l for l = kSlabLog2TcMin, ..., + kSlabTcCount - 1 (unscaled
// optical thickness).
inline constexpr int kSlabTcCount = 9;

// The factors along one ray (or one face): the table read at the ray's sun cosine, view cosine
// and azimuth, left over the slab's thickness, which changes from step to step.
struct SlabRow {
    std::array<float, kSlabTcCount> factor{1, 1, 1, 1, 1, 1, 1, 1, 1};
    // The factor for a slab of unscaled optical thickness tc, linear in log2 tc between the
    // table's, the end values beyond them.
    float at(float tc) const;
};

// Whether the table holds the factors for these optics (single-scattering albedo, the
// Henyey-Greenstein g): the default ones. Otherwise slabRow gives 1s.
bool slabTableApplies(float g, float albedo);

// The row for a slab lit at the sun's cosine mu0 (from its normal), seen from direction cosine
// mu (toward the eye, from the normal; <= 0: from below, factor 1; blended to 1 from mu = 0.15 to
// 0), cosPhi the cosine of the azimuth between the direction toward the eye and the sun's beam
// (1: the eye on the far side of the slab from the sun, looking toward it), both projected on the
// slab's plane. Linear in mu0, mu and the azimuth's angle; mu0 below the table's 0.05 takes 0.05's.
SlabRow slabRow(float mu0, float mu, float cosPhi);
// slabRow(mu0, mu, cosPhi).at(tc) at once, for a slab of its own at each point (a lit face):
// the 16 factors around it instead of a row.
float slabFactor(float mu0, float mu, float cosPhi, float tc);

// The whole table, for the browser viewer's shaders (viewer_export.cpp, viewer_globe.cpp): the
// optics it holds, its knots (the sun's cosines, the view's cosines; thicknesses 2^l from
// log2TcMin, azimuths 0 to 180 degrees in phiCount even steps) and the factors ordered as a 3D
// texture: x the thickness, y the view's cosine, z the sun's cosine times phiCount plus the
// azimuth, so that hardware interpolation over (x, y, the azimuth within a sun's cosine) is
// slabRow's.
struct SlabTable {
    float g = 0, albedo = 0;
    int log2TcMin = 0, tcCount = 0, phiCount = 0;
    std::vector<float> mu0, mu, factors;
};
SlabTable slabTable();

}  // namespace nephele
