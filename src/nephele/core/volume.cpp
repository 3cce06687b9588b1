#include "nephele/core/volume.h"

#include "nephele/core/synthesis.h"
#include "nephele/util/check.h"
#include "nephele/util/error.h"
#include "nephele/util/limits.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

float Lattice::sample(Vec3 p) const {
    float fx = (p.x - origin.x) / voxel.x, fy = (p.y - origin.y) / voxel.y, fz = (p.z - origin.z) / voxel.z;
    if (!(fx >= 0 && fy >= 0 && fz >= 0)) return 0.0f;
    int i = int(fx), j = int(fy), k = int(fz);
    if (i >= nx - 1 || j >= ny - 1 || k >= nz - 1) return 0.0f;
    float tx = fx - float(i), ty = fy - float(j), tz = fz - float(k);
    const float* v = values.data() + index(i, j, k);
    const size_t sy = size_t(nx), sz = size_t(nx) * size_t(ny);
    float c00 = v[0] + tx * (v[1] - v[0]), c10 = v[sy] + tx * (v[sy + 1] - v[sy]);
    float c01 = v[sz] + tx * (v[sz + 1] - v[sz]), c11 = v[sz + sy] + tx * (v[sz + sy + 1] - v[sz + sy]);
    float c0 = c00 + ty * (c10 - c00), c1 = c01 + ty * (c11 - c01);
    return c0 + tz * (c1 - c0);
}

float Lattice::sampleLevel(float x, float y, int k) const {
    float fx = (x - origin.x) / voxel.x, fy = (y - origin.y) / voxel.y;
    if (!(fx >= 0 && fy >= 0) || k < 0 || k >= nz) return 0.0f;
    int i = int(fx), j = int(fy);
    if (i >= nx - 1 || j >= ny - 1) return 0.0f;
    float tx = fx - float(i), ty = fy - float(j);
    const float* v = values.data() + index(i, j, k);
    float c0 = v[0] + tx * (v[1] - v[0]), c1 = v[nx] + tx * (v[nx + 1] - v[nx]);
    return c0 + ty * (c1 - c0);
}

std::vector<WorldBall> worldBalls(const CloudModel& model) {
    const float px = float(model.pixelSizeKm);
    std::vector<WorldBall> out;
    out.reserve(model.metaballs.size());
    for (const Metaball& m : model.metaballs)
        out.push_back({{m.center[0] * px, m.center[1] * px, m.center[2] * px},
                       m.radius * px,
                       m.radius * px * model.verticalScale,
                       m.density});
    return out;
}

float exactDensity(const CloudModel& model, const std::vector<WorldBall>& balls, Vec3 p) {
    const float toPixel = float(1.0 / model.pixelSizeKm);
    return detailAt(model, p.x * toPixel, p.y * toPixel) * exactDensity(balls, p);
}

float exactDensity(const std::vector<WorldBall>& balls, Vec3 p) {
    float sum = 0;
    for (const WorldBall& b : balls) {
        float dx = (p.x - b.center.x) / b.radiusKm, dy = (p.y - b.center.y) / b.radiusKm,
              dz = (p.z - b.center.z) / b.halfHeightKm;
        sum += b.density * fieldFunction(dx * dx + dy * dy + dz * dz);
    }
    return sum;
}

namespace {

struct Extent {
    float x0, y0, x1, y1, top;
};

Extent modelExtent(const std::vector<WorldBall>& balls, const CloudModel& model) {
    const float px = float(model.pixelSizeKm);
    Extent e{0, 0, float(model.width) * px, float(model.height) * px, 0};
    for (const WorldBall& b : balls) {
        e.x0 = std::min(e.x0, b.center.x - b.radiusKm);
        e.x1 = std::max(e.x1, b.center.x + b.radiusKm);
        e.y0 = std::min(e.y0, b.center.y - b.radiusKm);
        e.y1 = std::max(e.y1, b.center.y + b.radiusKm);
        e.top = std::max(e.top, b.center.z + b.halfHeightKm);
    }
    return e;
}

}  // namespace

