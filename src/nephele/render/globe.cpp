#include "nephele/render/globe.h"

#include "nephele/core/volume.h"
#include "nephele/render/atmosphere.h"
#include "nephele/render/camera.h"
#include "nephele/render/shading.h"
#include "nephele/util/error.h"
#include "nephele/util/interrupt.h"
#include "nephele/util/limits.h"
#include "nephele/util/simd.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numbers>
#include <vector>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

namespace {

constexpr float kPiF = std::numbers::pi_v<float>;
constexpr float kRadToDeg = 180.0f / kPiF;

Vec3 mul(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }

// An equirectangular reflectance map, bilinear, wrapping in longitude.
struct MapSampler {
    const RgbImage& image;
    Vec3 mean{0.2f, 0.2f, 0.2f};

    // u, v in [0, 1): fractions of the map's width (from its left edge) and height (from 90 N).
    Vec3 at(float u, float v) const {
        if (image.width == 0) return mean;
        const BilinearTaps t = bilinearTaps(image.width, image.height, u * float(image.width) - 0.5f,
                                            v * float(image.height) - 0.5f, true);
        return sampleRgb(image, t);
    }
};

// The clouds in map space: density on a lattice over (x, y) = map pixels times the equatorial
// pixel size (km) and z = height (km), exactly the field of the fitted image (a footprint round
// in the map is a ground ellipse narrowing as cos(latitude) toward the poles), and the integral
// of density above each node for the sunlight (the independent-column approximation).
struct GlobeVolume {
    Lattice rho, above;
    // Zonal means (over longitude) of both, per row and level: a map's top and bottom rows are
    // each one point, the pole, so toward the poles the field is blended into its zonal mean
    // (from 80 to 88 degrees of latitude) instead of showing the map's columns as a star.
    // docs/globe.md.
    Lattice zonalRho, zonalAbove;
    float widthKm = 0, heightKm = 0, topKm = 0;
    float pixelKm = 0;  // the model's pixel size
    bool polar = true;  // a whole-Earth map meets itself at the poles; a geostationary disk does not

    float poleWeight(float y) const {
        if (!polar) return 0.0f;
        const float lat = std::abs(90.0f - 180.0f * y / heightKm);
        return std::clamp((lat - kPoleBlendFromDeg) / (kPoleBlendToDeg - kPoleBlendFromDeg), 0.0f, 1.0f);
    }
    // The maxima of rho's blocks of 4 x 4 x 4 cells, as the flat views skip empty space
    // (buildMacroGrid): the march's samples in an empty block (above the cloud tops, clear sky)
    // end here, in a table of 2 MB, instead of reading eight nodes of a lattice of 150 MB.
    MacroGrid macro;

    float density(Vec3 m) const {
        if (poleWeight(m.y) > 0) return blend(rho, zonalRho, m);
        // Lattice::sample's own cell (the same arithmetic), 0 where its block holds zeros only.
        const float fx = (m.x - rho.origin.x) / rho.voxel.x, fy = (m.y - rho.origin.y) / rho.voxel.y,
                    fz = (m.z - rho.origin.z) / rho.voxel.z;
        if (!(fx >= 0 && fy >= 0 && fz >= 0)) return 0.0f;
        const int i = int(fx), j = int(fy), k = int(fz);
        constexpr int B = MacroGrid::kBlock;
        if (i >= rho.nx - 1 || j >= rho.ny - 1 || k >= rho.nz - 1 || macro.at(i / B, j / B, k / B) <= 0) return 0.0f;
        return rho.sampleNodes(fx, fy, fz);  // the node coordinates once, not again in sample()
    }
    float densityAbove(Vec3 m) const { return blend(above, zonalAbove, m); }
    // The whole column under map point m: densityAbove at the ground, on the lattice's bottom
    // level alone (four nodes, not eight).
    float column(Vec3 m) const {
        if (poleWeight(m.y) > 0) return blend(above, zonalAbove, {m.x, m.y, above.origin.z});
        return above.sampleLevel(m.x, m.y, 0);
    }

private:
    float blend(const Lattice& field, const Lattice& zonal, Vec3 m) const {
        const float w = poleWeight(m.y);
        const float v = w < 1 ? field.sample(m) : 0.0f;
        // Nearer the pole than 84 degrees, the ring at 84 (the rows nearest the pole hold little).
        const float ring = (90.0f - kPoleRingDeg) / 180.0f * heightKm;
        return w > 0 ? v + w * (zonal.sample({0.5f, std::clamp(m.y, ring, heightKm - ring), m.z}) - v) : v;
    }
};

// The zonal mean of field over the nodes with x in [0, widthKm), as a lattice two nodes wide
// (x = 0 and 1) with field's rows and levels.
Lattice zonalMean(const Lattice& field, float widthKm) {
    Lattice z;
    z.nx = 2;
    z.ny = field.ny;
    z.nz = field.nz;
    z.origin = {0.0f, field.origin.y, field.origin.z};
    z.voxel = {1.0f, field.voxel.y, field.voxel.z};
    z.values.assign(size_t(2) * size_t(z.ny) * size_t(z.nz), 0.0f);
    // The nodes with x in [0, widthKm): the same for every row.
    int i0 = field.nx, i1 = 0;
    for (int i = 0; i < field.nx; ++i) {
        const float x = field.origin.x + float(i) * field.voxel.x;
        if (x < 0 || x >= widthKm) continue;
        i0 = std::min(i0, i);
        i1 = i + 1;
    }
    tbb::parallel_for(0, field.nz, [&](int k) {
        for (int j = 0; j < field.ny; ++j) {
            double sum = 0;
            const float* row = field.values.data() + field.index(0, j, k);
            for (int i = i0; i < i1; ++i) sum += row[i];
            const float mean = i1 > i0 ? float(sum / (i1 - i0)) : 0.0f;
            z.values[z.index(0, j, k)] = z.values[z.index(1, j, k)] = mean;
        }
    });
    return z;
}

}  // namespace

