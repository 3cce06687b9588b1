// metaball.h: soft spheres whose summed field is the cloud's density (Eq. 1), and the chord
// integral of that field along a ray (Eq. 7).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <span>

namespace nephele {

// One metaball, in source-image pixels: center = (x, y, height above the ground).
struct Metaball {
    std::array<float, 3> center{0, 0, 0};
    float radius = 1;   // R_j
    float density = 0;  // q_j, the density at the centre
    // Identity across the frames of a coherent sequence (model version 3): a metaball carried
    // from frame k to frame k+1 keeps its id; 0: none (independent fits).
    uint32_t id = 0;
};

// Field function of Wyvill and Trotman (Eq. 1) as a function of s = (r/R)^2:
// f = (1 - s)^2 (9 - 4 s) / 9 for s < 1, else 0. f(0) = 1, f(1) = 0, f'(0) = f'(1) = 0 in r.
inline float fieldFunction(float s) {
    if (s >= 1.0f) return 0.0f;
    float t = 1.0f - s;
    return t * t * (9.0f - 4.0f * s) * (1.0f / 9.0f);
}

// Chord integral F(b, R) (Eq. 7): the integral of f along a straight line passing at distance b
// from the centre of a sphere of radius R. With eta = sqrt(1 - b^2/R^2),
// F = R (16/945) eta^5 (35 + 24 eta^2); F(0, R) = 944/945 R; 0 for b >= R.
inline float chordIntegral(float b2, float radius) {
    float e2 = 1.0f - b2 / (radius * radius);
    if (e2 <= 0.0f) return 0.0f;
    float e = std::sqrt(e2);
    float e5 = e2 * e2 * e;
    return radius * (16.0f / 945.0f) * e5 * (35.0f + 24.0f * e2);
}

// Density at point p (image pixels; z already divided by the vertical scale): Eq. 1.
float evalDensity(std::span<const Metaball> balls, std::array<float, 3> p);

}  // namespace nephele
