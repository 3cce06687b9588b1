// simd.h: four floats at a time, for the renderer's march (issue 20): a few operations on
// GCC/Clang vector extensions, which compile to SSE2 on x86-64 and to NEON on AArch64 without
// intrinsics of either, and an exponential for them.
//
// Why by hand: libm's expf is one call per value (about 4 ns here) and GCC vectorizes calls to
// it only under -ffast-math (glibc's libmvec declarations), which the project does not use. The
// march's shading takes five exponentials a sample; over four samples at once this one costs
// about half as much per value; tests/nephele/util/simd_test.cpp checks its accuracy.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace nephele::simd {

inline constexpr int kLanes = 4;
typedef float F __attribute__((vector_size(4 * kLanes)));
typedef int32_t I __attribute__((vector_size(4 * kLanes)));

inline F splat(float v) { return F{v, v, v, v}; }
inline F load(const float* p) {
    F v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline void store(float* p, F v) { std::memcpy(p, &v, sizeof v); }
inline F max(F a, F b) { return a > b ? a : b; }
inline F min(F a, F b) { return a < b ? a : b; }
// The square root of each lane (std::sqrt's, correctly rounded).
inline F sqrt(F v) {
    for (int l = 0; l < kLanes; ++l) v[l] = std::sqrt(v[l]);
    return v;
}

// e^x with a relative error below 1.5e-7 for x in [-87, 88] (libm's expf: 0.5 ulp, 6e-8); x is
// clamped to that range, so below -87 it gives about 1.6e-38 instead of 0 (what it multiplies
// is then negligible) and no infinity above; a NaN is clamped to -87 too.
inline F exp(F x) {
    x = min(max(x, splat(-87.0f)), splat(88.0f));
    // x = n ln 2 + r, n the nearest integer to x / ln 2 (adding and subtracting 1.5 * 2^23 rounds
    // to it), ln 2 in two parts (Cody and Waite 1980) so that r is exact to float rounding.
    const F magic = splat(12582912.0f);
    const F n = (x * splat(1.44269504088896341f) + magic) - magic;
    const F r = (x - n * splat(0.693359375f)) - n * splat(-2.12194440e-4f);
    // e^r on |r| <= ln(2) / 2: Cephes' expf polynomial (S. Moshier).
    F p = splat(1.9875691500e-4f);
    p = p * r + splat(1.3981999507e-3f);
    p = p * r + splat(8.3334519073e-3f);
    p = p * r + splat(4.1665795894e-2f);
    p = p * r + splat(1.6666665459e-1f);
    p = p * r + splat(5.0000001201e-1f);
    p = p * (r * r) + r + splat(1.0f);
    // 2^n from the exponent's bits (n in [-126, 127] after the clamp).
    const I bits = (__builtin_convertvector(n, I) + 127) << 23;
    F scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}

}  // namespace nephele::simd
