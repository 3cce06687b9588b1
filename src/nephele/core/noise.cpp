#include "nephele/core/noise.h"

#include "nephele/util/check.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

namespace nephele {

namespace {

constexpr int kTile = 64;    // nodes a side of the periodic tile
constexpr int kCells = 4;    // the lowest octave's cells a side of the tile: the period is 4 s
constexpr int kOctaves = 3;  // 4, 8 and 16 cells a side
// noiseTile computes four nodes along x at once, within one cell of every octave.
static_assert(simd::kLanes == 4 && (kTile / (kCells << (kOctaves - 1))) % simd::kLanes == 0,
              "every octave's cell a multiple of four nodes wide");
// The vertical warp: v read at 4 times the scale, tops moved by up to +-A/2 with A = 0.5 a s;
// its slope dw/dz stays above 0.1 (it is above 0.4 for this tile: the change of variables holds).
constexpr float kWarpScale = 4.0f, kWarpAmplitude = 0.5f, kMinWarpSlope = 0.1f;
constexpr float kUnrepeat = 8.0f;          // the erosion's lookup moved by up to +-4 s by the warp's value
constexpr float kSecondScale = 1.618034f;  // the second reading's coordinates times this
// Tile nodes per km for a reading at scale s (the tile's period is kCells s): NoiseErosion keeps
// it for its two scales, toTile_ and warpToTile_.
float tileScale(float scaleKm) { return float(kTile) / (float(kCells) * scaleKm); }

// A 32-bit integer hash (the "lowbias32" mixer of C. Wellons), of a lattice point and the seed.
uint32_t mix(uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}
uint32_t hash(int i, int j, int k, uint32_t seed, uint32_t salt) {
    return mix(uint32_t(i) * 0x8da6b343U ^ mix(uint32_t(j) * 0xd8163841U ^ mix(uint32_t(k) * 0xcb1ab31fU ^ seed)) ^
               salt);
}
// i modulo period in [0, period). The tile's lookups lie within a period of it: no division there.
int wrap(int i, int period) {
    if (i >= 0 && i < period) return i;
    if (i < 0 && i >= -period) return i + period;
    if (i >= period && i < 2 * period) return i - period;
    return ((i % period) + period) % period;
}

template <class T>
T fade(T t) {
    return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}

// One octave's lattice of `period` cells a side, periodic: at each lattice point the index of its
// Perlin gradient, and in each cell its Worley feature point (the fractions of the cell), both
// from hashes of the point and the seed. Made once an octave, so that the tile's 262,144 nodes
// read them instead of hashing 35 points each.
struct OctaveLattice {
    int period;
    std::vector<uint8_t> gradient;
    std::vector<std::array<float, 3>> feature;

