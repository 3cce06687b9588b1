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

Bounds densityBounds(const CloudModel& model) {
    const Extent e = modelExtent(worldBalls(model), model);
    return {{e.x0, e.y0, 0.0f}, {e.x1, e.y1, e.top}};
}

Spacing latticeSpacing(const CloudModel& model, const VolumeOptions& options) {
    // The coarsening below needs a budget it can reach (a lattice has at least 4^3 nodes).
    if (options.maxNodes < 64)
        throw Error(fmt::format("a density lattice needs a budget of at least 64 nodes, got {}", options.maxNodes));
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
    // A view whose pixels are much coarser (by 8x or more): horizontally the spacing times the
    // largest power of two up to half their footprint (so views of about the same size share a
    // lattice), vertically as is. Below 8x the lattice is kept, so that a render still samples
    // the field the export writes (docs/light-check.md compares the two at 5x).
    if (options.voxelKm <= 0 && options.footprintKm >= 8.0f * hx) {
        float coarse = hx;
        while (2.0f * coarse <= 0.5f * options.footprintKm) coarse *= 2.0f;
        return {coarse, hz, true};
    }
    return {hx, hz};
}

void applyDetail(Lattice& L, const CloudModel& model, bool average) {
    if (model.detail.empty()) return;
    const float toPixel = float(1.0 / model.pixelSizeKm);
    // D at a node, or its mean over the node's cell (n x n samples at most a pixel apart).
    const int n = average ? std::max(1, int(std::ceil(L.voxel.x * toPixel))) : 1;
    auto factor = [&](float x, float y) {
        if (n == 1) return detailAt(model, x, y);
        const float cell = L.voxel.x * toPixel;
        double sum = 0;
        for (int b = 0; b < n; ++b)
            for (int a = 0; a < n; ++a)
                sum += detailAt(model, x + cell * ((float(a) + 0.5f) / float(n) - 0.5f),
                                y + cell * ((float(b) + 0.5f) / float(n) - 0.5f));
        return float(sum / double(n * n));
    };
    const BlockMask& M = L.occupied;
    const int B = BlockMask::kBlock;
    tbb::parallel_for(0, L.ny, [&](int j) {
        const float y = (L.origin.y + float(j) * L.voxel.y) * toPixel;
        const int bj = M.empty() ? 0 : std::min(j / B, M.by - 1);
        for (int i = 0; i < L.nx; ++i) {
            // Only the nodes of occupied blocks can be non-zero: each node is looked up in the
            // block it starts (its "home"), which every non-zero node's box marks.
            const int bi = M.empty() ? 0 : std::min(i / B, M.bx - 1);
            if (!M.empty()) {
                bool any = false;
                for (int bk = 0; bk < M.bz && !any; ++bk) any = M.at(bi, bj, bk);
                if (!any) continue;
            }
            const float d = factor((L.origin.x + float(i) * L.voxel.x) * toPixel, y);
            if (d == 1.0f) continue;
            if (M.empty()) {
                for (int k = 0; k < L.nz; ++k) L.values[L.index(i, j, k)] *= d;
                continue;
            }
            for (int bk = 0; bk < M.bz; ++bk) {
                if (!M.at(bi, bj, bk)) continue;
                const int kEnd = bk == M.bz - 1 ? L.nz : bk * B + B;
                for (int k = bk * B; k < kEnd; ++k) L.values[L.index(i, j, k)] *= d;
            }
        }
    });
}

Lattice buildDensityLattice(const CloudModel& model, const VolumeOptions& options) {
    return buildDensityLatticeAt(model, latticeSpacing(model, options));
}