Lattice globeDensityLattice(const CloudModel& model, const VolumeOptions& options) {
    CloudModel flat = model;
    flat.projection = {};
    flat.metaballs = wrappedMetaballs(model);  // footprints across the map's edges on both sides
    flat.detail = {};
    Lattice L = buildDensityLattice(flat, options);
    applyDetail(L, model);  // the detail field with x periodic, as the map is
    if (model.projection.isGeostationary()) {
        // A geostationary model's column is its pixel's line of sight, which crosses a layer dh
        // thick over dh / cos(zenith): the density along the ray is the model's times that
        // cosine, so the satellite sees each column's Eq. 6 integral (docs/geostationary.md).
        tbb::parallel_for(0, L.ny, [&](int j) {
            const double y = double(L.origin.y + float(j) * L.voxel.y) / model.pixelSizeKm;
            for (int i = 0; i < L.nx; ++i) {
                const double x = double(L.origin.x + float(i) * L.voxel.x) / model.pixelSizeKm;
                const float c = float(geoCosZenith(model.projection, x, y));
                for (int k = 0; k < L.nz; ++k) L.values[L.index(i, j, k)] *= c;
            }
        });
    }
    return L;
}

namespace {

GlobeVolume buildGlobeVolume(const CloudModel& model, const VolumeOptions& options) {
    GlobeVolume v;
    v.rho = globeDensityLattice(model, globeVolumeOptions(model, options));
    v.widthKm = float(model.width * model.pixelSizeKm);
    v.heightKm = float(model.height * model.pixelSizeKm);
    v.pixelKm = float(model.pixelSizeKm);
    v.topKm = v.rho.upper().z;
    v.polar = !model.projection.isGeostationary();
    v.above = columnAbove(v.rho, 1.0f);  // the column integral above each node
    v.macro = buildMacroGrid(v.rho);
    if (v.polar) {
        v.zonalRho = zonalMean(v.rho, v.widthKm);
        v.zonalAbove = zonalMean(v.above, v.widthKm);
    }
    return v;
}

struct GlobeScene {
    const GlobeVolume& volume;
    const MapSampler& ground;
    const TransmittanceTable& air;
    MapProjection projection;
    Vec3 sun;
    float extinction, albedo, g, ambient;
    int octaves;
    bool column;               // multiple scattering by columns (radial: the map's vertical); else the octaves
    bool faces;                // the columns' slab facing the side the sunlight comes in by (SunFrame::face)
    ColumnScattering columns;  // the columns' constants (g, albedo); each ray copies it and sets its sun at each point
    bool slab;                 // the exact-slab factors apply to the columns' optics (slab_factor.h)
    bool atmosphere;
    bool groundIsMap = true;  // geostationary: the ground is an equirectangular map, not the disk
};

// Map-space point (km) of a planet-centred point p at distance r from the centre. A
// geostationary model's map is the disk: the pixel where the satellite sees p (off the lattice,
// so no cloud, where p is hidden from it).
Vec3 mapPoint(const GlobeScene& s, Vec3 p, float r) {
    if (s.projection.isGeostationary()) {
        const double q[3] = {p.x, p.y, p.z};
        double x = 0, y = 0;
        if (!geoPixelFromPoint(s.projection, q, x, y)) return {-1e9f, -1e9f, r - float(kEarthRadiusKm)};
        return {float(x) * s.volume.pixelKm, float(y) * s.volume.pixelKm, r - float(kEarthRadiusKm)};
    }
    float lat = std::asin(std::clamp(p.z / r, -1.0f, 1.0f)) * kRadToDeg;
    float lon = std::atan2(p.y, p.x) * kRadToDeg;
    float u = (lon - float(s.projection.lonWestDeg)) / 360.0f;
    u -= std::floor(u);
    return {u * s.volume.widthKm, (90.0f - lat) / 180.0f * s.volume.heightKm, r - float(kEarthRadiusKm)};
}

// Map coordinates and the sky light along a ray, exact at knots 64 km apart and linear between
// them.
// - Map coordinates (asin, atan2): the error over a knot is ~0.3 km, far below a lattice cell;
//   exact everywhere within 15 degrees of a pole, where longitude turns fast, and on a
//   geostationary disk.
// - The sky light (skyLight at the points' sun angle) depends on the sun's angle alone, which
//   changes by 0.6 degrees over a knot (the twilight fades over 8), so a ray through the cloud
//   shell near the disk's centre reads the air's table for it twice instead of at every step.
//   (The sunlight also depends on the height, steeply near the ground: it is read at every step.)
// Both are asked for at ray parameters that never decrease.
struct MapTrack {
    static constexpr float kKnotKm = 64.0f;
    const GlobeScene& s;
    const Ray& ray;
    float t0, t1;
    Vec3 m0, m1, sky0, sky1;

