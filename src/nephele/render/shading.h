// shading.h: what the flat and the globe renderers share: the phase function and the
// multiple-scattering octaves (one loop for both), the camera of a model, vertical
// exaggeration, the sunlight's colour, and the parallel pixel loop. (The default extinction is
// in core/volume.h, shared with the export.)
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/render/camera.h"
#include "nephele/render/render_options.h"
#include "nephele/render/slab_factor.h"
#include "nephele/util/simd.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numbers>

namespace nephele {

// Henyey-Greenstein phase function (per steradian) for the cosine between the light's
// propagation direction and the scattered direction.
float phaseHG(float cosTheta, float g);

// The octaves' weights a^i p(cos theta; c^i g) for one ray (constant along it for a sun at
// infinity), and the in-scattered sunlight they give at a point whose transmittance toward the
// sun is T: sum_i weight_i T^(b^i), with T^(b^i) by repeated square roots (b = 1/2).
struct Octaves {
    std::array<float, 16> weight{};
    int count = 0;

    Octaves(float cosTheta, float g, int octaves) : count(octaves) {
        float a = 1, gi = g;
        for (int i = 0; i < octaves; ++i, a *= kOctaveA, gi *= kOctaveC) weight[size_t(i)] = a * phaseHG(cosTheta, gi);
    }
    float inScattered(float sunTransmittance) const {
        float J = 0, trans = sunTransmittance;
        for (int i = 0; i < count; ++i) {
            J += weight[size_t(i)] * trans;
            trans = std::sqrt(trans);
        }
        return J;
    }
};
static_assert(kOctaveB == 0.5f, "Octaves::inScattered takes exp(-b^i tau) by repeated square roots");

// Multiple scattering of sunlight in the independent-column delta-Eddington approximation
// (docs/light-check.md): each column is a plane-parallel slab (in optical-depth coordinates an
// uneven profile is a uniform slab), the Henyey-Greenstein phase function is split
// into a forward peak of weight f = g^2, treated as unscattered, and a smooth rest of asymmetry
// g' = g / (1 + g) (Joseph, Wiscombe and Weinman 1976), so optical depths scale by
// s = 1 - albedo f and the albedo becomes albedo' = (1 - f) albedo / s; the two-stream (Eddington)
// equations with the sun's beam, no diffuse light from above and none from below (a black
// ground) have a closed-form solution I(t, mu) = I0(t) + mu I1(t) at scaled depth t below the
// column's top in a column of scaled optical thickness tc. The renderer places a point at the
// depth t = mu0 s tau_sun whose direct beam exp(-t / mu0) is the 3D one along the sun (as in the
// tilted independent column approximation) in a slab as thick as its vertical column, or t.
// Above this (delta-scaled) albedo the column's two-stream solution is the conservative one.
inline constexpr float kConservativeAlbedo = 0.9999f;

// The conservative two-stream moments at scaled depth x in a slab of scaled thickness T, for V
// float or four of them at once (simd::F, the flat views' march): e = exp(-x / m) and
// eBottom = exp(-T / m) the direct beam there and at the bottom, m the sun's cosine,
// b = 3/4 albedo' m, g = g' (ColumnScattering::moments; for simd::F, columnLight: m and b a lane).
template <class V>
inline void conservativeMoments(V x, V T, V e, V eBottom, V m, V b, float g, V& I0, V& I1) {
    const V A = -b * (m + 2.0f / 3.0f + (2.0f / 3.0f - m) * eBottom) / ((1 - g) * T + 4.0f / 3.0f);
    const V B = b * (m + 2.0f / 3.0f) + 2.0f / 3.0f * A;
    I1 = b * e + A;
    I0 = -b * m * e + (1 - g) * A * x + B;
}

struct ColumnScattering {
    float scale = 1, albedo = 1, g = 0, mu0 = 1;  // s, albedo', g', the sun's cosine of zenith angle

