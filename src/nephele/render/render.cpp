#include "nephele/render/render.h"

#include "nephele/core/noise.h"

#include "nephele/render/globe.h"
#include "nephele/render/shading.h"
#include "nephele/util/error.h"
#include "nephele/util/simd.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <numbers>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;

struct GroundSampler {
    const RgbImage& image;
    float widthKm, heightKm;
    Vec3 mean;

    Vec3 at(float x, float y) const {
        if (image.width == 0 || x < 0 || y < 0 || x >= widthKm || y >= heightKm) return mean;
        return sampleRgb(image, bilinearTaps(image.width, image.height, x / widthKm * float(image.width) - 0.5f,
                                             y / heightKm * float(image.height) - 0.5f, false));
    }
};

struct Scene {
    const Lattice& rho;
    const SunDepth* tau;    // null: the sun is below the horizon
    const Lattice* column;  // each column's vertical optical depth (multiple scattering by columns; one level); or null
    const Lattice*
        up;  // the optical depth straight up from each point (the columns' lit face, SunFrame::face); or null
    const ColumnScattering* ms;
    bool slab;       // the exact-slab factors apply to ms's optics (slab_factor.h)
    SunFrame frame;  // the sun against the vertical (SunFrame::face)
    const MacroGrid& macro;
    const GroundSampler& ground;
    Vec3 sun;
    float extinction, albedo, g, ambient, stepVoxels;
    int octaves;
    Vec3 sunColour;  // sunlight through the air (sunlightColour)
    Vec3 skyColour;  // the sky light's colour and share (skylightColour)
    // Noise erosion below the pixel, or null; a render pixel's footprint at ray parameter t is
    // footprint0 + footprintPerKm * t (km).
    const NoiseErosion* noise;
    float footprint0, footprintPerKm;
};

// The march's longest step in optical depth at the largest density of the cell's nodes, where
// the ray enters the cloud (docs/rendering.md, "Acceleration" 7).
constexpr float kStepDepth = 0.2f;
// The optical depth straight up (SunFrame::face) is kept on every kUpStride-th node horizontally.
constexpr int kUpStride = 2;

// A number in [0, 1) from the bits of the ray's direction.
float rayJitter(const Ray& r) {
    uint32_t h = 2166136261U;
    for (float v : {r.dir.x, r.dir.y, r.dir.z}) {
        uint32_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        h = (h ^ bits) * 16777619U;
        h ^= h >> 15;
    }
    h *= 0x2c1b3c6dU;
    h ^= h >> 12;
    return float(h >> 8) / 16777216.0f;
}

// Each block of the macro grid takes the largest maximum of the `blocks` blocks above and below
// it: the noise's vertical warp moves density up and down by up to that much.
void dilateVertically(MacroGrid& g, int blocks) {
    if (blocks <= 0) return;
    const MacroGrid in = g;
    for (int k = 0; k < g.bz; ++k)
        for (int j = 0; j < g.by; ++j)
            for (int i = 0; i < g.bx; ++i) {
                float m = 0;
                for (int d = std::max(0, k - blocks); d <= std::min(g.bz - 1, k + blocks); ++d)
                    m = std::max(m, in.at(i, j, d));
                g.maxValue[(size_t(k) * size_t(g.by) + size_t(j)) * size_t(g.bx) + size_t(i)] = m;
            }
}

// Each column's optical depth from the ground to the top of rho, c times the trapezoid sum of its
// nodes (what buildSunDepth gives on its ground level for an overhead sun), on one level of rho's
// horizontal nodes and a row and a column of zeros beyond them.
Lattice columnOpticalDepth(const Lattice& rho, float extinction) {
    Lattice out;
    out.nx = rho.nx + 1;
    out.ny = rho.ny + 1;
    out.nz = 1;
    out.origin = {rho.origin.x, rho.origin.y, 0.0f};
    out.voxel = rho.voxel;
    out.values.resize(size_t(out.nx) * size_t(out.ny));
    const double scale = 0.5 * double(extinction) * double(rho.voxel.z);
    tbb::parallel_for(0, rho.ny, [&](int j) {
        std::vector<double> sum(size_t(rho.nx), 0.0);
        for (int k = rho.nz - 1; k > 0; --k) {
            const float* upper = rho.values.data() + rho.index(0, j, k);
            const float* lower = rho.values.data() + rho.index(0, j, k - 1);
            for (int i = 0; i < rho.nx; ++i) sum[size_t(i)] += double(upper[i] + lower[i]);
        }
        float* dst = out.values.data() + out.index(0, j, 0);
        for (int i = 0; i < rho.nx; ++i) dst[i] = float(scale * sum[size_t(i)]);
    });
    return out;
}