    MapTrack(const GlobeScene& scene, const Ray& r, float start) : s(scene), ray(r), t0(start), t1(start) {
        knot(t1, m1, sky1);
        advance();
    }
    void knot(float t, Vec3& m, Vec3& sky) const {
        const Vec3 p = ray.origin + ray.dir * t;
        const float r = length(p);
        m = mapPoint(s, p, r);
        sky = skyLight(dot(p, s.sun) / r, s.atmosphere);
    }
    void advance() {
        t0 = t1;
        m0 = m1;
        sky0 = sky1;
        t1 = t0 + kKnotKm;
        knot(t1, m1, sky1);
        // Unwrap x across the map's edge so that the knots interpolate the short way.
        if (m1.x - m0.x > 0.5f * s.volume.widthKm) m1.x -= s.volume.widthKm;
        else if (m0.x - m1.x > 0.5f * s.volume.widthKm) m1.x += s.volume.widthKm;
    }
    Vec3 at(float t, Vec3 p, float r) {
        if (s.projection.isGeostationary()) return mapPoint(s, p, r);  // exact: no wrap, no poles
        const float polar = 15.0f / 180.0f * s.volume.heightKm;
        if (m0.y < polar || m0.y > s.volume.heightKm - polar) return mapPoint(s, p, r);
        while (t > t1) advance();
        const float f = (t - t0) / kKnotKm;
        float x = m0.x + f * (m1.x - m0.x);
        if (x < 0) x += s.volume.widthKm;
        else if (x >= s.volume.widthKm) x -= s.volume.widthKm;
        return {x, m0.y + f * (m1.y - m0.y), r - float(kEarthRadiusKm)};
    }
    Vec3 sky(float t) {
        while (t > t1) advance();
        return sky0 + (sky1 - sky0) * ((t - t0) / kKnotKm);
    }
};

// Where to read the column above a cloud sample m (map space, at planet-centred p) so that it
// approximates the optical depth along the slanted sun ray: the column half way along the ray's
// way out of the cloud layer, shifted toward the sun (at most 150 km). A low sun then shades
// the sides of clouds that face away from it, not only their undersides.
Vec3 towardSun(const GlobeScene& s, Vec3 p, float r, Vec3 m, float muSun) {
    const float sinTheta = std::sqrt(std::max(0.0f, 1.0f - muSun * muSun));
    const float shift =
        std::min(kSunShiftMaxKm, 0.5f * std::max(0.0f, s.volume.topKm - m.z) * sinTheta / std::max(muSun, 1e-4f));
    const float horizontal = std::sqrt(p.x * p.x + p.y * p.y);                    // r cos(lat)
    if (shift < 0.1f * s.volume.rho.voxel.x || horizontal < 1e-3f * r) return m;  // a high sun: the column itself
    const Vec3 up = p * (1.0f / r), east{-p.y / horizontal, p.x / horizontal, 0.0f};
    if (s.projection.isGeostationary()) {
        // The disk's pixels are not east and north: shift on the sphere and map the point.
        Vec3 h = s.sun - up * dot(s.sun, up);
        const float hl = length(h);
        if (hl < 1e-6f) return m;
        const Vec3 q = p + h * (shift / hl);
        const Vec3 mq = mapPoint(s, q, length(q));
        return {mq.x, mq.y, m.z};
    }
    const Vec3 north = cross(up, east);
    const float se = dot(s.sun, east), sn = dot(s.sun, north), sh = std::sqrt(se * se + sn * sn);
    if (sh < 1e-6f) return m;
    float x = m.x + shift * se / sh * (r / horizontal), y = m.y - shift * sn / sh;  // map x is km at the equator
    if (x < 0) x += s.volume.widthKm;
    else if (x >= s.volume.widthKm) x -= s.volume.widthKm;
    return {x, std::clamp(y, 0.0f, s.volume.heightKm), m.z};
}

// The ground's reflectance at the surface point p (map point m). A geostationary model's
// ground is an equirectangular map (2:1, from 180 W, as the Blue Marble) or an image in the
// disk's pixels (its background); where the satellite does not see p, the map's mean.
Vec3 groundAt(const GlobeScene& s, Vec3 p, Vec3 m) {
    if (!s.projection.isGeostationary()) return s.ground.at(m.x / s.volume.widthKm, m.y / s.volume.heightKm);
    if (s.groundIsMap) {
        const LatLon ll = latLonFromEcef(p);
        const float u = float((ll.lonDeg + 180.0) / 360.0);
        return s.ground.at(u - std::floor(u), float((90.0 - ll.latDeg) / 180.0));
    }
    if (m.x < 0) return s.ground.mean;
    return s.ground.at(m.x / s.volume.widthKm, m.y / s.volume.heightKm);
}

// How far the sun's cosine may move along a ray before its exact-slab row is read again.
constexpr float kSlabRowMu0 = 0.02f;

// A sample's slab for the column light (as render.cpp's sampleSlab): the sun's and the eye's
// cosines from its normal, and its exact-slab factor.
struct GlobeSlab {
    float mu0, muEye, factor;
};

// The march's samples in cloud under the default light, shaded kGlobeBatch at a time.
constexpr int kGlobeBatch = 2 * simd::kLanes;
struct GlobeBatch {
    int count = 0;
    // Per sample: sigma h; the step's start t; the slab's sun cosine mu0 (the local vertical's
    // or, with faces, the lit face's; clamped as setSun does) and the eye's; the optical depth
    // toward the sun (the column above read toward the sun over the sun's cosine) and of the
    // whole column; the exact-slab factor; the sunlight and the sky light there.
    std::array<float, kGlobeBatch> sigmaH{}, t{}, mu0{}, muEye{}, tauSun{}, column{}, factor{};
    std::array<Vec3, kGlobeBatch> sunlight{}, sky{};
};

// shadeGlobe's column light for the batch's samples, simd::kLanes at a time (columnLight, as the
// flat views' shadeColumns, with the sun's and the eye's cosines a lane), then the sums along
// the ray in order, stopping where shadeGlobe's march stops (Ts <= 1e-3): true there.
bool shadeGlobeColumns(const GlobeScene& s, const ColumnScattering& ms, float phaseSingle, float pSmooth, GlobeBatch& p,
                       Vec3& L, float& Tc, float& Ts, float& tFirst) {
    using simd::F;
    const int lanes = (p.count + simd::kLanes - 1) / simd::kLanes * simd::kLanes;
    for (size_t i = size_t(p.count); i < size_t(lanes); ++i) {
        p.sigmaH[i] = p.tauSun[i] = p.column[i] = p.muEye[i] = 0;
        p.mu0[i] = p.factor[i] = 1;
    }
    const float cSingle = kSunIrradiance * phaseSingle * s.albedo, cPeak = kSunIrradiance * ms.albedo * pSmooth;
    std::array<float, kGlobeBatch> emitted, dT, dTs;
    for (int i = 0; i < lanes; i += simd::kLanes) {
        const size_t at = size_t(i);
        F stepT, stepTs;
        simd::store(&emitted[at],
                    columnLight(ms, simd::load(&p.sigmaH[at]), simd::load(&p.tauSun[at]), simd::load(&p.column[at]),
                                simd::load(&p.mu0[at]), simd::load(&p.muEye[at]), simd::load(&p.factor[at]), cSingle,
                                cPeak, stepT, stepTs));
        simd::store(&dT[at], stepT);
        simd::store(&dTs[at], stepTs);
    }
    for (size_t i = 0; i < size_t(p.count); ++i) {
        if (Ts <= 1e-3f) return true;
        L = L + p.sunlight[i] * (Ts * emitted[i]) +
            p.sky[i] * (s.ambient / kPiF * (Tc * (1.0f - dT[i]) * s.albedo * kSunIrradiance));
        Tc *= dT[i];
        Ts *= dTs[i];
        if (tFirst < 0 && Tc < 0.7f) tFirst = p.t[i];
    }
    return false;
}

// Sky light on the day side, fading out through twilight.

Vec3 shadeGlobe(const GlobeScene& s, const Ray& ray) {
    const float R = float(kEarthRadiusKm), Rtop = R + s.air.atmosphere().topKm;
    float a0, a1;
    if (!intersectSphere(ray.origin, ray.dir, Rtop, a0, a1) || a1 <= 0) return {0, 0, 0};  // space
    a0 = std::max(a0, 0.0f);
    float g0, g1;
    const bool hitGround = intersectSphere(ray.origin, ray.dir, R, g0, g1) && g0 > 0;
    const float tEnd = hitGround ? g0 : a1;

    // Clouds: march the part of the ray inside the cloud shell.
    Vec3 Lc{0, 0, 0};
    // Tc: the transmittance toward the eye; Ts: the same at the delta-scaled optical depth with
    // multiple scattering by columns (what lies behind the clouds is seen through it), else Tc.
    float Tc = 1, Ts = 1, tFirst = -1;
    float c0, c1;
    const Lattice& rho = s.volume.rho;
    // Multiple scattering by columns (the flat views' ColumnScattering): its sun is set at each
    // point, whose local vertical is the column's.
    ColumnScattering ms = s.columns;
    if (intersectSphere(ray.origin, ray.dir, R + s.volume.topKm, c0, c1) && c1 > 0) {
        c0 = std::max(c0, 0.0f);
        c1 = std::min(c1, tEnd);
        const float cosTheta = dot(s.sun, ray.dir);
        const Octaves octaves(cosTheta, s.g, s.column ? 1 : s.octaves);
        const float pSmooth = s.column ? phaseHG(cosTheta, ms.g) : 0.0f;  // the smooth part's phase
        // Step: a fraction of the vertical spacing along the vertical, at most half a horizontal one.
        const Vec3 entry = ray.origin + ray.dir * c0;
        const float muView = std::abs(dot(ray.dir, entry * (1.0f / length(entry))));
        const float dt =
            std::clamp(0.75f * rho.voxel.z / std::max(muView, 1e-3f), 0.75f * rho.voxel.z, 0.5f * rho.voxel.x);
        MapTrack track{s, ray, float(c0)};
        // The default light (columns lit through their tops, conservative scattering) shades the
        // samples kGlobeBatch at a time (GlobeBatch); the rest one at a time below.
        const bool batched = s.column && ms.albedo > kConservativeAlbedo;
        GlobeBatch batch;
        bool opaque = false;  // the batch's sums reached Ts <= 1e-3, where the march stops
        // The exact-slab factors (slab_factor.h) of the ray's slabs lit through their tops, read
        // at its first sunlit sample in cloud, and again where the sun's cosine there has moved
        // by more than kSlabRowMu0 (the shell is thin: a ray crosses it within a few degrees of
        // arc).
        SlabRow slab;
        float slabMu0 = -1;
        auto flush = [&] {
            opaque = shadeGlobeColumns(s, ms, octaves.weight[0], pSmooth, batch, Lc, Tc, Ts, tFirst);
            batch.count = 0;
        };
        auto slabFor = [&](Vec3 p, float r, float muSun) {
            if (!s.slab || (slabMu0 >= 0 && std::abs(muSun - slabMu0) <= kSlabRowMu0)) return;
            const Vec3 up = p * (1.0f / r), toEye = -ray.dir;
            const SunFrame frame(s.sun, up);
            const float eyeUp = dot(toEye, up);
            slab = slabRow(std::max(muSun, kMinSunCosine), eyeUp,
                           frame.cosAzimuthFromBeam(eyeUp, frame.tilts ? dot(toEye, frame.toward) : 0.0f));
            slabMu0 = muSun;
        };
        // The slab of a sunlit sample at p (map point m): lit through the top at mu0 or, with
        // faces, through the face found from the column above the point against the depth
        // toward the sun, tauSun; column the whole column's optical depth.
        auto sampleSlab = [&](Vec3 p, float r, Vec3 m, float muSun, float mu0, float tauSun, float column) {
            GlobeSlab out{std::clamp(mu0, 1e-3f, 1.0f), -dot(ray.dir, p) / r, 1.0f};  // setSun's clamp
            bool tilted = false;
            float cosPhi = 1;
            // Lit by a side only where the depth up could exceed mu0 tauSun: it is at most the
            // whole column's.
            if (s.faces && muSun >= kMinSunCosine && column > mu0 * tauSun) {
                const LitFace face =
                    SunFrame(s.sun, p * (1.0f / r)).face(-ray.dir, s.extinction * s.volume.densityAbove(m), tauSun);
                out.mu0 = std::clamp(face.mu0, 1e-3f, 1.0f);
                out.muEye = face.muEye;
                tilted = face.tilted;
                cosPhi = face.cosPhi;
            }
            if (s.slab) {
                slabFor(p, r, muSun);
                const float tc = std::max(out.mu0 * tauSun, column);  // the slab's thickness, unscaled
                out.factor = tilted ? slabFactor(out.mu0, out.muEye, cosPhi, tc) : slab.at(tc);
            }
            return out;
        };
        for (double t = c0; t < c1 && Ts > 1e-3f && !opaque; t += dt) {
            const float h = float(std::min(double(dt), c1 - t));
            const Vec3 p = ray.origin + ray.dir * float(t + 0.5 * h);
            const float r = length(p);
            const Vec3 m = track.at(float(t + 0.5 * h), p, r);
            const float density = s.volume.density(m);
            if (density <= 0) continue;
            const float sigma = s.extinction * density;
            const float muSun = dot(p, s.sun) / r;
            Vec3 sunlight = s.atmosphere ? sunlightAt(s.air, m.z, muSun) : (muSun > 0 ? Vec3{1, 1, 1} : Vec3{0, 0, 0});
            const bool sunlit = sunlight.x + sunlight.y + sunlight.z > 0;
            if (batched) {
                // The scalar path's light below, its slab found per sample and shaded later.
                const size_t i = size_t(batch.count++);
                batch.sigmaH[i] = sigma * h;
                batch.t[i] = float(t);
                batch.sunlight[i] = sunlight;
                batch.sky[i] = track.sky(float(t + 0.5 * h));
                const float column = s.extinction * s.volume.column(m);
                batch.column[i] = column;
                if (sunlit) {
                    const float mu0 = std::max(muSun, kMinSunCosine);
                    const float tauSun = s.extinction * s.volume.densityAbove(towardSun(s, p, r, m, muSun)) / mu0;
                    const GlobeSlab here = sampleSlab(p, r, m, muSun, mu0, tauSun, column);
                    batch.mu0[i] = here.mu0;
                    batch.muEye[i] = here.muEye;
                    batch.tauSun[i] = tauSun;
                    batch.factor[i] = here.factor;
                } else {
                    batch.mu0[i] = batch.factor[i] = 1;  // no sunlight: what it gives is multiplied by 0
                    batch.muEye[i] = -dot(ray.dir, p) / r;
                    batch.tauSun[i] = 0;
                }
                if (batch.count == kGlobeBatch) flush();
                continue;
            }
            const float dT = std::exp(-sigma * h);
            const float scattered = Tc * (1.0f - dT) * s.albedo * kSunIrradiance;
            const Vec3 sky = track.sky(float(t + 0.5 * h)) * (s.ambient / kPiF * scattered);
            if (s.column) {
                // As the flat views (render.cpp shade): single scattering exactly, the forward
                // peak's light scattered once by the smooth part, and the column's diffuse light,
                // all seen through the delta-scaled optical depth. The sun's optical depth is the
                // column above the point read toward the sun over the sun's cosine, so the
                // point's depth in its slab, mu0 k tauSun, is that column's scaled optical depth;
                // the slab is the column through the point (at least as thick).
                const float k = ms.scale, dTs = std::exp(-k * sigma * h);
                if (sunlit) {
                    const float mu0 = std::max(muSun, kMinSunCosine);
                    const float above = s.extinction * s.volume.densityAbove(towardSun(s, p, r, m, muSun));
                    const float tauSun = above / mu0, sunT = std::exp(-tauSun), beam = std::exp(-k * tauSun);
                    // The slab: its top's or, with faces, its lit face's.
                    const float column = s.extinction * s.volume.column(m);
                    const GlobeSlab here = sampleSlab(p, r, m, muSun, mu0, tauSun, column);
                    ms.setSun(here.mu0);
                    const float tCol = here.mu0 * k * tauSun;  // lit through the top: k above
                    const float tcCol = std::max(tCol, k * column);
                    const float Jss = kSunIrradiance * octaves.weight[0] * sunT * s.albedo;
                    const float Jpeak = kSunIrradiance * ms.albedo * pSmooth * (beam - sunT);
                    const float Jdiffuse = ms.diffuseSource(tCol, tcCol, here.muEye, beam) * (kSunIrradiance / kPiF);
                    const float factor = here.factor;
                    Lc = Lc + sunlight * (Ts * ((1.0f - dT) * Jss + (1.0f - dTs) * factor * (Jpeak + Jdiffuse)));
                }
                Lc = Lc + sky;
                Tc *= dT;
                Ts *= dTs;
            } else {
                float J = 0;
                if (sunlit)
                    J = octaves.inScattered(
                        std::exp(-s.extinction * s.volume.densityAbove(towardSun(s, p, r, m, muSun)) /
                                 std::max(muSun, kMinSunCosine)));
                Lc = Lc + sunlight * (J * scattered) + sky;
                Tc *= dT;
                Ts = Tc;
            }
            if (tFirst < 0 && Tc < 0.7f) tFirst = float(t);
        }
        if (batched && !opaque) flush();
    }

    // The ground: the map's reflectance lit by the sun through the air and the clouds above.
    Vec3 Lg{0, 0, 0};
    if (hitGround) {
        const Vec3 p = ray.origin + ray.dir * g0;
        const Vec3 m = mapPoint(s, p, R);
        const Vec3 refl = groundAt(s, p, m);
        const float muSun = dot(p, s.sun) / R;
        Vec3 E{0, 0, 0};
        if (muSun > 0) {
            // The clouds' shadow: density summed along the sun ray through the cloud shell, so
            // that a low sun casts it aside, away from the sun.
            float u0, u1, column = 0;
            if (intersectSphere(p, s.sun, R + s.volume.topKm, u0, u1) && u1 > 0) {
                constexpr int kSteps = 8;
                const float du = u1 / kSteps;
                for (int i = 0; i < kSteps; ++i) {
                    const Vec3 q = p + s.sun * ((float(i) + 0.5f) * du);
                    column += s.volume.density(mapPoint(s, q, length(q))) * du;
                }
            }
            const Vec3 sunlight = s.atmosphere ? sunlightAt(s.air, 0, muSun) : Vec3{1, 1, 1};
            if (s.column) {
                // The forward peak counts as direct light, and the column's diffuse light comes
                // down too, E (I0 - 2/3 I1) at its bottom (render.cpp's ground).
                ms.setSun(std::max(muSun, kMinSunCosine));
                const float k = ms.scale, tc = k * s.extinction * s.volume.column(m);
                float I0, I1;
                ms.moments(tc, tc, I0, I1);
                E = sunlight * (kSunIrradiance *
                                (muSun * std::exp(-k * s.extinction * column) + std::max(0.0f, I0 - 2.0f / 3.0f * I1)));
            } else {
                E = sunlight * (kSunIrradiance * muSun * std::exp(-s.extinction * column));
            }
        }
        E = E + skyLight(muSun, s.atmosphere) * (s.ambient * kSunIrradiance);
        Lg = mul(refl, E) * (1.0f / kPiF);
    }
    if (!s.atmosphere) return Lc + Lg * Ts;

    // The air in front of the clouds, then behind them (Nishita et al. 1993, single scattering).
    const float split = tFirst > 0 ? std::clamp(tFirst, a0, tEnd) : tEnd;
    const AirLight front = integrateAir(s.air, ray.origin, ray.dir, a0, split, s.sun, 12);
    const AirLight back = integrateAir(s.air, ray.origin, ray.dir, split, tEnd, s.sun, 6);
    const Vec3 behind = (back.radiance * kSunIrradiance + mul(back.transmittance, Lg)) * Ts;
    return front.radiance * kSunIrradiance + mul(front.transmittance, Lc + behind);
}

}  // namespace

