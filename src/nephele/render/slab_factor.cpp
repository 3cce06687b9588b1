#include "nephele/render/slab_factor.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace nephele {

namespace {
#include "nephele/render/slab_table.inc"

static_assert(sizeof(kSlabFactor[0]) / sizeof(kSlabFactor[0][0]) == kSlabTcCount);
constexpr int kSlabPhiCount = int(sizeof(kSlabFactor[0][0][0]) / sizeof(float));
constexpr float kSlabPhiStepDeg = 180.0f / float(kSlabPhiCount - 1);

// Where x lies in the increasing knots: the lower index and the fraction toward the next, clamped
// to the ends. Without a branch on the knots (a lit face's slab reads the table at every sample,
// and a search's branches mispredict there).
template <size_t N>
void bracket(const std::array<float, N>& knots, float x, int& i, float& f) {
    x = std::clamp(x, knots[0], knots[N - 1]);
    i = 0;
    for (size_t n = 1; n + 1 < N; ++n) i += knots[n] < x ? 1 : 0;
    f = std::clamp((x - knots[size_t(i)]) / (knots[size_t(i) + 1] - knots[size_t(i)]), 0.0f, 1.0f);
}
}  // namespace

float SlabRow::at(float tc) const {
    const float l = std::log2(std::max(tc, 1e-30f)) - float(kSlabLog2TcMin);
    if (!(l > 0)) return factor[0];
    if (l >= float(kSlabTcCount - 1)) return factor[kSlabTcCount - 1];
    const int i = int(l);
    const float f = l - float(i);
    return factor[size_t(i)] + f * (factor[size_t(i) + 1] - factor[size_t(i)]);
}

bool slabTableApplies(float g, float albedo) {
    return std::abs(g - kSlabG) < 1e-4f && std::abs(albedo - kSlabAlbedo) < 1e-4f;
}

namespace {
// acos to within 7e-5 radians (Abramowitz and Stegun 4.4.45), a few times faster than std::acos:
// a lit face's slab reads the table at every sample.
float fastAcos(float x) {
    const float a = std::abs(x);
    const float r = std::sqrt(1.0f - a) * (1.5707288f + a * (-0.2121144f + a * (0.0742610f - 0.0187293f * a)));
    return x >= 0 ? r : std::numbers::pi_v<float> - r;
}

// Where a slab's sun, view and azimuth lie in the table: the lower knots and the fractions
// toward the next; blend the weight of the table against 1 (the view toward the horizon).
struct SlabCell {
    int i = 0, k = 0, a = 0;
    float fi = 0, fk = 0, fa = 0, blend = 0;
};
SlabCell slabCell(float mu0, float mu, float cosPhi) {
    SlabCell c;
    c.blend = std::min(1.0f, mu / kSlabMu[0]);
    bracket(kSlabMu0, std::clamp(mu0, kSlabMu0[0], 1.0f), c.i, c.fi);
    bracket(kSlabMu, std::clamp(mu, kSlabMu[0], 1.0f), c.k, c.fk);
    const float phi = fastAcos(std::clamp(cosPhi, -1.0f, 1.0f)) * (180.0f / std::numbers::pi_v<float>);
    c.a = std::min(int(phi / kSlabPhiStepDeg), kSlabPhiCount - 2);
    c.fa = std::clamp(phi / kSlabPhiStepDeg - float(c.a), 0.0f, 1.0f);
    return c;
}
// The table at thickness index j, interpolated over the cell's sun, view and azimuth.
float slabAt(const SlabCell& c, int j) {
    float v = 0;
    for (int di = 0; di < 2; ++di)
        for (int dk = 0; dk < 2; ++dk)
            for (int da = 0; da < 2; ++da) {
                const float w = (di ? c.fi : 1 - c.fi) * (dk ? c.fk : 1 - c.fk) * (da ? c.fa : 1 - c.fa);
                if (w != 0) v += w * kSlabFactor[c.i + di][j][c.k + dk][c.a + da];
            }
    return 1.0f + c.blend * (v - 1.0f);
}
}  // namespace

SlabRow slabRow(float mu0, float mu, float cosPhi) {
    SlabRow row;
    if (!(mu > 0)) return row;
    const SlabCell c = slabCell(mu0, mu, cosPhi);
    for (int j = 0; j < kSlabTcCount; ++j) row.factor[size_t(j)] = slabAt(c, j);
    return row;
}

float slabFactor(float mu0, float mu, float cosPhi, float tc) {
    if (!(mu > 0)) return 1.0f;
    const SlabCell c = slabCell(mu0, mu, cosPhi);
    const float l = std::clamp(std::log2(std::max(tc, 1e-30f)) - float(kSlabLog2TcMin), 0.0f, float(kSlabTcCount - 1));
    const int j = std::min(int(l), kSlabTcCount - 2);
    const float f = l - float(j);
    // The eight corners around (sun, view, azimuth), each linear in log2 tc between j and j + 1.
    const float w[2][2][2] = {
        {{(1 - c.fi) * (1 - c.fk) * (1 - c.fa), (1 - c.fi) * (1 - c.fk) * c.fa},
         {(1 - c.fi) * c.fk * (1 - c.fa), (1 - c.fi) * c.fk * c.fa}},
        {{c.fi * (1 - c.fk) * (1 - c.fa), c.fi * (1 - c.fk) * c.fa}, {c.fi * c.fk * (1 - c.fa), c.fi * c.fk * c.fa}}};
    float v = 0;
    for (int di = 0; di < 2; ++di)
        for (int dk = 0; dk < 2; ++dk)
            for (int da = 0; da < 2; ++da) {
                const float lo = kSlabFactor[c.i + di][j][c.k + dk][c.a + da];
                const float hi = kSlabFactor[c.i + di][j + 1][c.k + dk][c.a + da];
                v += w[di][dk][da] * (lo + f * (hi - lo));
            }
    return 1.0f + c.blend * (v - 1.0f);
}

SlabTable slabTable() {
    SlabTable t;
    t.g = kSlabG;
    t.albedo = kSlabAlbedo;
    t.log2TcMin = kSlabLog2TcMin;
    t.tcCount = kSlabTcCount;
    t.phiCount = kSlabPhiCount;
    t.mu0.assign(kSlabMu0.begin(), kSlabMu0.end());
    t.mu.assign(kSlabMu.begin(), kSlabMu.end());
    for (size_t i = 0; i < kSlabMu0.size(); ++i)
        for (int a = 0; a < kSlabPhiCount; ++a)
            for (size_t k = 0; k < kSlabMu.size(); ++k)
                for (int j = 0; j < kSlabTcCount; ++j) t.factors.push_back(kSlabFactor[i][j][k][a]);
    return t;
}

}  // namespace nephele