    ColumnScattering(float hgG, float singleAlbedo, float sunMu0);
    // Another sun (cosine of zenith angle): the globe's changes from point to point.
    void setSun(float sunMu0);
    // The Eddington moments (I0, I1) of the diffuse radiance, for a sun of irradiance pi (F0 = 1):
    // radiance I0 + mu I1 along direction cosine mu (from the upward vertical).
    void moments(float t, float tc, float& I0, float& I1) const {
        moments(t, tc, std::exp(-std::clamp(t, 0.0f, std::max(0.0f, tc)) / mu0), I0, I1);
    }
    // The same with the direct beam at t, beam = exp(-t / mu0), given (one exponential less;
    // 0 <= t <= tc).
    void moments(float t, float tc, float beam, float& I0, float& I1) const;
    // The diffuse light scattered toward direction cosine mu (upward positive) per unit scaled
    // optical depth, for a sun of irradiance pi: albedo' (I0 + g' mu I1), never negative.
    float diffuseSource(float t, float tc, float mu) const {
        return diffuseSource(t, tc, mu, std::exp(-std::clamp(t, 0.0f, std::max(0.0f, tc)) / mu0));
    }
    float diffuseSource(float t, float tc, float mu, float beam) const {
        float I0, I1;
        moments(t, tc, beam, I0, I1);
        return std::max(0.0f, albedo * (I0 + g * mu * I1));
    }

private:
    double kFree_ = 0;                             // k of the albedo and g' alone, before setSun's resonance guard
    double k_ = 0, p_ = 0, beta_ = 0, alpha_ = 0;  // the two-stream solution's constants (moments)
};

// The default light of four samples of a march at once (the flat views' shade and the globe's
// shadeGlobe batch their samples for it): single scattering exactly, the forward peak's light
// scattered once by the smooth part and the conservative column's diffuse field (each slab lit
// through its top, at the depth m k tauSun where its direct beam is the one toward the sun),
// all seen through the delta-scaled optical depth toward the eye. Per lane: sigmaH the step's
// optical depth, tauSun the optical depth toward the sun, column the vertical column's, m the
// sun's cosine (clamped as setSun does), mu the eye's upward cosine; cSingle and cPeak the
// constant factors of the single-scattered and the peak's light. Gives the light the step
// emits toward the eye per unit sunlight, seen through the transmittance Ts before it, and the
// step's transmittance stepT and delta-scaled stepTs. slab: the exact-slab factor of the
// multiply scattered terms (SlabRow, slab_factor.h; 1 where the table does not apply). ms must be
// conservative (albedo > kConservativeAlbedo).
inline simd::F columnLight(const ColumnScattering& ms, simd::F sigmaH, simd::F tauSun, simd::F column, simd::F m,
                           simd::F mu, simd::F slab, float cSingle, float cPeak, simd::F& stepT, simd::F& stepTs) {
    const float k = ms.scale;
    stepT = simd::exp(-sigmaH);
    stepTs = simd::exp(-k * sigmaH);
    const simd::F sunT = simd::exp(-tauSun), beam = simd::exp(-k * tauSun);
    const simd::F tCol = m * k * tauSun;
    const simd::F tcCol = simd::max(tCol, k * column);
    simd::F I0, I1;
    conservativeMoments(tCol, tcCol, beam, simd::exp(-tcCol / m), m, 0.75f * ms.albedo * m, ms.g, I0, I1);
    const simd::F diffuse =
        simd::max(simd::splat(0.0f), ms.albedo * (I0 + ms.g * mu * I1)) * (kSunIrradiance / std::numbers::pi_v<float>);
    return (1.0f - stepT) * (cSingle * sunT) + (1.0f - stepTs) * (slab * (cPeak * (beam - sunT) + diffuse));
}

// The face through which sunlight reaches a point, for the column model's slab (beyond the
// tilted independent column approximation, whose slab always faces up): a plane whose normal n
// leans from the vertical toward the sun by the angle alpha for which the point's depths below
// it, straight up (tauUp) and toward the sun (tauSun), are those of a uniform medium under that
// plane: tauUp / tauSun = (n . sun) / (n . up), so tan alpha = (tauUp / tauSun - mu0) / sin(zenith),
// alpha from 0 (lit through the top: tauUp = mu0 tauSun, the slab as before) to the sun's zenith
// angle (a wall facing the sun). A point under a sunlit wall's face, not under the cloud's top,
// is lit as that face is: at the cosine n . sun, and its light leaves toward the eye at n . eye.
// Within about a mean free path of the surface (optical depth kLitFaceDepth) the ratio of the
// depths is taken toward the top's, (tauUp + kLitFaceDepth mu0) / (tauSun + kLitFaceDepth): there
// a face is not defined on the scale the diffuse light sees, and both depths are small
// differences of lattice sums.
inline constexpr float kLitFaceDepth = 1.0f;
struct LitFace {
    float mu0, muEye;  // the sun's and the eye's cosines from the face's normal
    // Whether the face leans from the top, and then the cosine of the azimuth between the
    // direction toward the eye and the sun's beam on the face's plane (SlabRow's cosPhi).
    bool tilted = false;
    float cosPhi = 1;
};
// The sun against a local vertical (unit vectors): what the faces of its points share.
struct SunFrame {
    Vec3 up, toward;  // toward: the horizontal unit vector toward the sun
    float mu0 = 1, sin0 = 0, tanZenith = 0;
    bool tilts = false;  // the sun is not overhead, and above the horizon

