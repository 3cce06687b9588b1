// slab_mc.cpp: Monte Carlo radiance of one homogeneous plane-parallel slab (Henyey-Greenstein
// phase function, albedo 1, no ground), the light scattered two or more times, for
// scripts/make_slab_table.py (docs/light-check.md, "The exact-slab table").
//
//   g++ -O2 -std=c++20 -o /tmp/slab_mc scripts/slab_mc.cpp
//   /tmp/slab_mc G PHOTONS SEED MU0 TC MU...
//
// A sun of irradiance pi at cosine MU0 lights the top of a slab of optical thickness TC; photons
// enter along the sun's beam, and at every scattering after the first the local estimate adds the
// radiance it sends out of the slab toward each view cosine MU (upward positive: out of the top;
// negative: out of the bottom) on a ring of 6 azimuths, 0 to 300 degrees from the sun's, averaged.
// Prints one line per MU: "MU mean standard-error" (the error from the photons' spread).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <vector>

namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kAzimuths = 8;

struct Rng {  // xoshiro256**
    uint64_t s[4];
    explicit Rng(uint64_t seed) {
        for (uint64_t& v : s) {  // splitmix64
            seed += 0x9e3779b97f4a7c15ULL;
            uint64_t z = seed;
            z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
            z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
            v = z ^ (z >> 31);
        }
    }
    static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
    double uniform() {  // (0, 1)
        const uint64_t r = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = rotl(s[3], 45);
        return (double(r >> 11) + 0.5) * (1.0 / 9007199254740992.0);
    }
};

double phaseHG(double c, double g) {
    const double d = 1 + g * g - 2 * g * c;
    return (1 - g * g) / (4 * kPi * d * std::sqrt(d));
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 7) {
        std::fprintf(stderr, "usage: slab_mc G PHOTONS SEED MU0 TC MU...\n");
        return 2;
    }
    const double g = std::atof(argv[1]);
    const long photons = std::atol(argv[2]);
    Rng rng(uint64_t(std::atoll(argv[3])));
    const double mu0 = std::atof(argv[4]), tc = std::atof(argv[5]);
    std::vector<double> mus;
    for (int i = 6; i < argc; ++i) mus.push_back(std::atof(argv[i]));
    const size_t nv = mus.size();
    // The view directions (out of the slab), z up; the sun's beam travels along +x, -z.
    std::vector<std::array<double, 3>> views;
    for (double mu : mus)
        for (int a = 0; a < kAzimuths; ++a) {
            const double phi = 2 * kPi * a / kAzimuths, sn = std::sqrt(std::max(0.0, 1 - mu * mu));
            views.push_back({sn * std::cos(phi), sn * std::sin(phi), mu});
        }
    const size_t nd = views.size();
    std::vector<double> sum(nd, 0.0), sq(nd, 0.0), mine(nd);
    constexpr double kDeep = 40;  // no estimate from where every view is farther than this optical depth
    for (long n = 0; n < photons; ++n) {
        double dx = std::sqrt(1 - mu0 * mu0), dy = 0, dz = -mu0, depth = 0;
        std::fill(mine.begin(), mine.end(), 0.0);
        for (int order = 1;; ++order) {
            depth += -std::log(rng.uniform()) * (-dz);
            if (depth < 0 || depth > tc) break;
            if (order >= 2 && (depth < kDeep * 1.0 || tc - depth < kDeep)) {
                for (size_t i = 0; i < nv; ++i) {
                    const double mu = mus[i], path = mu > 0 ? depth / mu : (tc - depth) / -mu;
                    if (path > kDeep) continue;
                    const double att = std::exp(-path) / std::abs(mu);
                    for (size_t a = 0; a < size_t(kAzimuths); ++a) {
                        const auto& v = views[i * kAzimuths + a];
                        mine[i * kAzimuths + a] += att * phaseHG(dx * v[0] + dy * v[1] + dz * v[2], g);
                    }
                }
            }
            // Scatter: Henyey-Greenstein cosine, uniform azimuth, about the current direction.
            const double u = rng.uniform();
            const double s = (1 - g * g) / (1 - g + 2 * g * u);
            const double c = std::clamp((1 + g * g - s * s) / (2 * g), -1.0, 1.0), sn = std::sqrt(1 - c * c);
            const double phi = 2 * kPi * rng.uniform(), cp = std::cos(phi), sp = std::sin(phi);
            if (std::abs(dz) > 0.99999) {
                const double sign = dz > 0 ? 1 : -1;
                dx = sn * cp;
                dy = sn * sp;
                dz = sign * c;
            } else {
                const double t = std::sqrt(1 - dz * dz);
                const double nx = sn * (dx * dz * cp - dy * sp) / t + dx * c;
                const double ny = sn * (dy * dz * cp + dx * sp) / t + dy * c;
                const double nz = -sn * cp * t + dz * c;
                dx = nx;
                dy = ny;
                dz = nz;
            }
        }
        for (size_t i = 0; i < nd; ++i) {
            sum[i] += mine[i];
            sq[i] += mine[i] * mine[i];
        }
    }
    const double scale = kPi * mu0;  // the incident flux pi mu0 shared by the photons
    for (size_t i = 0; i < nv; ++i) {
        std::printf("%.4f", mus[i]);
        for (size_t a = 0; a < size_t(kAzimuths); ++a) {
            const size_t d = i * kAzimuths + a;
            const double mean = sum[d] / double(photons), var = sq[d] / double(photons) - mean * mean;
            std::printf(" %.8g %.4g", scale * mean, scale * std::sqrt(std::max(0.0, var) / double(photons)));
        }
        std::printf("\n");
    }
    return 0;
}