    OctaveLattice(int cells, uint32_t seed) : period(cells) {
        const size_t n = size_t(cells) * size_t(cells) * size_t(cells);
        gradient.resize(n);
        feature.resize(n);
        for (int k = 0; k < cells; ++k)
            for (int j = 0; j < cells; ++j)
                for (int i = 0; i < cells; ++i) {
                    const size_t at = index(i, j, k);
                    gradient[at] = uint8_t(hash(i, j, k, seed, 0x51ed27U) % 12);
                    const uint32_t h = hash(i, j, k, seed, 0x3c6ef372U);
                    feature[at] = {float(h & 1023U) / 1024.0f, float((h >> 10) & 1023U) / 1024.0f,
                                   float((h >> 20) & 1023U) / 1024.0f};
                }
    }
    // The entry of lattice point (i, j, k), wrapped into the period.
    size_t index(int i, int j, int k) const {
        return (size_t(wrap(k, period)) * size_t(period) + size_t(wrap(j, period))) * size_t(period) +
               size_t(wrap(i, period));
    }
};

constexpr int8_t kGrad[12][3] = {{1, 1, 0},  {-1, 1, 0},  {1, -1, 0}, {-1, -1, 0}, {1, 0, 1},  {-1, 0, 1},
                                 {1, 0, -1}, {-1, 0, -1}, {0, 1, 1},  {0, -1, 1},  {0, 1, -1}, {0, -1, -1}};

// Perlin's improved gradient noise (2002), periodic with the lattice's period, in about [-1, 1],
// at (x, y, z) in cell (i, j, k) = floor of it, whose 8 corners' gradients are grad: four
// nodes along x at once.
simd::F perlin(simd::F x, float y, float z, int i, int j, int k, const int8_t* const grad[8]) {
    using T = simd::F;
    const T fx = x - float(i);
    const float fy = y - float(j), fz = z - float(k);
    T corner[8];
    for (int c = 0; c < 8; ++c) {
        const int di = c & 1, dj = (c >> 1) & 1, dk = c >> 2;
        const int8_t* g = grad[c];
        corner[c] = float(g[0]) * (fx - float(di)) + float(g[1]) * (fy - float(dj)) + float(g[2]) * (fz - float(dk));
    }
    const T u = fade(fx);
    const float v = fade(fy), w = fade(fz);
    auto lerp = [](T a, T b, auto t) { return a + t * (b - a); };
    return lerp(lerp(lerp(corner[0], corner[1], u), lerp(corner[2], corner[3], u), v),
                lerp(lerp(corner[4], corner[5], u), lerp(corner[6], corner[7], u), v), w);
}

// Worley's cellular noise (1996): the distance to the nearest of one feature point a cell,
// periodic with the lattice's period, in cell units, clamped to [0, 1]; fp: the feature points
// of the 27 cells around (x, y, z)'s. Four nodes along x, as perlin.
simd::F worley(simd::F x, float y, float z, const float (&fp)[27][3]) {
    simd::F best = simd::splat(1.0f);
    for (const float* f : fp) {
        const simd::F d2 = (x - f[0]) * (x - f[0]) + (y - f[1]) * (y - f[1]) + (z - f[2]) * (z - f[2]);
        best = simd::min(best, d2);
    }
    return simd::min(simd::splat(1.0f), simd::sqrt(best));
}

}  // namespace

const std::vector<float>& noiseTile(uint32_t seed, int& n) {
    static std::mutex mutex;
    static std::map<uint32_t, std::vector<float>> tiles;
    n = kTile;
    std::lock_guard lock(mutex);
    auto found = tiles.find(seed);
    if (found != tiles.end()) return found->second;

    // Perlin-Worley fBm (Schneider 2015): the Perlin fBm remapped from [-(1 - W), 1] to [0, 1],
    // where W is the fBm of inverted Worley noise; billowy cells with Perlin's wisps between.
    const size_t count = size_t(kTile) * kTile * kTile;
    std::vector<OctaveLattice> octaves;
    for (int o = 0; o < kOctaves; ++o) octaves.emplace_back(kCells << o, seed + uint32_t(o));
    // Each octave's Perlin gradients and Worley feature points around a cell are the same for
    // every node in it: they are gathered once a cell (the lowest octave's cell holds 16^3 nodes).
    std::vector<float> p(count, 0.0f), w(count, 0.0f);
    float weight = 1, total = 0;
    for (int o = 0; o < kOctaves; ++o) {
        const OctaveLattice& lattice = octaves[size_t(o)];
        const int cells = kCells << o, per = kTile / cells;  // nodes a side of a cell
        const float s = float(cells) / float(kTile);
        tbb::parallel_for(0, cells * cells * cells, [&](int cell) {
            const int ci = cell % cells, cj = (cell / cells) % cells, ck = cell / (cells * cells);
            const int8_t* grad[8];
            for (int c = 0; c < 8; ++c)
                grad[c] = kGrad[lattice.gradient[lattice.index(ci + (c & 1), cj + ((c >> 1) & 1), ck + (c >> 2))]];
            float fp[27][3];
            for (int m = 0; m < 27; ++m) {
                const int di = m % 3 - 1, dj = (m / 3) % 3 - 1, dk = m / 9 - 1;
                const std::array<float, 3>& f = lattice.feature[lattice.index(ci + di, cj + dj, ck + dk)];
                fp[m][0] = float(ci + di) + f[0];
                fp[m][1] = float(cj + dj) + f[1];
                fp[m][2] = float(ck + dk) + f[2];
            }
            for (int k = ck * per; k < (ck + 1) * per; ++k)
                for (int j = cj * per; j < (cj + 1) * per; ++j)
                    for (int i = ci * per; i < (ci + 1) * per; i += simd::kLanes) {
                        const simd::F x = simd::F{float(i), float(i + 1), float(i + 2), float(i + 3)} * s;
                        const float y = float(j) * s, z = float(k) * s;
                        const simd::F pv = perlin(x, y, z, ci, cj, ck, grad), wv = 1.0f - worley(x, y, z, fp);
                        const size_t at = (size_t(k) * kTile + size_t(j)) * kTile + size_t(i);
                        for (int l = 0; l < simd::kLanes; ++l) {
                            p[at + size_t(l)] += weight * pv[l];
                            w[at + size_t(l)] += weight * wv[l];
                        }
                    }
        });
        total += weight;
        weight *= 0.5f;
    }
    std::vector<float> value(count);
    for (size_t at = 0; at < count; ++at) {
        const float perlin01 = std::clamp(0.5f + 0.5f * p[at] / total, 0.0f, 1.0f), W = w[at] / total;
        value[at] = std::clamp((perlin01 + (1.0f - W)) / (2.0f - W), 0.0f, 1.0f);
    }
    // Rank transform: u uniform in (0, 1), so that the erosion's expectation has a closed form.
    // Ties (none in practice) are broken by index, so the tile depends on the seed alone: each
    // key is the value's bits (in [0, 1], ordered as the values) over the node's index.
    std::vector<uint64_t> order(count);
    for (size_t at = 0; at < count; ++at) {
        const float v = value[at] + 0.0f;  // -0 as +0
        uint32_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        order[at] = uint64_t(bits) << 32 | uint64_t(at);
    }
    tbb::parallel_sort(order.begin(), order.end());
    std::vector<float> u(count);
    for (size_t r = 0; r < count; ++r) u[order[r] & 0xffffffffU] = (float(r) + 0.5f) / float(count);
    return tiles.emplace(seed, std::move(u)).first->second;
}

NoiseErosion::NoiseErosion(const DetailNoise& settings, float scaleKm, float extinction)
    : amount_(std::clamp(settings.amount, 0.0f, 1.0f)), scale_(scaleKm), extinctionScale_(extinction * scaleKm) {
    NEPHELE_CHECK(!(amount_ > 0) || (scaleKm > 0 && std::isfinite(scaleKm)));
    toTile_ = tileScale(scale_);
    warpToTile_ = tileScale(kWarpScale * scale_);
    int n = 0;
    if (amount_ > 0) tile_ = noiseTile(settings.seed, n).data();  // the cached tile, never freed
}

float NoiseErosion::fadedAmount(float amount, float scaleKm, float footprintKm) {
    return amount * std::clamp((1.5f * scaleKm - footprintKm) / scaleKm, 0.0f, 1.0f);
}

float NoiseErosion::amountAt(float footprintKm) const { return fadedAmount(amount_, scale_, footprintKm); }

float NoiseErosion::maxWarpKm() const { return 0.5f * kWarpAmplitude * amount_ * scale_; }

// The noise's arithmetic below is written once for one point (float, with int tile indices) and
// for four (simd::F, simd::I: the flat views' march), in the same order of operations. What
// differs by type: the exponential (libm's or simd::exp), the floor and range check of the tile
// coordinates, and where the work stops early (one point returns; four select at the end).
namespace {

float maxOf(float a, float b) { return std::max(a, b); }
simd::F maxOf(simd::F a, simd::F b) { return simd::max(a, b); }
float expOf(float v) { return std::exp(v); }
simd::F expOf(simd::F v) { return simd::exp(v); }

// E[max(0, 1 - k u)] for u uniform on (0, 1).
template <class T>
T meanFactor(T k) {
    return k <= 1.0f ? 1.0f - 0.5f * k : 0.5f / maxOf(k, T{} + 1.0f);
}

}  // namespace

float NoiseErosion::factor(float x, float u, float a) {
    const float k = 2.0f * a * (1.0f - x);
    if (!(k > 0)) return 1.0f;
    return std::max(0.0f, 1.0f - k * u) / meanFactor(k);
}

namespace {

// Tile coordinates of p: a rotation (so the period's lattice is not aligned with the view or the
// ground) and a scale of kTile nodes to 4 s; the node (i, j, k) below p and p's fractions
// (tx, ty, tz) within its cell.
template <class T, class Idx>
struct TileCoords {
    Idx i, j, k;
    T tx, ty, tz;
};
using TilePoint = TileCoords<float, int>;
using TilePoints = TileCoords<simd::F, simd::I>;

// Rotation by 0.7 rad about the unit axis (2, 3, 6) / 7.
constexpr float R[3][3] = {{0.7840387f, -0.5233918f, 0.3336830f},
                           {0.5809814f, 0.8080344f, -0.0976777f},
                           {-0.2185036f, 0.2704467f, 0.9376112f}};

// (x, y, z) rotated and scaled by toTile (tileScale of the scale read).
template <class T>
void rotated(T px, T py, T pz, float toTile, T& x, T& y, T& z) {
    x = (R[0][0] * px + R[0][1] * py + R[0][2] * pz) * toTile;
    y = (R[1][0] * px + R[1][1] * py + R[1][2] * pz) * toTile;
    z = (R[2][0] * px + R[2][1] * py + R[2][2] * pz) * toTile;
}

TilePoint tilePoint(float px, float py, float pz, float toTile) {
    float x, y, z;
    rotated(px, py, pz, toTile, x, y, z);
    const float fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
    return {int(int64_t(fx) & (kTile - 1)),
            int(int64_t(fy) & (kTile - 1)),
            int(int64_t(fz) & (kTile - 1)),
            x - fx,
            y - fy,
            z - fz};
}

// floor(v) for |v| < 2^31 (the conversion truncates toward 0; one less where that rounded up).
simd::F floorLanes(simd::F v) {
    const simd::F t = __builtin_convertvector(__builtin_convertvector(v, simd::I), simd::F);
    return t > v ? t - 1.0f : t;
}

// False where a lane's tile coordinates are too large for the conversion (then the caller goes
// one lane at a time).
bool tilePoints(simd::F px, simd::F py, simd::F pz, float toTile, TilePoints& t) {
    simd::F x, y, z;
    rotated(px, py, pz, toTile, x, y, z);
    constexpr float kMax = 1073741824.0f;  // 2^30
    for (int l = 0; l < simd::kLanes; ++l)
        if (!(std::abs(x[l]) < kMax && std::abs(y[l]) < kMax && std::abs(z[l]) < kMax)) return false;
    const simd::F fx = floorLanes(x), fy = floorLanes(y), fz = floorLanes(z);
    t.i = __builtin_convertvector(fx, simd::I) & (kTile - 1);
    t.j = __builtin_convertvector(fy, simd::I) & (kTile - 1);
    t.k = __builtin_convertvector(fz, simd::I) & (kTile - 1);
    t.tx = x - fx;
    t.ty = y - fy;
    t.tz = z - fz;
    return true;
}

// The same for four points known to be in range (NoiseErosion::density checks every lookup of its
// lanes first), so that the erosion reads the tile with one call for either type.
TilePoints tilePoint(simd::F px, simd::F py, simd::F pz, float toTile) {
    TilePoints t;
    const bool inRange = tilePoints(px, py, pz, toTile, t);
    NEPHELE_CHECK(inRange);
    return t;
}

// The tile's value at node (i, j, k), of each lane for four.
float tileValue(const float* u, int i, int j, int k) { return u[(size_t(k) * kTile + size_t(j)) * kTile + size_t(i)]; }
simd::F tileValue(const float* u, simd::I i, simd::I j, simd::I k) {
    simd::F v;
    for (int l = 0; l < simd::kLanes; ++l) v[l] = tileValue(u, i[l], j[l], k[l]);
    return v;
}

// The erosion factor max(0, 1 - k u) at the tile's 8 nodes around t, interpolated: each node's u
// is uniform, so the interpolated factor has the expectation of f exactly (interpolating u first
// would not).
template <class T, class Idx>
T factorAt(const float* u, const TileCoords<T, Idx>& t, T k) {
    const Idx i1 = (t.i + 1) & (kTile - 1), j1 = (t.j + 1) & (kTile - 1), k1 = (t.k + 1) & (kTile - 1);
    auto f = [&](Idx i, Idx j, Idx kk) { return maxOf(T{}, 1.0f - k * tileValue(u, i, j, kk)); };
    const T f000 = f(t.i, t.j, t.k), f100 = f(i1, t.j, t.k), f010 = f(t.i, j1, t.k), f110 = f(i1, j1, t.k);
    const T f001 = f(t.i, t.j, k1), f101 = f(i1, t.j, k1), f011 = f(t.i, j1, k1), f111 = f(i1, j1, k1);
    const T c00 = f000 + t.tx * (f100 - f000), c10 = f010 + t.tx * (f110 - f010);
    const T c01 = f001 + t.tx * (f101 - f001), c11 = f011 + t.tx * (f111 - f011);
    const T c0 = c00 + t.ty * (c10 - c00), c1 = c01 + t.ty * (c11 - c01);
    return c0 + t.tz * (c1 - c0);
}

// The warp's reading of the tile at t: its value v and gradient (in tile units), trilinear.
template <class T>
struct WarpReading {
    T v, gx, gy, gz;
};
template <class T, class Idx>
WarpReading<T> warpReading(const float* u, const TileCoords<T, Idx>& t) {
    WarpReading<T> r{};
    for (int c = 0; c < 8; ++c) {
        const int di = c & 1, dj = (c >> 1) & 1, dk = c >> 2;
        const T wx = di ? t.tx : 1.0f - t.tx, wy = dj ? t.ty : 1.0f - t.ty, wz = dk ? t.tz : 1.0f - t.tz;
        const T node = tileValue(u, (t.i + di) & (kTile - 1), (t.j + dj) & (kTile - 1), (t.k + dk) & (kTile - 1));
        r.v += wx * wy * wz * node;
        r.gx += (di ? 1.0f : -1.0f) * wy * wz * node;
        r.gy += (dj ? 1.0f : -1.0f) * wx * wz * node;
        r.gz += (dk ? 1.0f : -1.0f) * wx * wy * node;
    }
    return r;
}

// The vertical warp from its reading: the height w whose base density appears at height z and
// the slope dw/dz, for amount a at scale s (warpToTile: the warp's tile nodes per km).
template <class T>
void warpFrom(const WarpReading<T>& r, T z, T a, float s, float warpToTile, T& w, T& slope) {
    const T dvdz = warpToTile * (R[0][2] * r.gx + R[1][2] * r.gy + R[2][2] * r.gz);
    const T A = kWarpAmplitude * a * s;
    slope = maxOf(T{} + kMinWarpSlope, 1.0f + A * dvdz);
    w = z + A * (r.v - 0.5f);
}

}  // namespace

template <class T>
T NoiseErosion::eroded(T rho, T x, T y, T z, T k) const {
    // Two readings of the tile, the second at 0.618 times the scale along other axes: their
    // product has no period (a single tile repeats every 4 s), and as the two are independent
    // its expectation is E[f]^2.
    const T mean = meanFactor(k);
    const auto ta = tilePoint(x, y, z, toTile_);
    const auto tb = tilePoint(y * kSecondScale + 17.3f * scale_, z * kSecondScale + 5.1f * scale_,
                              x * kSecondScale + 11.7f * scale_, toTile_);
    const T fa = factorAt(tile_, ta, k);
    const T fb = factorAt(tile_, tb, k);
    return rho * fa * fb / (mean * mean);
}

template <class T>
T NoiseErosion::strength(T rho, T a) const {
    const T thin = 1.0f - expOf(-extinctionScale_ * rho);
    return 2.0f * a * (1.0f - thin);
}

float NoiseErosion::erode(float rho, Vec3 p, float a) const {
    if (!(a > 0) || !(rho > 0) || !tile_) return rho;
    const float k = strength(rho, a);
    if (!(k > 1e-6f)) return rho;
    return eroded(rho, p.x, p.y, p.z, k);
}

float NoiseErosion::warp(Vec3 p, float a, float& slope, float& value) const {
    slope = 1.0f;
    value = 0.5f;
    if (!(a > 0) || !tile_) return p.z;
    // v at 4 times the scale, from a point shifted by half a period (another part of the tile).
    const float big = kWarpScale * scale_, shift = 0.5f * float(kCells) * big;
    const WarpReading<float> r = warpReading(tile_, tilePoint(p.x + shift, p.y + shift, p.z, warpToTile_));
    float w;
    warpFrom(r, p.z, a, scale_, warpToTile_, w, slope);
    value = r.v;
    return w;
}

float NoiseErosion::density(const Lattice& rho, Vec3 p, float a) const {
    if (!(a > 0) || !tile_) return rho.sample(p);
    float slope = 1, v = 0.5f;
    const float z = warp(p, a, slope, v);
    const float base = rho.sample({p.x, p.y, z}) * slope;
    // The erosion read at a point moved by the warp's own value: the tile's period (4 s) does not
    // show as a regular pattern in the distance. Each point's u stays uniform.
    const float shift = kUnrepeat * scale_ * (v - 0.5f);
    return erode(base, {p.x + shift, p.y - shift, p.z}, a);
}

float NoiseErosion::sunDepthOffset(const Lattice& rho, Vec3 p, Vec3 sun, float a) const {
    if (!(a > 0) || !tile_) return 0.0f;
    const Vec3 q = p + sun * (0.5f * scale_);
    return extinctionScale_ * (density(rho, q, a) - rho.sample(q));
}

simd::F NoiseErosion::erode(simd::F rho, simd::F x, simd::F y, simd::F z, simd::F a) const {
    const simd::F k = strength(rho, a);
    const simd::F out = eroded(rho, x, y, z, k);
    return a > 0.0f && rho > 0.0f && k > 1e-6f ? out : rho;
}

simd::F NoiseErosion::density(const Lattice& rho, simd::F x, simd::F y, simd::F z, simd::F a) const {
    TilePoints t;
    const float big = kWarpScale * scale_, shift = 0.5f * float(kCells) * big;
    // Every lookup's tile coordinates stay below 2^30 when this does: the erosion's second
    // reading is the furthest, at most kSecondScale (M + kUnrepeat s / 2) + 17.3 s from the
    // origin on each axis (M the largest |coordinate|), and a rotated coordinate is at most the
    // largest row sum of |R| (1.641) times that, under 2 kSecondScale M + this reach; the warp's
    // reading (a 4x coarser tile, shifted by 8 s) is well within it. tilePoints' own check below
    // catches a NaN, which the maxima here drop. eroded() relies on this check.
    const float reach = (kUnrepeat + 17.3f) * kSecondScale * scale_;
    const simd::F far =
        simd::max(simd::max(x > 0 ? x : -x, y > 0 ? y : -y), z > 0 ? z : -z) * (2.0f * kSecondScale) + reach;
    bool near = tile_ != nullptr;
    for (int l = 0; l < simd::kLanes; ++l) near = near && far[l] * toTile_ < 1073741824.0f && a[l] > 0;
    if (!near || !tilePoints(x + shift, y + shift, z, warpToTile_, t)) {
        simd::F out;
        for (int l = 0; l < simd::kLanes; ++l) out[l] = density(rho, {x[l], y[l], z[l]}, a[l]);
        return out;
    }
    const WarpReading<simd::F> r = warpReading(tile_, t);
    simd::F w, slope;
    warpFrom(r, z, a, scale_, warpToTile_, w, slope);
    // rho.sample at (x, y, w), its node coordinates four at a time.
    const simd::F fx = (x - rho.origin.x) / rho.voxel.x, fy = (y - rho.origin.y) / rho.voxel.y,
                  fz = (w - rho.origin.z) / rho.voxel.z;
    simd::F base;
    for (int l = 0; l < simd::kLanes; ++l) base[l] = rho.sampleNodes(fx[l], fy[l], fz[l]) * slope[l];
    bool any = false;  // erode leaves no cloud as it is
    for (int l = 0; l < simd::kLanes; ++l) any = any || base[l] > 0;
    if (!any) return base;
    const simd::F moved = kUnrepeat * scale_ * (r.v - 0.5f);
    return erode(base, x + moved, y - moved, z, a);
}

simd::F NoiseErosion::sunDepthOffset(const Lattice& rho, simd::F x, simd::F y, simd::F z, Vec3 sun, simd::F a) const {
    const Vec3 d = sun * (0.5f * scale_);
    const simd::F qx = x + d.x, qy = y + d.y, qz = z + d.z;
    const simd::F noisy = density(rho, qx, qy, qz, a);
    const simd::F fx = (qx - rho.origin.x) / rho.voxel.x, fy = (qy - rho.origin.y) / rho.voxel.y,
                  fz = (qz - rho.origin.z) / rho.voxel.z;
    simd::F out;
    for (int l = 0; l < simd::kLanes; ++l)
        out[l] = tile_ && a[l] > 0 ? extinctionScale_ * (noisy[l] - rho.sampleNodes(fx[l], fy[l], fz[l])) : 0.0f;
    return out;
}

}  // namespace nephele