    SunFrame(Vec3 sun, Vec3 localUp) : up(localUp), mu0(dot(sun, localUp)) {
        const Vec3 h = sun - localUp * mu0;
        sin0 = length(h);
        tilts = sin0 >= 1e-4f && mu0 > 0;
        if (tilts) {
            toward = h * (1.0f / sin0);
            tanZenith = sin0 / mu0;
        }
    }
    // The cosine of the azimuth between a direction toward the eye (cosines eyeUp with the
    // vertical, eyeToward with the horizontal toward the sun) and the sun's beam, on the
    // horizontal plane (SlabRow's cosPhi for a slab lit through its top); 1 where either is
    // vertical.
    float cosAzimuthFromBeam(float eyeUp, float eyeToward) const {
        const float side = std::sqrt(std::max(0.0f, 1.0f - eyeUp * eyeUp));
        return tilts && side > 1e-6f ? std::clamp(-eyeToward / side, -1.0f, 1.0f) : 1.0f;
    }
    // The face at a point, for a view whose direction toward the eye has cosines eyeUp with the
    // vertical, eyeToward with the horizontal toward the sun and eyeSun with the sun.
    LitFace face(float eyeUp, float eyeToward, float eyeSun, float tauUp, float tauSun) const {
        if (!tilts || !(tauSun > 1e-6f)) return {mu0, eyeUp};
        const float q = (tauUp + kLitFaceDepth * mu0) / (tauSun + kLitFaceDepth);
        if (q <= mu0) return {mu0, eyeUp};  // lit through the top (or shaded by cloud toward the sun)
        const float tanAlpha = (q - mu0) / sin0;
        if (tanAlpha >= tanZenith) return {1.0f, eyeSun, true, 1.0f};  // alpha at the zenith angle: facing the sun
        // cos(zenith - alpha) = cos(alpha) (mu0 + sin0 tan(alpha)) = q cos(alpha); n = cos(alpha) (up + tan(alpha)
        // toward). On the face's plane the sun lies along t = cos(alpha) (toward - tan(alpha) up),
        // so the beam along -t.
        const float cosAlpha = 1.0f / std::sqrt(1.0f + tanAlpha * tanAlpha);
        const float muEye = cosAlpha * (eyeUp + tanAlpha * eyeToward);
        const float eyeT = cosAlpha * (eyeToward - tanAlpha * eyeUp);
        const float side = std::sqrt(std::max(0.0f, 1.0f - muEye * muEye));
        return {q * cosAlpha, muEye, true, side > 1e-6f ? std::clamp(-eyeT / side, -1.0f, 1.0f) : 1.0f};
    }
    LitFace face(Vec3 towardEye, float tauUp, float tauSun) const {
        return face(dot(towardEye, up), dot(towardEye, toward),
                    dot(towardEye, up) * mu0 + dot(towardEye, toward) * sin0, tauUp, tauSun);
    }
};

// The mean colour of an image (black when it is empty).
Vec3 meanColour(const RgbImage& image);

// The sunlight colour of the flat views for options' sun elevation: transmittance through the
// atmosphere to 1 km height relative to the overhead sun's; white when sunlightThroughAir is off.
Vec3 sunlightColour(const RenderOptions& options);
// The sky light's colour (kSkyColour with an overhead sun) where the sun is at cos(zenith) =
// muSun: the sunlight the air scatters out of the sun's beam on its way down, muSun (1 - T(muSun))
// per channel for the transmittance T to 1 km (Rayleigh and Mie single scattering, about half of
// it downward), relative to an overhead sun's. A low sun's sky is dimmer and less blue: what it
// scatters is the light the sunbeam loses, and the beam has lost its blue higher up. Below a 2
// degree sun it fades to 0 at 6 degrees below the horizon (civil twilight), also when throughAir
// is off, where it is otherwise kSkyColour.
Vec3 skyLight(float muSun, bool throughAir);
// skyLight for options' sun elevation (the flat views); kSkyColour when sunlightThroughAir is off.
Vec3 skylightColour(const RenderOptions& options);

// model with heights and vertical semi-axes times factor (> 0; Error otherwise): model itself
// when factor is 1, else scaled, which it fills.
const CloudModel& verticallyExaggerated(const CloudModel& model, float factor, CloudModel& scaled);

// Refuses (Error) a render of camera's size whose pixels would exceed the memory budget.
void requireImageMemory(const Camera& camera);

// The camera of options for model (its view, size, and the clouds' top for the oblique framing).
Camera renderCamera(const CloudModel& model, const RenderOptions& options);
// The finest footprint (km) of camera's pixels on the box lo..hi: an orthographic pixel's
// size, or a perspective pixel's at the box's point nearest the eye (0 when the eye is inside).
float viewFootprintKm(const Camera& camera, Vec3 lo, Vec3 hi);
// Height of the highest metaball top, km.
float cloudTopKm(const CloudModel& model);

// The radiance shadeRay gives each pixel's ray, rows in parallel. Ctrl-C ends it early with
// Interrupted (interrupt.h).
RgbImage traceImage(const Camera& camera, const std::function<Vec3(const Ray&)>& shadeRay);

}  // namespace nephele