// Parametric interval of the ray inside the box [lo, hi]; false if it misses.
bool clipToBox(const Ray& r, Vec3 lo, Vec3 hi, float& t0, float& t1) {
    t0 = 0;
    t1 = INFINITY;
    for (int a = 0; a < 3; ++a) {
        float o = r.origin[a], d = r.dir[a];
        if (std::abs(d) < 1e-12f) {
            if (o < lo[a] || o > hi[a]) return false;
            continue;
        }
        float ta = (lo[a] - o) / d, tb = (hi[a] - o) / d;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return t0 < t1;
}

// The march's samples in cloud, shaded kBatch at a time.
constexpr int kBatch = 2 * simd::kLanes;
struct Pending {
    int count = 0;
    std::array<float, kBatch> density{}, h{}, tauSun{}, column{};  // column: the vertical column's optical depth
    std::array<float, kBatch> t{};                                 // the ray's parameter at the sample
};

// A lattice's node coordinates along a ray, a + b t on each axis: (p - origin) / voxel without a
// division a sample.
struct NodeLine {
    Vec3 a, b;
    Vec3 at(float t) const { return a + b * t; }
};
NodeLine nodeLine(const Lattice& l, Vec3 origin, Vec3 dir) {
    return {
        {(origin.x - l.origin.x) / l.voxel.x, (origin.y - l.origin.y) / l.voxel.y, (origin.z - l.origin.z) / l.voxel.z},
        {dir.x / l.voxel.x, dir.y / l.voxel.y, dir.z / l.voxel.z}};
}
// The same for the sun's sheared lattice (SunDepth::at): its x, y are the ground point of the
// sun ray through p.
NodeLine nodeLine(const SunDepth& d, Vec3 origin, Vec3 dir) {
    return nodeLine(d.sheared, {origin.x - origin.z * d.shearX, origin.y - origin.z * d.shearY, origin.z},
                    {dir.x - dir.z * d.shearX, dir.y - dir.z * d.shearY, dir.z});
}

// A ray as the default light's batches see it: its origin and direction, the direction toward
// the eye's cosines with the vertical (mu), the horizontal toward the sun and the sun
// (SunFrame::face), and the exact-slab factors of its slabs lit through their tops.
struct ColumnRay {
    const Ray& ray;
    float mu, eyeToward, eyeSun;
    const SlabRow& slab;
    NodeLine upNodes;  // the depth-up lattice's node coordinates along the ray (with faces)
};

// A sample's slab for the column light: the sun's and the eye's cosines from its normal, and its
// exact-slab factor. Lit through the top (the sun's cosine mu0, the eye's r.mu) or, with faces
// (s.up), through the face SunFrame::face finds from the depth straight up at the ray's
// parameter t; tauSun the optical depth toward the sun, column the vertical column's.
struct SampleSlab {
    float mu0, muEye, factor;
};
SampleSlab sampleSlab(const Scene& s, const ColumnRay& r, float mu0, float tauSun, float column, float t) {
    SampleSlab out{mu0, r.mu, 1.0f};
    bool tilted = false;
    float cosPhi = 1;
    // Lit by a side only where the depth up could exceed mu0 tauSun: it is at most the whole
    // column's.
    if (s.up && column > mu0 * tauSun) {
        const Vec3 f = r.upNodes.at(t);
        const LitFace face = s.frame.face(r.mu, r.eyeToward, r.eyeSun, s.up->sampleNodes(f.x, f.y, f.z), tauSun);
        out.mu0 = std::clamp(face.mu0, 1e-3f, 1.0f);  // ColumnScattering::setSun's clamp
        out.muEye = face.muEye;
        tilted = face.tilted;
        cosPhi = face.cosPhi;
    }
    if (s.slab) {
        const float tc = std::max(out.mu0 * tauSun, column);  // the slab's thickness, unscaled
        out.factor = tilted ? slabFactor(out.mu0, out.muEye, cosPhi, tc) : r.slab.at(tc);
    }
    return out;
}

// The default light of the pending samples, simd::kLanes at a time (columnLight, shading.h: as
// shade's scalar path, there line by line with the reasons); then the sums along the ray in
// order. Each sample's slab first (sampleSlab).
// phaseSingle: the phase function toward the eye, pSmooth the smooth part's, skyIn the sky's
// radiance.
void shadeColumns(const Scene& s, const ColumnScattering& ms, const ColumnRay& r, float phaseSingle, float pSmooth,
                  float skyIn, Pending& p, Vec3& L, float& T, float& Ts) {
    using simd::F;
    const int lanes = (p.count + simd::kLanes - 1) / simd::kLanes * simd::kLanes;
    for (int i = p.count; i < lanes; ++i)
        p.density[size_t(i)] = p.h[size_t(i)] = p.tauSun[size_t(i)] = p.column[size_t(i)] = 0;
    const float cSingle = kSunIrradiance * phaseSingle * s.albedo, cPeak = kSunIrradiance * ms.albedo * pSmooth;
    std::array<float, kBatch> emitted, dT, dTs, factor, sunMu, eyeMu;
    for (size_t i = 0; i < size_t(lanes); ++i) {
        // The lanes past the batch's samples: their light is multiplied by 0.
        const SampleSlab here = i < size_t(p.count) ? sampleSlab(s, r, ms.mu0, p.tauSun[i], p.column[i], p.t[i])
                                                    : SampleSlab{ms.mu0, r.mu, 1.0f};
        sunMu[i] = here.mu0;
        eyeMu[i] = here.muEye;
        factor[i] = here.factor;
    }
    for (int i = 0; i < lanes; i += simd::kLanes) {
        const size_t at = size_t(i);
        F stepT, stepTs;
        simd::store(&emitted[at],
                    columnLight(ms, s.extinction * simd::load(&p.density[at]) * simd::load(&p.h[at]),
                                simd::load(&p.tauSun[at]), simd::load(&p.column[at]), simd::load(&sunMu[at]),
                                simd::load(&eyeMu[at]), simd::load(&factor[at]), cSingle, cPeak, stepT, stepTs));
        simd::store(&dT[at], stepT);
        simd::store(&dTs[at], stepTs);
    }
    for (size_t i = 0; i < size_t(p.count); ++i) {
        L = L + s.sunColour * (Ts * emitted[i]) + s.skyColour * (skyIn * (T * (1.0f - dT[i]) * s.albedo));
        T *= dT[i];
        Ts *= dTs[i];
    }
}

// One ray. Compiled twice, with and without the noise (kNoise, s.noise set or not): the march
// without it keeps its registers for the lattices' reads.
template <bool kNoise>
Vec3 shade(const Scene& s, const Ray& ray) {
    Vec3 L{0, 0, 0};
    float T = 1.0f;
    float Ts = 1.0f;  // transmittance toward the eye at delta-scaled optical depth (multiple scattering by columns)
    const Lattice& rho = s.rho;
    // Where the ray meets the ground (z = 0).
    float tGround = ray.dir.z < 0 && ray.origin.z >= 0 ? -ray.origin.z / ray.dir.z : INFINITY;

    // Eq. 4 along the ray through the cloud volume, with the phase weights of the octaves
    // (constant along a ray for a directional sun).
    float t0, t1;
    if (clipToBox(ray, rho.origin, rho.upper(), t0, t1)) {
        t1 = std::min(t1, tGround);
        const float cosTheta = dot(s.sun, ray.dir);
        const Octaves octaves(cosTheta, s.g, s.column ? 1 : s.octaves);
        // Multiple scattering by columns: the smooth part's phase for the light that has been
        // scattered only into the forward peak, and the view direction's cosine (upward).
        const float pSmooth = s.ms ? phaseHG(cosTheta, s.ms->g) : 0.0f, mu = -ray.dir.z;
        // The columns' slab at each point: its sun is set there (SunFrame::face), for this
        // ray's direction toward the eye.
        std::optional<ColumnScattering> ms;
        if (s.ms) ms = *s.ms;
        const Vec3 toEye = -ray.dir;
        const float eyeUp = toEye.z, eyeToward = dot(toEye, s.frame.toward), eyeSun = dot(toEye, s.sun);
        // The exact-slab factors of the ray's slabs lit through their tops (slab_factor.h); a
        // face's own below.
        const SlabRow slab = s.slab ? slabRow(s.ms->mu0, mu, s.frame.cosAzimuthFromBeam(eyeUp, eyeToward)) : SlabRow{};
        const float skyIn = s.ambient * kSunIrradiance / kPi;  // isotropic sky radiance
        // The march walks the lattice's cells along the ray (Amanatides and Woo 1987) and samples
        // each cell's piece of the ray at the midpoints of equal steps: no cell is skipped or
        // sampled twice by chance, so thin (one-node) features come out as well as thick ones,
        // and a step never straddles a node, where the trilinear density bends. The steps are
        // no longer than stepVoxels lattice spacings along the ray's dominant axis, than the
        // noise's step, and than an optical depth of kStepDepth / sqrt(Ts) at the largest density
        // of the cell's nodes: the midpoint rule's error in a step grows as its optical depth
        // squared, and what the step adds is seen through Ts. So dense cloud near the ray's
        // entry, where the light changes fast, is sampled finely, deep or thin cloud once a cell,
        // and cells whose nodes are all 0 are passed without a sample (unless the noise is on
        // there: its vertical warp moves density in).
        const float unit = 1.0f / std::max({std::abs(ray.dir.x) / rho.voxel.x, std::abs(ray.dir.y) / rho.voxel.y,
                                            std::abs(ray.dir.z) / rho.voxel.z});
        const float dt = s.stepVoxels * unit;
        const int cells[3] = {rho.nx - 1, rho.ny - 1, rho.nz - 1};
        const float cellX = rho.voxel.x * MacroGrid::kBlock, cellY = rho.voxel.y * MacroGrid::kBlock,
                    cellZ = rho.voxel.z * MacroGrid::kBlock;
        // The camera can be thousands of km away: keep the ray parameter in double so that
        // small steps still advance it.
        double t = t0;
        // With the noise, the samples sit at a fraction of their step that varies from ray to ray
        // (a hash of its direction: deterministic), so that they do not band across the image.
        const double jitter = s.noise ? double(rayJitter(ray)) : 0.5;
        // The walk's state: the cell, the ray parameter at its next face on each axis, and the
        // parameter's change from face to face.
        int cell[3] = {0, 0, 0}, dir[3] = {0, 0, 0};
        double faceT[3] = {INFINITY, INFINITY, INFINITY}, faceStep[3] = {INFINITY, INFINITY, INFINITY};
        // Starts the walk at parameter tt, which lies in the box (t0 from clipToBox, or a point
        // before t1 after a skip). The point itself can round to a little outside it (a camera
        // thousands of km away): its cell is clamped into the lattice.
        auto enter = [&](double tt) {
            const Vec3 p = ray.origin + ray.dir * float(tt);
            for (int a = 0; a < 3; ++a) {
                const float f = (p[a] - rho.origin[a]) / rho.voxel[a];
                cell[a] = f > 0 ? std::min(int(f), cells[a] - 1) : 0;
                const float d = ray.dir[a];
                if (std::abs(d) < 1e-12f) {
                    dir[a] = 0;
                    faceT[a] = faceStep[a] = INFINITY;
                    continue;
                }
                dir[a] = d > 0 ? 1 : -1;
                const float face = rho.origin[a] + rho.voxel[a] * float(cell[a] + (d > 0 ? 1 : 0));
                faceT[a] = std::max(tt, tt + double((face - p[a]) / d));
                faceStep[a] = double(rho.voxel[a] / std::abs(d));
            }
        };
        enter(t);
        // The samples in cloud of the default light wait in `pending` and are shaded kBatch at
        // a time, four at once (flush, shadeColumns); the march's termination and its steps'
        // depth then read T and Ts as of the last flush, at most kBatch - 1 samples behind
        // (kBatch + simd::kLanes - 2 with the noise, whose samples also wait in fours): the
        // steps come out finer, never coarser, and what a batch adds past T < 1e-4 is below
        // that. The other lights shade each sample as it is taken (a batch of one), so their
        // steps and their stop are those of the unbatched march.
        Pending pending;
        // The lattices' node coordinates along the ray.
        const NodeLine rhoNodes = nodeLine(rho, ray.origin, ray.dir);
        const NodeLine sunNodes = s.tau ? nodeLine(*s.tau, ray.origin, ray.dir) : NodeLine{};
        const NodeLine columnNodes = s.column ? nodeLine(*s.column, ray.origin, ray.dir) : NodeLine{};
        const bool batched = s.column && s.tau && ms->albedo > kConservativeAlbedo;
        const ColumnRay columnRay{ray,    mu,   eyeToward,
                                  eyeSun, slab, s.up ? nodeLine(*s.up, ray.origin, ray.dir) : NodeLine{}};
        auto flush = [&] {
            if (batched) {
                shadeColumns(s, *ms, columnRay, octaves.weight[0], pSmooth, skyIn, pending, L, T, Ts);
                pending.count = 0;
                return;
            }
            for (int i = 0; i < pending.count; ++i) {
                const float density = pending.density[i], h = pending.h[i], tauSun = pending.tauSun[i];
                const float sigma = s.extinction * density;
                // In-scattered light J: sunlight through the optical depth toward the sun (Eq. 5),
                // one term per octave, plus sky light.
                const float dT = std::exp(-sigma * h);
                const float scattered = T * (1.0f - dT) * s.albedo;
                if (s.column && s.tau) {
                    // Single scattering exactly, then the light of the forward peak scattered
                    // once by the smooth part, and the diffuse field of the column
                    // (ColumnScattering), all seen through the delta-scaled optical depth toward
                    // the eye.
                    const float sunT = std::exp(-tauSun);
                    const float k = s.ms->scale;
                    const float dTs = std::exp(-k * sigma * h);
                    const float beam = std::exp(-k * tauSun);  // the delta-scaled direct beam
                    const float Jss = kSunIrradiance * octaves.weight[0] * sunT * s.albedo;
                    const float Jpeak = kSunIrradiance * s.ms->albedo * pSmooth * (beam - sunT);
                    // The slab is the vertical column through the point (at least as thick as
                    // the point's depth), the point at the depth mu0 k tauSun where the slab's
                    // direct beam is the 3D one toward the sun (as in the tilted column
                    // approximation), mu0 that of the face the sunlight comes in by
                    // (SunFrame::face: the top, or a sunlit side).
                    const SampleSlab here =
                        sampleSlab(s, columnRay, s.ms->mu0, tauSun, pending.column[i], pending.t[i]);
                    if (here.mu0 != ms->mu0) ms->setSun(here.mu0);
                    const float tCol = here.mu0 * k * tauSun;
                    const float tcCol = std::max(tCol, k * pending.column[i]);
                    const float Jdiffuse = ms->diffuseSource(tCol, tcCol, here.muEye, beam) * (kSunIrradiance / kPi);
                    L = L + s.sunColour * (Ts * ((1.0f - dT) * Jss + (1.0f - dTs) * here.factor * (Jpeak + Jdiffuse))) +
                        s.skyColour * (skyIn * scattered);
                    T *= dT;
                    Ts *= dTs;
                    continue;
                }
                const float J = s.tau ? octaves.inScattered(std::exp(-tauSun)) * kSunIrradiance : 0.0f;
                L = L + s.sunColour * (J * scattered) + s.skyColour * (skyIn * scattered);
                T *= dT;
                Ts = T;
            }
            pending.count = 0;
        };
        // A sample taken: into the batch if in cloud, tauNoise the noise's own shadow.
        auto add = [&](float tm, float h, float density, float tauNoise) {
            if (density <= 0) return;
            const size_t i = size_t(pending.count++);
            pending.density[i] = density;
            pending.h[i] = h;
            if (s.tau) {
                const Vec3 f = sunNodes.at(tm);
                pending.tauSun[i] = std::max(0.0f, s.tau->sheared.sampleNodes(f.x, f.y, f.z) + tauNoise);
            }
            if (s.column) {
                const Vec3 f = columnNodes.at(tm);
                pending.column[i] = s.column->sampleLevelNodes(f.x, f.y, 0);
            }
            pending.t[i] = tm;
            if (pending.count == kBatch || !batched) flush();
        };
        // With the noise and the default light, the samples wait in `noisy` for their density
        // and the noise's shadow, four at a time (NoiseErosion's simd::F overloads); then they
        // are added in order. Padding lanes repeat the first sample and are dropped.
        struct {
            int count = 0;
            std::array<float, simd::kLanes> t{}, h{}, erosion{};
        } noisy;
        auto addNoisy = [&] {
            if (noisy.count == 0) return;
            for (size_t i = size_t(noisy.count); i < size_t(simd::kLanes); ++i) {
                noisy.t[i] = noisy.t[0];
                noisy.erosion[i] = noisy.erosion[0];
            }
            simd::F x, y, z;
            for (size_t i = 0; i < size_t(simd::kLanes); ++i) {
                const Vec3 mid = ray.origin + ray.dir * noisy.t[i];
                x[i] = mid.x;
                y[i] = mid.y;
                z[i] = mid.z;
            }
            const simd::F a = simd::load(noisy.erosion.data());
            const simd::F density = s.noise->density(rho, x, y, z, a);
            bool any = false;  // the shadow is only needed in cloud
            for (size_t i = 0; i < size_t(noisy.count); ++i) any = any || density[i] > 0;
            const simd::F tauNoise = s.tau && any ? s.noise->sunDepthOffset(rho, x, y, z, s.sun, a) : simd::splat(0.0f);
            for (size_t i = 0; i < size_t(noisy.count); ++i) add(noisy.t[i], noisy.h[i], density[i], tauNoise[i]);
            noisy.count = 0;
        };
        bool inside = true;  // false once the walk leaves the lattice's cells
        while (inside && t < t1 && (T > 1e-4f || Ts > 1e-4f)) {
            // Skip blocks of the macro grid that hold no density.
            const int bi = cell[0] / MacroGrid::kBlock, bj = cell[1] / MacroGrid::kBlock,
                      bk = cell[2] / MacroGrid::kBlock;
            if (s.macro.at(bi, bj, bk) <= 0) {
                const Vec3 p = ray.origin + ray.dir * float(t);
                float exit = INFINITY;
                const float lo[3] = {rho.origin.x + cellX * float(bi), rho.origin.y + cellY * float(bj),
                                     rho.origin.z + cellZ * float(bk)};
                const float size[3] = {cellX, cellY, cellZ};
                for (int ax = 0; ax < 3; ++ax) {
                    float d = ray.dir[ax];
                    if (d > 1e-12f) exit = std::min(exit, (lo[ax] + size[ax] - p[ax]) / d);
                    else if (d < -1e-12f) exit = std::min(exit, (lo[ax] - p[ax]) / d);
                }
                t += double(std::max(exit, 0.0f)) + 1e-3 * double(unit);  // exit >= 0: p lies in this block
                enter(t);
                continue;
            }
            // The largest density of this cell's nodes (the trilinear density inside lies below it).
            const float* v = rho.values.data() + rho.index(cell[0], cell[1], cell[2]);
            const size_t sy = size_t(rho.nx), sz = size_t(rho.nx) * size_t(rho.ny);
            const float cellMax =
                std::max({v[0], v[1], v[sy], v[sy + 1], v[sz], v[sz + 1], v[sz + sy], v[sz + sy + 1]});
            // This cell's piece of the ray, and the walk's next cell.
            int axis = faceT[0] <= faceT[1] ? 0 : 1;
            if (faceT[2] < faceT[axis]) axis = 2;
            const double tEnd = std::min(faceT[axis], double(t1));
            cell[axis] += dir[axis];
            faceT[axis] += faceStep[axis];
            inside = cell[axis] >= 0 && cell[axis] < cells[axis];
            // Noise erosion where the render's pixels are finer than the noise (core/noise.h),
            // with steps that resolve it.
            const float erosion =
                kNoise && s.noise ? s.noise->amountAt(s.footprint0 + s.footprintPerKm * float(t)) : 0.0f;
            // Nothing in this cell (where the noise is on, its warp can move density in).
            if (cellMax <= 0 && !(erosion > 0)) {
                t = tEnd;
                continue;
            }
            float hMax = std::min(dt, kStepDepth / (s.extinction * cellMax * std::sqrt(std::max(Ts, 1e-4f))));
            if (erosion > 0) hMax = std::min(hMax, s.noise->stepKm());
            const double length = tEnd - t;
            const int steps = length > double(hMax) ? int(std::ceil(length / double(hMax) - 1e-6)) : 1;
            const float h = float(length / steps);
            for (int n = 0; n < steps && length > 0 && (T > 1e-4f || Ts > 1e-4f); ++n) {
                const float tm = float(t + (double(n) + jitter) * double(h));  // the step's midpoint
                if (erosion > 0 && batched) {
                    // The noise four samples at once (noisy, addNoisy).
                    const size_t i = size_t(noisy.count++);
                    noisy.t[i] = tm;
                    noisy.h[i] = h;
                    noisy.erosion[i] = erosion;
                    if (noisy.count == simd::kLanes) addNoisy();
                    continue;
                }
                if (kNoise && noisy.count > 0) addNoisy();  // the noisy samples before, in order along the ray
                float density, tauNoise = 0;
                if (erosion > 0) {
                    const Vec3 mid = ray.origin + ray.dir * tm;
                    density = s.noise->density(rho, mid, erosion);
                    // The noise's own shadow toward the sun.
                    if (density > 0 && s.tau) tauNoise = s.noise->sunDepthOffset(rho, mid, s.sun, erosion);
                } else {
                    const Vec3 f = rhoNodes.at(tm);
                    density = rho.sampleNodes(f.x, f.y, f.z);
                }
                add(tm, h, density, tauNoise);
            }
            t = tEnd;
        }
        if (kNoise) addNoisy();
        flush();
    }

    // The ground, lit by the sun through the clouds (their shadows) and by the sky (Eq. 3's Ib).
    if (std::isfinite(tGround)) {
        Vec3 p = ray.origin + ray.dir * tGround;
        Vec3 refl = s.ground.at(p.x, p.y);
        float direct = 0;
        float seen = T;  // transmittance from the ground to the eye
        if (s.tau && s.sun.z > 0) {
            const float tauGround = s.tau->atGround(p.x, p.y);
            if (s.column) {
                // Multiple scattering by columns: the forward peak counts as direct light, and
                // the column's diffuse light comes down too, E (I0 - 2/3 I1) at its bottom.
                const float k = s.ms->scale, tc = k * s.column->sampleLevel(p.x, p.y, 0);
                float I0, I1;
                s.ms->moments(tc, tc, I0, I1);
                direct = kSunIrradiance * (s.sun.z * std::exp(-k * tauGround) + std::max(0.0f, I0 - 2.0f / 3.0f * I1));
                seen = Ts;
            } else {
                direct = kSunIrradiance * s.sun.z * std::exp(-tauGround);
            }
        }
        Vec3 E = s.sunColour * direct + s.skyColour * (s.ambient * kSunIrradiance);
        L = L + Vec3{refl.x * E.x, refl.y * E.y, refl.z * E.z} * (seen / kPi);
    } else {
        // Sky above the horizon: brighter toward the horizon.
        float up = std::max(0.0f, ray.dir.z);
        L = L + s.skyColour * (T * s.ambient * (1.5f - up));
    }
    return L;
}

}  // namespace