VolumeOptions globeVolumeOptions(const CloudModel& model, const VolumeOptions& options) {
    VolumeOptions o = options;
    if (o.voxelZKm <= 0) o.voxelZKm = std::max(0.05f, cloudTopKm(model) / 24.0f);
    o.maxNodes = std::max(o.maxNodes, int64_t(40'000'000));
    return o;
}

RenderResult renderGlobe(const CloudModel& model, const RgbImage& groundImage, const RenderOptions& o,
                         RenderCache* cache) {
    const auto start = std::chrono::steady_clock::now();
    if (!model.projection.onSphere())
        throw Error(
            "the globe view needs a model on the sphere: fit an equirectangular map with --projection "
            "equirectangular, or a full disk with --projection geostationary");
    const GlobeOptions& go = o.globe;
    if (!(go.altitudeKm > 1))
        throw Error(fmt::format("the globe camera's altitude must be > 1 km, got {}", go.altitudeKm));
    if (o.octaves < 1 || o.octaves > 16) throw Error(fmt::format("octaves must be 1 to 16, got {}", o.octaves));
    RenderResult result;
    if (o.view != View::globe) throw Error("renderGlobe renders options with view = View::globe");
    result.camera = o.camera ? *o.camera : renderCamera(model, o);  // the globe camera of o.globe
    requireImageMemory(result.camera);

    CloudModel scaled;
    const CloudModel& exaggerated = verticallyExaggerated(model, o.verticalExaggeration, scaled);
    auto mark = start;
    // The volume depends on the model alone: from the cache when it holds this model's (a sun
    // moving over one model, several views of it).
    const std::shared_ptr<GlobeVolume> held = cachedOrBuilt<GlobeVolume>(
        cache, cache ? latticeFingerprint(model, o) : 0, [&] { return buildGlobeVolume(exaggerated, o.volume); });
    const GlobeVolume& volume = *held;
    mark = result.stats.stage("density lattice and column sums", mark);
    result.stats.nodes = int64_t(volume.rho.values.size());
    result.stats.voxel = volume.rho.voxel;
    const float c = o.extinction ? *o.extinction : defaultExtinction(exaggerated);
    result.stats.extinction = c;
    mark = result.stats.stage("extinction", mark);

    if (go.atmosphere) {
        earthTransmittance().computeAll();  // the globe reads all its altitudes (once a process)
        mark = result.stats.stage("air's transmittance table", mark);
    }
    MapSampler ground{groundImage};
    if (!groundImage.rgb.empty()) ground.mean = meanColour(groundImage);
    const GlobeScene scene{volume, ground, earthTransmittance(), model.projection,
                           sunFromSubsolar({go.sunLatDeg, go.sunLonDeg}), c, o.albedo, o.g, o.ambient, o.octaves,
                           o.octaves > 1 && o.multipleScattering != MultipleScattering::octaves,
                           o.multipleScattering == MultipleScattering::faces, ColumnScattering(o.g, o.albedo, 1.0f),
                           slabTableApplies(o.g, o.albedo), go.atmosphere,
                           // A geostationary model's ground: a 2:1 map, else the disk's own pixels.
                           !model.projection.isGeostationary() ||
                               (groundImage.width > 0 && std::abs(groundImage.width - 2 * groundImage.height) <= 1)};
    mark = result.stats.stage("ground", mark);
    result.radiance = traceImage(result.camera, [&](const Ray& ray) { return shadeGlobe(scene, ray); });
    result.stats.stage("rays", mark);
    result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

}  // namespace nephele
