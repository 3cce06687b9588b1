#include "nephele/render/atmosphere.h"

#include "nephele/util/simd.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/parallel_for.h>

namespace nephele {

namespace {
constexpr float kPi = std::numbers::pi_v<float>;

Vec3 expV(Vec3 v) { return {std::exp(-v.x), std::exp(-v.y), std::exp(-v.z)}; }
Vec3 mul(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
}  // namespace

AirDensity Atmosphere::density(float h) const {
    return {std::exp(-std::max(h, 0.0f) / rayleighScaleKm), std::exp(-std::max(h, 0.0f) / mieScaleKm),
            std::max(0.0f, 1.0f - std::abs(h - ozoneCentreKm) / ozoneHalfWidthKm)};
}
Vec3 Atmosphere::rayleigh(const AirDensity& d) const { return rayleighScattering * d.rayleigh; }
float Atmosphere::mie(const AirDensity& d) const { return mieScattering * d.mie; }
Vec3 Atmosphere::extinction(const AirDensity& d) const {
    const float m = mieExtinction * d.mie;
    return rayleigh(d) + Vec3{m, m, m} + ozoneAbsorption * d.ozone;
}
Vec3 Atmosphere::extinction(float h) const { return extinction(density(h)); }

const Atmosphere& earthAtmosphere() {
    static const Atmosphere a;
    return a;
}

float rayleighPhase(float c) { return 3.0f / (16.0f * kPi) * (1.0f + c * c); }
float miePhase(float c, float g) {
    const float g2 = g * g, d = 1.0f + g2 - 2.0f * g * c;
    return 3.0f / (8.0f * kPi) * (1.0f - g2) * (1.0f + c * c) / ((2.0f + g2) * d * std::sqrt(d));
}

bool intersectSphere(Vec3 o, Vec3 d, float radius, float& t0, float& t1) {
    // Solve |o + t d|^2 = r^2 in double: o is thousands of km from the centre.
    const double b = double(o.x) * d.x + double(o.y) * d.y + double(o.z) * d.z;
    const double c = double(o.x) * o.x + double(o.y) * o.y + double(o.z) * o.z - double(radius) * radius;
    const double disc = b * b - c;
    if (disc < 0) return false;
    const double s = std::sqrt(disc);
    t0 = float(-b - s);
    t1 = float(-b + s);
    return true;
}

Vec3 opticalDepthToTop(const Atmosphere& a, float h, float mu, int steps) {
    const float r = a.groundRadiusKm + h;
    // Distance to the ground and to the top along mu, from the planet-centred geometry.
    const double disc = double(r) * r * (double(mu) * mu - 1.0) + double(a.groundRadiusKm) * a.groundRadiusKm;
    if (mu < 0 && disc >= 0) return {INFINITY, INFINITY, INFINITY};
    const double top = a.groundRadiusKm + a.topKm;
    const double length =
        -double(r) * mu + std::sqrt(std::max(0.0, double(r) * r * (double(mu) * mu - 1.0) + top * top));
    steps += steps % 2;  // Simpson's rule pairs the steps
    const double dx = length / steps;
    Vec3 sum{0, 0, 0};
    for (int i = 0; i <= steps; ++i) {
        const double t = i * dx;
        const double ri = std::sqrt(t * t + 2.0 * r * mu * t + double(r) * r);
        const float w = (i == 0 || i == steps) ? 1.0f : (i % 2 == 1 ? 4.0f : 2.0f);
        sum = sum + a.extinction(float(ri - a.groundRadiusKm)) * w;
    }
    return sum * float(dx / 3.0);
}

// Rows: altitude with u = sqrt(h / top) (finer near the ground); columns: x in [-1, 1] with
// mu = x |x| (finer near the horizon, where transmittance changes fastest).
TransmittanceTable::TransmittanceTable(const Atmosphere& a)
    : atmosphere_(a), table_(size_t(kH) * kMu), rowDone_(new std::once_flag[kH]) {}

const Vec3* TransmittanceTable::row(int i) const {
    std::call_once(rowDone_[size_t(i)], [&] {
        const Atmosphere& a = atmosphere_;
        const float u = float(i) / float(kH - 1), h = u * u * a.topKm;
        for (int j = 0; j < kMu; ++j) {
            const float x = -1.0f + 2.0f * float(j) / float(kMu - 1), mu = x * std::abs(x);
            const Vec3 tau = opticalDepthToTop(a, h, mu, kTransmittanceSteps);
            table_[size_t(i) * kMu + size_t(j)] = std::isfinite(tau.x) ? expV(tau) : Vec3{0, 0, 0};
        }
    });
    return table_.data() + size_t(i) * kMu;
}

void TransmittanceTable::computeAll() const {
    if (complete_.load(std::memory_order_acquire)) return;
    tbb::parallel_for(0, kH, [&](int i) { row(i); });
    complete_.store(true, std::memory_order_release);
}

Vec3 TransmittanceTable::at(float h, float mu) const {
    const float u = std::sqrt(std::clamp(h / atmosphere_.topKm, 0.0f, 1.0f)) * float(kH - 1);
    mu = std::clamp(mu, -1.0f, 1.0f);
    const float x = (mu >= 0 ? std::sqrt(mu) : -std::sqrt(-mu));
    const float v = (x + 1.0f) * 0.5f * float(kMu - 1);
    const int i = std::min(int(u), kH - 2), j = std::min(int(v), kMu - 2);
    const float fu = u - float(i), fv = v - float(j);
    const Vec3* base = complete_.load(std::memory_order_acquire) ? table_.data() : nullptr;
    const Vec3 *r0 = base ? base + size_t(i) * kMu : row(i), *r1 = base ? r0 + kMu : row(i + 1);
    const Vec3 top = r0[j] * (1 - fv) + r0[j + 1] * fv, bottom = r1[j] * (1 - fv) + r1[j + 1] * fv;
    return top * (1 - fu) + bottom * fu;
}

const TransmittanceTable& earthTransmittance() {
    static const TransmittanceTable table(earthAtmosphere());
    return table;
}

AirLight integrateAir(const TransmittanceTable& table, Vec3 o, Vec3 d, float t0, float t1, Vec3 sun, int steps) {
    using simd::F;
    AirLight out;
    if (!(t1 > t0)) return out;
    const Atmosphere& a = table.atmosphere();
    const float cosTheta = dot(d, sun);
    const float pr = rayleighPhase(cosTheta), pm = miePhase(cosTheta, a.mieG);
    const float dt = (t1 - t0) / float(steps);
    Vec3 depth{0, 0, 0};  // optical depth from t0 to the current point
    // Four samples at a time: their heights, the two density profiles (Atmosphere::density's
    // values, its exponentials four at once) and the transmittance from t0 to each midpoint;
    // the optical depth and the light are summed in order along the ray, one sample at a time.
    for (int first = 0; first < steps; first += simd::kLanes) {
        const int lanes = std::min(simd::kLanes, steps - first);
        const F index = F{float(first), float(first + 1), float(first + 2), float(first + 3)};
        const F t = t0 + (index + 0.5f) * dt;
        const F px = o.x + d.x * t, py = o.y + d.y * t, pz = o.z + d.z * t;
        const F r = simd::sqrt(px * px + py * py + pz * pz);
        const F h = r - a.groundRadiusKm, above = simd::max(h, F{});
        const F rayleigh = simd::exp(-above / a.rayleighScaleKm), mie = simd::exp(-above / a.mieScaleKm);
        const F off = h - a.ozoneCentreKm;
        const F ozone = simd::max(F{}, 1.0f - (off > 0.0f ? off : -off) / a.ozoneHalfWidthKm);
        const F mieExt = a.mieExtinction * mie;
        const F ext[3] = {a.rayleighScattering.x * rayleigh + mieExt + a.ozoneAbsorption.x * ozone,
                          a.rayleighScattering.y * rayleigh + mieExt + a.ozoneAbsorption.y * ozone,
                          a.rayleighScattering.z * rayleigh + mieExt + a.ozoneAbsorption.z * ozone};
        // The optical depth to each midpoint, in order.
        float half[3][simd::kLanes];
        for (int l = 0; l < simd::kLanes; ++l) {
            const Vec3 e{ext[0][l], ext[1][l], ext[2][l]};
            const Vec3 mid = depth + e * (0.5f * dt);
            half[0][l] = mid.x;
            half[1][l] = mid.y;
            half[2][l] = mid.z;
            if (l < lanes) depth = depth + e * dt;
        }
        const F toMid[3] = {simd::exp(-simd::load(half[0])), simd::exp(-simd::load(half[1])),
                            simd::exp(-simd::load(half[2]))};
        for (int l = 0; l < lanes; ++l) {
            const Vec3 p{px[l], py[l], pz[l]};
            const Vec3 sunT = table.at(h[l], dot(p, sun) / r[l]);
            const Vec3 scatter =
                a.rayleighScattering * rayleigh[l] * pr + Vec3{1, 1, 1} * (a.mieScattering * mie[l] * pm);
            out.radiance = out.radiance + mul(mul(Vec3{toMid[0][l], toMid[1][l], toMid[2][l]}, sunT), scatter) * dt;
        }
    }
    out.transmittance = expV(depth);
    return out;
}

}  // namespace nephele