namespace {

// What the cache holds for a flat view.
struct FlatLattices {
    Lattice rho;
    MacroGrid macro;
};

}  // namespace

RenderResult renderModel(const CloudModel& source, const RgbImage& groundImage, const RenderOptions& o,
                         RenderCache* cache) {
    if (o.view == View::globe) return renderGlobe(source, groundImage, o, cache);
    if (source.projection.wraps() && o.view != View::satellite && !o.camera)
        throw Error("a whole-Earth (equirectangular) model is seen with --view globe or --view satellite");
    const auto start = std::chrono::steady_clock::now();
    CloudModel exaggerated;
    const CloudModel& model = verticallyExaggerated(source, o.verticalExaggeration, exaggerated);
    Camera cam = o.camera ? *o.camera : renderCamera(model, o);
    requireImageMemory(cam);
    if (o.octaves < 1 || o.octaves > 16) throw Error(fmt::format("octaves must be 1 to 16, got {}", o.octaves));
    if (!(o.stepVoxels >= 0.05f && o.stepVoxels <= 2.0f))
        throw Error(fmt::format("the march's step must be 0.05 to 2 lattice spacings, got {}", o.stepVoxels));
    RenderResult result;
    auto mark = start;
    // The lattice need not be finer than half the finest pixel footprint on the cloud's box
    // (VolumeOptions::footprintKm): a small image gets a coarse, prefiltered one.
    VolumeOptions volume = o.volume;
    const Bounds box = densityBounds(model);
    volume.footprintKm = viewFootprintKm(cam, box.lo, box.hi);
    const Spacing spacing = latticeSpacing(model, volume);
    // Only the coarse spacing the footprint led to keys the cache (views of about the same size
    // share one lattice), not the footprint itself.
    RenderOptions keyed = o;
    keyed.volume.footprintKm = spacing.prefiltered ? spacing.horizontal : 0.0f;
    // The density lattice and its macro grid: from the cache when it holds this model's.
    const std::shared_ptr<FlatLattices> lattices =
        cachedOrBuilt<FlatLattices>(cache, cache ? latticeFingerprint(source, keyed) : 0, [&] {
            return FlatLattices{buildDensityLatticeAt(model, spacing), {}};
        });
    const Lattice& rho = lattices->rho;
    mark = result.stats.stage("density lattice", mark);
    result.stats.nodes = int64_t(rho.values.size());
    result.stats.voxel = rho.voxel;

    // Extinction c (Eq. 5): given, or such that the densest column has optical depth 8.
    const float c = o.extinction ? *o.extinction : defaultExtinction(model);
    result.stats.extinction = c;
    mark = result.stats.stage("extinction", mark);

    Vec3 sun = sunDirection(o.sunAzimuthDeg, o.sunElevationDeg);
    std::optional<SunDepth> tau;
    if (sun.z > 1e-3f) tau = buildSunDepth(rho, sun, c);
    mark = result.stats.stage("sun's optical depth", mark);
    // Multiple scattering by columns: each column's vertical optical depth.
    std::optional<Lattice> column;
    std::optional<Lattice> up;  // the depth straight up, for the face the sunlight comes in by (SunFrame)
    std::optional<ColumnScattering> ms;
    if (tau && o.octaves > 1 && o.multipleScattering != MultipleScattering::octaves) {
        column = columnOpticalDepth(rho, c);
        if (o.multipleScattering == MultipleScattering::faces && sun.z < 0.9999f) up = columnAbove(rho, c, kUpStride);
        ms.emplace(o.g, o.albedo, sun.z);
    }
    mark = result.stats.stage("column optical depth", mark);
    if (lattices->macro.maxValue.empty()) lattices->macro = buildMacroGrid(rho);
    MacroGrid macro = lattices->macro;  // a copy: the noise dilates it for this render only
    mark = result.stats.stage("macro grid", mark);

    result.camera = cam;
    // A render pixel's footprint (km): constant for the satellite's orthographic view, growing
    // with the distance for a perspective one.
    const float footprint0 =
        cam.projection == Projection::orthographic ? 2.0f * cam.halfHeight / float(cam.height) : 0.0f;
    // The noise where some pixel sees it (none at all in a satellite view whose pixels are larger):
    // its tile is made or looked up only then.
    DetailNoise noiseSettings = resolveNoise(model.noise, o.noise);
    const float noiseScale = noiseScaleKm(noiseSettings, model.pixelSizeKm);
    if (!(NoiseErosion::fadedAmount(noiseSettings.amount, noiseScale, footprint0) > 0)) noiseSettings.amount = 0;
    const NoiseErosion noise(noiseSettings, noiseScale, c);
    const bool useNoise = noise.active();
    if (useNoise) dilateVertically(macro, int(std::ceil(noise.maxWarpKm() / (rho.voxel.z * float(MacroGrid::kBlock)))));

    GroundSampler ground{
        groundImage, float(model.width * model.pixelSizeKm), float(model.height * model.pixelSizeKm), {}};
    ground.mean = meanColour(groundImage);

    Scene scene{rho,
                tau ? &*tau : nullptr,
                column ? &*column : nullptr,
                up ? &*up : nullptr,
                ms ? &*ms : nullptr,
                ms && slabTableApplies(o.g, o.albedo),
                SunFrame(sun, {0, 0, 1}),
                macro,
                ground,
                sun,
                c,
                o.albedo,
                o.g,
                o.ambient,
                o.stepVoxels,
                o.octaves,
                sunlightColour(o),
                skylightColour(o),
                useNoise ? &noise : nullptr,
                footprint0,
                cam.projection == Projection::perspective ? 2.0f * cam.tanHalfFovY / float(cam.height) : 0.0f};
    mark = result.stats.stage("ground and noise", mark);
    result.radiance = traceImage(
        cam, [&](const Ray& ray) { return scene.noise ? shade<true>(scene, ray) : shade<false>(scene, ray); });
    result.stats.stage("rays", mark);
    result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

}  // namespace nephele