Spacing latticeSpacing(const CloudModel& model, const VolumeOptions& options) {
    const std::vector<WorldBall> balls = worldBalls(model);
    const float px = float(model.pixelSizeKm);
    const Extent e = modelExtent(balls, model);
    const float x0 = e.x0, y0 = e.y0, x1 = e.x1, y1 = e.y1;
    float top = e.top;
    std::vector<float> halfHeights;
    for (const WorldBall& b : balls) halfHeights.push_back(b.halfHeightKm);
    // Spacing: horizontally the pixel size; vertically a third of the 10th-percentile metaball
    // half-height (the thin ones still get a few nodes); both grow together until it fits.
    float hx = options.voxelKm > 0 ? options.voxelKm : px;
    float hz = options.voxelZKm;
    if (hz <= 0) {
        float thin = 1.0f;
        if (!halfHeights.empty()) {
            auto at = halfHeights.begin() + halfHeights.size() / 10;
            std::nth_element(halfHeights.begin(), at, halfHeights.end());
            thin = *at;
        }
        hz = std::max(thin / 3.0f, top / 256.0f);
    }
    top = std::max(top, hz);
    auto count = [&](float sx, float sz) {
        return (std::ceil((x1 - x0) / sx) + 3) * (std::ceil((y1 - y0) / sx) + 3) * (std::ceil(top / sz) + 3);
    };
    // Too many nodes: coarsen the vertical spacing first (down to 64 levels), then both.
    while (count(hx, hz) > double(options.maxNodes) && top / hz > 64.0f) hz *= 1.1f;
    while (count(hx, hz) > double(options.maxNodes)) {
        hx *= 1.1f;
        hz *= 1.1f;
    }

    return {hx, hz};
}

void applyDetail(Lattice& L, const CloudModel& model) {
    if (model.detail.empty()) return;
    const float toPixel = float(1.0 / model.pixelSizeKm);
    tbb::parallel_for(0, L.ny, [&](int j) {
        const float y = (L.origin.y + float(j) * L.voxel.y) * toPixel;
        for (int i = 0; i < L.nx; ++i) {
            const float d = detailAt(model, (L.origin.x + float(i) * L.voxel.x) * toPixel, y);
            if (d == 1.0f) continue;
            for (int k = 0; k < L.nz; ++k) L.values[L.index(i, j, k)] *= d;
        }
    });
}

Lattice buildDensityLattice(const CloudModel& model, const VolumeOptions& options) {
    const std::vector<WorldBall> balls = worldBalls(model);
    const Extent e = modelExtent(balls, model);
    const float x0 = e.x0, y0 = e.y0, x1 = e.x1, y1 = e.y1;
    const Spacing spacing = latticeSpacing(model, options);
    const float hx = spacing.horizontal, hz = spacing.vertical;
    const float top = std::max(e.top, hz);
    Lattice L;
    L.voxel = {hx, hx, hz};
    L.origin = {x0 - hx, y0 - hx, 0.0f};
    L.nx = int(std::ceil((x1 - x0) / hx)) + 3;
    L.ny = int(std::ceil((y1 - y0) / hx)) + 3;
    L.nz = int(std::ceil(top / hz)) + 3;
    requireMemory(fmt::format("the density lattice ({} x {} x {} nodes)", L.nx, L.ny, L.nz),
                  uint64_t(L.nx) * uint64_t(L.ny) * uint64_t(L.nz) * sizeof(float));
    L.values.assign(size_t(L.nx) * size_t(L.ny) * size_t(L.nz), 0.0f);

    // Splat each metaball over the nodes of its box. Rows of nodes (in y) are shared out in
    // bands; each band adds its metaballs in model order, so the sums do not depend on threads.
    constexpr int kBand = 8;
    const int bands = (L.ny + kBand - 1) / kBand;
    std::vector<std::vector<uint32_t>> byBand(static_cast<size_t>(bands));
    for (size_t b = 0; b < balls.size(); ++b) {
        int j0 = std::max(0, int(std::floor((balls[b].center.y - balls[b].radiusKm - L.origin.y) / hx)));
        int j1 = std::min(L.ny - 1, int(std::ceil((balls[b].center.y + balls[b].radiusKm - L.origin.y) / hx)));
        for (int band = j0 / kBand; band <= j1 / kBand; ++band) byBand[size_t(band)].push_back(uint32_t(b));
    }
    tbb::parallel_for(0, bands, [&](int band) {
        int jb = band * kBand, je = std::min(L.ny, jb + kBand);
        for (uint32_t bi : byBand[size_t(band)]) {
            const WorldBall& b = balls[bi];
            float invR2 = 1.0f / (b.radiusKm * b.radiusKm), invH2 = 1.0f / (b.halfHeightKm * b.halfHeightKm);
            int i0 = std::max(0, int(std::floor((b.center.x - b.radiusKm - L.origin.x) / hx)));
            int i1 = std::min(L.nx - 1, int(std::ceil((b.center.x + b.radiusKm - L.origin.x) / hx)));
            int j0 = std::max(jb, int(std::floor((b.center.y - b.radiusKm - L.origin.y) / hx)));
            int j1 = std::min(je - 1, int(std::ceil((b.center.y + b.radiusKm - L.origin.y) / hx)));
            int k0 = std::max(0, int(std::floor((b.center.z - b.halfHeightKm) / hz)));
            int k1 = std::min(L.nz - 1, int(std::ceil((b.center.z + b.halfHeightKm) / hz)));
            for (int k = k0; k <= k1; ++k) {
                float dz = float(k) * hz - b.center.z, sz = dz * dz * invH2;
                if (sz >= 1) continue;
                for (int j = j0; j <= j1; ++j) {
                    float dy = L.origin.y + float(j) * hx - b.center.y, syz = sz + dy * dy * invR2;
                    if (syz >= 1) continue;
                    float* row = L.values.data() + L.index(0, j, k);
                    for (int i = i0; i <= i1; ++i) {
                        float dx = L.origin.x + float(i) * hx - b.center.x;
                        row[i] += b.density * fieldFunction(syz + dx * dx * invR2);
                    }
                }
            }
        }
    });
    applyDetail(L, model);
    return L;
}