Lattice buildDensityLatticeAt(const CloudModel& model, const Spacing& spacing) {
    std::vector<WorldBall> balls = worldBalls(model);
    const float hx = spacing.horizontal, hz = spacing.vertical;
    // A lattice coarsened for a small image is prefiltered: a metaball narrower than 1.5
    // spacings, which the nodes would catch or miss depending on where it falls, is widened to
    // that at a density that keeps its integral over each level (R^2 q). (At 1 spacing the sum
    // over the nodes still misses the mass by 5% on the unit test's field; at 1.5 by 0.5%.)
    const bool prefilter = spacing.prefiltered;
    if (prefilter)
        for (WorldBall& b : balls)
            if (const float wide = 1.5f * hx; b.radiusKm < wide) {
                b.density *= (b.radiusKm / wide) * (b.radiusKm / wide);
                b.radiusKm = wide;
            }
    const Extent e = modelExtent(balls, model);
    const float x0 = e.x0, y0 = e.y0, x1 = e.x1, y1 = e.y1;
    const float top = std::max(e.top, hz);
    Lattice L;
    L.voxel = {hx, hx, hz};
    L.origin = {x0 - hx, y0 - hx, 0.0f};
    L.nx = int(std::ceil((x1 - x0) / hx)) + 3;
    L.ny = int(std::ceil((y1 - y0) / hx)) + 3;
    L.nz = int(std::ceil(top / hz)) + 3;
    requireMemory(fmt::format("the density lattice ({} x {} x {} nodes)", L.nx, L.ny, L.nz),
                  uint64_t(L.nx) * uint64_t(L.ny) * uint64_t(L.nz) * sizeof(float));
    L.values.resize(size_t(L.nx) * size_t(L.ny) * size_t(L.nz));  // zeros, untouched (zero_alloc.h)

    // The node box of each metaball (the nodes its splat may write), and the blocks it marks.
    struct NodeBox {
        int i0, i1, j0, j1, k0, k1;
    };
    std::vector<NodeBox> boxes(balls.size());
    BlockMask& M = L.occupied;
    const int B = BlockMask::kBlock;
    M.bx = (L.nx - 1 + B - 1) / B;
    M.by = (L.ny - 1 + B - 1) / B;
    M.bz = (L.nz - 1 + B - 1) / B;
    M.marked.assign(size_t(M.bx) * size_t(M.by) * size_t(M.bz), 0);
    // Block c covers nodes B c .. B c + B: it meets nodes a .. b when ceil(a / B) - 1 <= c <= b / B.
    auto first = [&](int a) { return std::max(0, (a + B - 1) / B - 1); };
    for (size_t b = 0; b < balls.size(); ++b) {
        const WorldBall& w = balls[b];
        NodeBox& n = boxes[b];
        n.i0 = std::max(0, int(std::floor((w.center.x - w.radiusKm - L.origin.x) / hx)));
        n.i1 = std::min(L.nx - 1, int(std::ceil((w.center.x + w.radiusKm - L.origin.x) / hx)));
        n.j0 = std::max(0, int(std::floor((w.center.y - w.radiusKm - L.origin.y) / hx)));
        n.j1 = std::min(L.ny - 1, int(std::ceil((w.center.y + w.radiusKm - L.origin.y) / hx)));
        n.k0 = std::max(0, int(std::floor((w.center.z - w.halfHeightKm) / hz)));
        n.k1 = std::min(L.nz - 1, int(std::ceil((w.center.z + w.halfHeightKm) / hz)));
        if (n.i0 > n.i1 || n.j0 > n.j1 || n.k0 > n.k1) continue;
        for (int ck = first(n.k0); ck <= std::min(M.bz - 1, n.k1 / B); ++ck)
            for (int cj = first(n.j0); cj <= std::min(M.by - 1, n.j1 / B); ++cj)
                for (int ci = first(n.i0); ci <= std::min(M.bx - 1, n.i1 / B); ++ci)
                    M.marked[(size_t(ck) * size_t(M.by) + size_t(cj)) * size_t(M.bx) + size_t(ci)] = 1;
    }

    // Splat each metaball over the nodes of its box. Rows of nodes (in y) are shared out in
    // bands; each band adds its metaballs in model order, so the sums do not depend on threads.
    constexpr int kBand = 8;
    const int bands = (L.ny + kBand - 1) / kBand;
    std::vector<std::vector<uint32_t>> byBand(static_cast<size_t>(bands));
    for (size_t b = 0; b < balls.size(); ++b)
        for (int band = boxes[b].j0 / kBand; band <= boxes[b].j1 / kBand; ++band)
            byBand[size_t(band)].push_back(uint32_t(b));
    tbb::parallel_for(0, bands, [&](int band) {
        int jb = band * kBand, je = std::min(L.ny, jb + kBand);
        for (uint32_t bi : byBand[size_t(band)]) {
            const WorldBall& b = balls[bi];
            float invR2 = 1.0f / (b.radiusKm * b.radiusKm), invH2 = 1.0f / (b.halfHeightKm * b.halfHeightKm);
            const NodeBox& n = boxes[bi];
            const int i0 = n.i0, i1 = n.i1, j0 = std::max(jb, n.j0), j1 = std::min(je - 1, n.j1), k0 = n.k0, k1 = n.k1;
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
    applyDetail(L, model, prefilter);
    return L;
}

Lattice columnAbove(const Lattice& density, float scale, int stride) {
    NEPHELE_CHECK(stride >= 1);
    const Lattice& L = density;
    Lattice out;
    out.nx = (L.nx - 1 + stride - 1) / stride + 1;
    out.ny = (L.ny - 1 + stride - 1) / stride + 1;
    out.nz = L.nz;
    out.origin = L.origin;
    out.voxel = {L.voxel.x * float(stride), L.voxel.y * float(stride), L.voxel.z};
    out.values.resize(size_t(out.nx) * size_t(out.ny) * size_t(out.nz));  // zeros (zero_alloc.h)
    const double half = 0.5 * double(scale) * double(L.voxel.z);
    // Density's nodes under the coarse ones. Rows in parallel, each down all its levels with a
    // running sum per column (no barrier between levels, as buildSunDepth).
    const int inX = (L.nx - 1) / stride + 1, inY = (L.ny - 1) / stride + 1;
    tbb::parallel_for(0, inY, [&](int j) {
        std::vector<double> sum(size_t(inX), 0.0);
        for (int k = L.nz - 1; k >= 0; --k) {
            const float* here = L.values.data() + L.index(0, j * stride, k);
            if (k < L.nz - 1) {
                const float* upper = L.values.data() + L.index(0, j * stride, k + 1);
                for (int i = 0; i < inX; ++i) sum[size_t(i)] += half * double(here[i * stride] + upper[i * stride]);
            }
            float* dst = out.values.data() + out.index(0, j, k);
            for (int i = 0; i < inX; ++i) dst[i] = float(sum[size_t(i)]);
        }
    });
    return out;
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
    S.values.resize(size_t(S.nx) * size_t(S.ny) * size_t(S.nz));  // every node is written below
    const float hz = density.voxel.z, step = hz / sun.z;
    const double scale = 0.5 * double(extinction) * double(step);
    // Node (i, j) of level k samples the density level at cell (i + ox, j + oy) with weights
    // (tx, ty): the ray's point (u + z shearX, v + z shearY) in the density's cells, the same
    // for every ray of the level.
    struct Level {
        int ox, oy, i0, i1;  // nodes i0 <= i < i1 have their cell inside the density lattice
        float tx, ty;
    };
    std::vector<Level> levels(static_cast<size_t>(S.nz));
    for (int k = 0; k < S.nz; ++k) {
        const double z = double(k) * double(hz);
        const double cx = (double(S.origin.x) + z * double(out.shearX) - double(density.origin.x)) / double(S.voxel.x);
        const double cy = (double(S.origin.y) + z * double(out.shearY) - double(density.origin.y)) / double(S.voxel.y);
        Level& l = levels[size_t(k)];
        l.ox = int(std::floor(cx));
        l.oy = int(std::floor(cy));
        l.tx = float(cx - std::floor(cx));
        l.ty = float(cy - std::floor(cy));
        l.i0 = std::clamp(-l.ox, 0, S.nx);
        l.i1 = std::clamp(density.nx - 1 - l.ox, l.i0, S.nx);
    }
    // Rows of rays are independent: each row runs down all its levels (no barrier between levels).
    tbb::parallel_for(0, S.ny, [&](int j) {
        std::vector<double> tau(size_t(S.nx), 0.0);    // the sums down to the current level
        std::vector<float> above(size_t(S.nx), 0.0f);  // the density sampled on the level above
        for (int k = S.nz - 1; k >= 0; --k) {
            const Level& l = levels[size_t(k)];
            float* dst = S.values.data() + S.index(0, j, k);
            const int jj = j + l.oy;
            const bool rowInside = jj >= 0 && jj <= density.ny - 2;
            const float* r0 = rowInside ? density.values.data() + density.index(0, jj, k) : nullptr;
            const float* r1 = rowInside ? r0 + density.nx : nullptr;
            const bool first = k == S.nz - 1;
            for (int i = 0; i < S.nx; ++i) {
                float rho = 0;
                if (rowInside && i >= l.i0 && i < l.i1) {
                    const int ii = i + l.ox;
                    const float a = r0[ii] + l.tx * (r0[ii + 1] - r0[ii]), b = r1[ii] + l.tx * (r1[ii + 1] - r1[ii]);
                    rho = a + l.ty * (b - a);
                }
                if (!first) tau[size_t(i)] += scale * double(rho + above[size_t(i)]);
                above[size_t(i)] = rho;
                dst[i] = float(tau[size_t(i)]);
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
                // A block outside the occupied ones holds zeros only (its maximum stays 0).
                if (!d.occupied.empty() && !d.occupied.at(bi, bj, bk)) continue;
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