SunDepth buildSunDepth(const Lattice& density, Vec3 sun, float extinction) {
    NEPHELE_CHECK(sun.z > 0);  // callers trace the sun's light only when it is above the horizon
    SunDepth out;
    out.shearX = sun.x / sun.z;
    out.shearY = sun.y / sun.z;
    // The sun rays through every lattice node meet the ground within the lattice's footprint
    // shifted by -top * shear: that is the range of (u, v) to cover.
    const Vec3 hi = density.upper();
    const float shiftX = -hi.z * out.shearX, shiftY = -hi.z * out.shearY;
    Lattice& S = out.sheared;
    S.voxel = density.voxel;
    S.origin = {density.origin.x + std::min(0.0f, shiftX), density.origin.y + std::min(0.0f, shiftY), 0.0f};
    S.nx = density.nx + int(std::ceil(std::abs(shiftX) / S.voxel.x)) + 1;
    S.ny = density.ny + int(std::ceil(std::abs(shiftY) / S.voxel.y)) + 1;
    S.nz = density.nz;
    // A low sun shears the lattice far: its size grows as 1 / tan(elevation).
    requireMemory(fmt::format("the sun's optical-depth lattice ({} x {} x {} nodes)", S.nx, S.ny, S.nz),
                  uint64_t(S.nx) * uint64_t(S.ny) * uint64_t(S.nz) * sizeof(float));
    S.values.assign(size_t(S.nx) * size_t(S.ny) * size_t(S.nz), 0.0f);
    const float hz = density.voxel.z, step = hz / sun.z;
    const float scale = 0.5f * extinction * step;
    tbb::parallel_for(0, S.ny, [&](int j) {
        const float v = S.origin.y + float(j) * S.voxel.y;
        for (int i = 0; i < S.nx; ++i) {
            const float u = S.origin.x + float(i) * S.voxel.x;
            double tau = 0;
            float above = 0;  // density at the level above
            for (int k = S.nz - 1; k >= 0; --k) {
                float z = float(k) * hz;
                float rho = density.sampleLevel(u + z * out.shearX, v + z * out.shearY, k);
                if (k < S.nz - 1) tau += double(scale) * (rho + above);
                above = rho;
                S.values[S.index(i, j, k)] = float(tau);
            }
        }
    });
    return out;
}

MacroGrid buildMacroGrid(const Lattice& d) {
    MacroGrid g;
    const int B = MacroGrid::kBlock;
    g.bx = (d.nx - 1 + B - 1) / B;
    g.by = (d.ny - 1 + B - 1) / B;
    g.bz = (d.nz - 1 + B - 1) / B;
    g.maxValue.assign(size_t(g.bx) * size_t(g.by) * size_t(g.bz), 0.0f);
    tbb::parallel_for(0, g.bz, [&](int bk) {
        for (int bj = 0; bj < g.by; ++bj)
            for (int bi = 0; bi < g.bx; ++bi) {
                float m = 0;
                for (int k = bk * B; k <= std::min(d.nz - 1, bk * B + B); ++k)
                    for (int j = bj * B; j <= std::min(d.ny - 1, bj * B + B); ++j)
                        for (int i = bi * B; i <= std::min(d.nx - 1, bi * B + B); ++i)
                            m = std::max(m, d.values[d.index(i, j, k)]);
                g.maxValue[(size_t(bk) * size_t(g.by) + size_t(bj)) * size_t(g.bx) + size_t(bi)] = m;
            }
    });
    return g;
}

double maxColumnIntegral(const CloudModel& model) {
    CloudModel m = model;
    m.synthesis.kappa1 = 0;
    m.synthesis.gain = 1;
    std::vector<float> zero(size_t(model.width) * size_t(model.height), 0.0f);
    std::vector<float> column = synthesize(m, zero);  // sum q F in pixels, vertical rays
    double best = 0;
    for (float v : column) best = std::max(best, double(v));
    return best * model.pixelSizeKm * model.verticalScale;
}

float defaultExtinction(const CloudModel& model) {
    double column = maxColumnIntegral(model);
    return column > 0 ? float(8.0 / column) : 1.0f;
}

}  // namespace nephele
