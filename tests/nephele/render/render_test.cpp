#include "nephele/render/render.h"

#include "nephele/util/error.h"

#include "nephele/core/synthesis.h"
#include "nephele/fit/classify.h"
#include "nephele/fit/fit.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/io/image_io.h"
#include "nephele/io/png.h"
#include "nephele/render/ground.h"
#include "nephele/render/shading.h"
#include "nephele/render/tonemap.h"
#include "test_util.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include <ImfRgbaFile.h>
#include <gtest/gtest.h>

namespace nephele {
namespace {

constexpr float kPi = 3.14159265358979f;

// The brute-force reference integrator: tiny fixed steps along the view ray, the density summed
// over all metaballs at every step (Eq. 1), and the optical depth to the sun integrated by
// marching toward the sun from every step (Eq. 5). Same shading model as the renderer.
struct Reference {
    const CloudModel& model;
    const RenderOptions& o;
    std::vector<WorldBall> balls = worldBalls(model);
    Vec3 ground;  // constant reflectance
    float extinction;
    float viewStep = 0.02f, sunStep = 0.04f;

    // Eq. 1 times the model's detail factor (model version 2) at (x, y).
    float density(Vec3 p) const { return p.z < 0 ? 0.0f : exactDensity(model, balls, p); }
    float top() const {
        float t = 0;
        for (const WorldBall& b : balls) t = std::max(t, b.center.z + b.halfHeightKm);
        return t;
    }
    float sunDepth(Vec3 p, Vec3 sun, float zTop) const {
        float tau = 0;
        for (float s = 0.5f * sunStep; p.z + sun.z * s <= zTop; s += sunStep) tau += density(p + sun * s) * sunStep;
        return extinction * tau;
    }
    Vec3 shade(const Ray& ray) const {
        Vec3 sun = sunDirection(o.sunAzimuthDeg, o.sunElevationDeg);
        float zTop = top();
        float tGround = ray.dir.z < 0 ? -ray.origin.z / ray.dir.z : INFINITY;
        // Start where the ray comes down to the top of the clouds.
        float tStart = ray.dir.z < 0 && ray.origin.z > zTop ? (zTop - ray.origin.z) / ray.dir.z : 0.0f;
        Vec3 L{0, 0, 0};
        float T = 1, Ts = 1;
        float cosTheta = dot(sun, ray.dir);
        // Multiple scattering by columns (ColumnScattering): the point at the depth mu0 k tau of
        // the optical depth tau toward the sun, in a slab as thick as the vertical column through
        // it (by marching straight up from the ground), or that depth; with faces, mu0 that of the
        // face the sunlight comes in by (SunFrame::face, from the depth straight up from the point).
        const bool columns = o.multipleScattering != MultipleScattering::octaves && o.octaves > 1 && sun.z > 1e-3f;
        const bool faces = o.multipleScattering == MultipleScattering::faces;
        const ColumnScattering ms(o.g, o.albedo, sun.z);
        ColumnScattering atPoint = ms;
        const Vec3 up{0, 0, 1};
        for (float t = tStart + 0.5f * viewStep; t < tGround && (T > 1e-5f || Ts > 1e-5f); t += viewStep) {
            Vec3 p = ray.origin + ray.dir * t;
            if (p.z > zTop && ray.dir.z >= 0) break;
            float rho = density(p);
            if (rho <= 0) continue;
            float tau = sunDepth(p, sun, zTop);
            float dT = std::exp(-extinction * rho * viewStep);
            float scattered = T * (1 - dT) * o.albedo;
            float sky = o.ambient * kSunIrradiance / kPi;
            if (columns) {
                const float k = ms.scale, dTs = std::exp(-k * extinction * rho * viewStep);
                const float Jss = kSunIrradiance * phaseHG(cosTheta, o.g) * std::exp(-tau) * o.albedo;
                const float Jpeak =
                    kSunIrradiance * ms.albedo * phaseHG(cosTheta, ms.g) * (std::exp(-k * tau) - std::exp(-tau));
                const LitFace face = faces && sun.z < 0.9999f
                                         ? SunFrame(sun, up).face(-ray.dir, sunDepth(p, up, zTop), tau)
                                         : LitFace{ms.mu0, -ray.dir.z};
                atPoint.setSun(face.mu0);
                const float tCol = face.mu0 * k * tau, tcCol = std::max(tCol, k * sunDepth({p.x, p.y, 0}, up, zTop));
                const float Jd =
                    atPoint.diffuseSource(tCol, tcCol, face.muEye, std::exp(-k * tau)) * (kSunIrradiance / kPi);
                // The exact-slab factor (slab_factor.h) of the face's slab, or the top's.
                const SunFrame frame(sun, up);
                const float cosPhi =
                    face.tilted ? face.cosPhi : frame.cosAzimuthFromBeam(-ray.dir.z, dot(-ray.dir, frame.toward));
                const float slab =
                    slabTableApplies(o.g, o.albedo) ? slabFactor(face.mu0, face.muEye, cosPhi, tcCol / k) : 1.0f;
                L = L + sunlightColour(o) * (Ts * ((1 - dT) * Jss + (1 - dTs) * slab * (Jpeak + Jd))) +
                    skylightColour(o) * (sky * scattered);
                T *= dT;
                Ts *= dTs;
                continue;
            }
            float J = 0, a = 1, g = o.g, b = 1;
            for (int i = 0; i < o.octaves; ++i, a *= kOctaveA, g *= kOctaveC, b *= kOctaveB)
                J += a * phaseHG(cosTheta, g) * std::exp(-b * tau);
            J *= kSunIrradiance;
            L = L + sunlightColour(o) * (J * scattered) + skylightColour(o) * (sky * scattered);
            T *= dT;
            Ts = T;
        }
        if (std::isfinite(tGround)) {
            Vec3 p = ray.origin + ray.dir * tGround;
            float direct = kSunIrradiance * sun.z * std::exp(-sunDepth(p, sun, zTop)), seen = T;
            if (columns) {  // the forward peak as direct light, and the column's diffuse light
                const float k = ms.scale, tc = k * sunDepth(p, up, zTop);
                float I0, I1;
                ms.moments(tc, tc, I0, I1);
                direct = kSunIrradiance *
                         (sun.z * std::exp(-k * sunDepth(p, sun, zTop)) + std::max(0.0f, I0 - 2.0f / 3.0f * I1));
                seen = Ts;
            }
            Vec3 E = sunlightColour(o) * direct + skylightColour(o) * (o.ambient * kSunIrradiance);
            L = L + Vec3{ground.x * E.x, ground.y * E.y, ground.z * E.z} * (seen / kPi);
        }
        return L;
    }
};

RgbImage flatGround(Vec3 c) { return {2, 2, {c.x, c.y, c.z, c.x, c.y, c.z, c.x, c.y, c.z, c.x, c.y, c.z}}; }

// Relative RMS difference of two images' values, against the second.
double relativeRmsBetween(const std::vector<float>& image, const std::vector<float>& reference) {
    double num = 0, den = 0;
    for (size_t i = 0; i < image.size(); ++i) {
        const double d = double(image[i]) - double(reference[i]);
        num += d * d;
        den += double(reference[i]) * double(reference[i]);
    }
    return std::sqrt(num / den);
}

// Relative RMS difference of the fast render and the reference over the image.
double relativeRmsOf(const CloudModel& model, const RenderOptions& o, Vec3 groundColour);
double relativeRms(const CloudModel& model, const RenderOptions& o, Vec3 groundColour) {
    double e = relativeRmsOf(model, o, groundColour);
    std::printf("relative RMS against the reference: %.4f%%\n", 100 * e);
    return e;
}
double relativeRmsOf(const CloudModel& model, const RenderOptions& o, Vec3 groundColour) {
    RenderResult fast = renderModel(model, flatGround(groundColour), o);
    Reference ref{model, o, worldBalls(model), groundColour, fast.stats.extinction};
    const RgbImage& img = fast.radiance;
    std::vector<float> reference(img.rgb.size());
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const Vec3 r = ref.shade(generateRay(fast.camera, float(x) + 0.5f, float(y) + 0.5f));
            for (int c = 0; c < 3; ++c) reference[(size_t(y) * img.width + x) * 3 + size_t(c)] = r[c];
        }
    return relativeRmsBetween(img.rgb, reference);
}

CloudModel smallModel(std::vector<Metaball> balls) { return test::squareModel(32, 0.5f, std::move(balls)); }

RenderOptions testView(const CloudModel& m) {
    RenderOptions o;
    o.view = View::lookAt;
    o.width = 48;
    o.height = 32;
    o.eye = {16, 60, 30};
    o.target = {16, 16, 2};
    o.fovDeg = 50;
    o.sunAzimuthDeg = 120;
    o.sunElevationDeg = 40;
    o.volume.voxelKm = 0.25f;
    o.volume.voxelZKm = 0.125f;
    o.stepVoxels = 0.25f;
    (void)m;
    return o;
}

TEST(Render, OneMetaballMatchesTheBruteForceReference) {
    CloudModel m = smallModel({{{16, 16, 4}, 8, 0.3f}});
    RenderOptions o = testView(m);
    o.extinction = 0.8f;
    EXPECT_LT(relativeRms(m, o, {0.2f, 0.3f, 0.4f}), 0.01);  // multiple scattering by columns
    o.multipleScattering = MultipleScattering::octaves;
    EXPECT_LT(relativeRms(m, o, {0.2f, 0.3f, 0.4f}), 0.01);
    o.octaves = 1;  // single scattering of sunlight (sky light still on)
    EXPECT_LT(relativeRms(m, o, {0.2f, 0.3f, 0.4f}), 0.01);
}

TEST(Render, ACoarserStepStaysNearTheBruteForceReference) {
    // --step: the march's longest step in lattice spacings. The reference integrates with fine
    // steps of its own; the default step (one spacing) and half of it both stay close to it, the
    // coarser one less so.
    CloudModel m = smallModel({{{16, 16, 4}, 8, 0.3f}, {{10, 20, 3}, 4, 0.5f}});
    RenderOptions o = testView(m);
    o.extinction = 0.8f;
    o.stepVoxels = 0.5f;
    const double half = relativeRms(m, o, {0.2f, 0.3f, 0.4f});
    o.stepVoxels = 1.0f;
    const double one = relativeRms(m, o, {0.2f, 0.3f, 0.4f});
    EXPECT_EQ(o.stepVoxels, RenderOptions{}.stepVoxels);
    // Measured 0.0084% and 0.0095% (even steps before the cell walk: 0.0087% at half a spacing,
    // then the default, and 0.0106% at one spacing).
    EXPECT_LT(half, 0.0002);
    EXPECT_LT(one, 0.0002);
    EXPECT_GT(one, half);
    o.stepVoxels = 0.0f;
    RenderRequest r;
    r.options = o;
    EXPECT_THROW(checkRenderRequest(r), UsageError);
}

TEST(Render, TheDefaultStepKeepsThinFeaturesSeenEdgeOn) {
    // The march walks the lattice's cells (one step at least in each cell the ray crosses, none
    // across a node) and steps finely only in dense cloud, so a sheet of cloud about one lattice
    // node thick seen at a grazing angle comes out at the default step as at a step of 0.05
    // spacings. Even steps of one spacing along the ray's dominant (here horizontal) axis
    // sample such a sheet at a node or between nodes depending on the ray, and so band it.
    std::vector<Metaball> balls;
    for (int j = 0; j < 10; ++j)
        for (int i = 0; i < 14; ++i)
            balls.push_back({{4.0f + 2.0f * float(i), 4.0f + 2.0f * float(j), 2.0f}, 1.5f, 1.0f});
    CloudModel m = test::squareModel(32, 0.06f, balls);  // half-heights of 0.09 km: lattice levels 0.125 km apart
    RenderOptions o = testView(m);
    o.eye = {16, 44, 2.4f};
    o.target = {16, 13, 2};
    o.fovDeg = 4;
    o.width = 96;
    o.height = 48;
    o.sunElevationDeg = 15;
    o.extinction = 4.0f;
    auto render = [&](float step) {
        RenderOptions r = o;
        r.stepVoxels = step;
        return renderModel(m, flatGround({0.1f, 0.1f, 0.1f}), r).radiance.rgb;
    };
    const std::vector<float> fine = render(0.05f), coarse = render(RenderOptions{}.stepVoxels);
    const double rms = relativeRmsBetween(coarse, fine);
    double worst = 0, peak = 0;
    for (size_t i = 0; i < fine.size(); ++i) {
        worst = std::max(worst, double(std::abs(coarse[i] - fine[i])));
        peak = std::max(peak, double(fine[i]));
    }
    std::printf("default step against 0.05: relative RMS %.4f%%, largest difference %.3f%% of the peak\n", 100 * rms,
                100 * worst / peak);
    // Measured 0.42% and 1.02%; even steps of half a spacing (the march before the cell walk)
    // gave 0.53% and 1.45%, and of one spacing 1.07% and 2.87%.
    EXPECT_LT(rms, 0.0045);
    EXPECT_LT(worst / peak, 0.0125);
}

TEST(Render, ADistantCameraSeesTheCloudOnEveryRay) {
    // A camera thousands of km away (a whole disk's oblique view): the ray parameter where a ray
    // enters the lattice's box rounds to a point a little outside it, and the march must still
    // take that ray into the cloud. A deck covering the field, over a black ground: every pixel
    // inside the field's image is cloud.
    std::vector<Metaball> balls;
    for (int j = 0; j <= 16; ++j)
        for (int i = 0; i <= 16; ++i) balls.push_back({{2.0f * float(i), 2.0f * float(j), 2.0f}, 3.0f, 1.0f});
    CloudModel m = smallModel(balls);
    RenderOptions o = testView(m);
    o.eye = {16, 16 + 3000, 3000};
    o.target = {16, 16, 1};
    o.fovDeg = 0.25f;
    o.width = 64;
    o.height = 48;
    o.extinction = 4.0f;
    const RgbImage image = renderModel(m, flatGround({0, 0, 0}), o).radiance;
    // The field's middle half in the image (its corners' projections are about a third of the
    // frame across): its darkest pixel against its median.
    std::vector<float> values;
    for (int y = 3 * o.height / 8; y < 5 * o.height / 8; ++y)
        for (int x = 3 * o.width / 8; x < 5 * o.width / 8; ++x)
            values.push_back(image.rgb[(size_t(y) * size_t(o.width) + size_t(x)) * 3 + 1]);
    std::sort(values.begin(), values.end());
    std::printf("darkest %.4g, median %.4g\n", values.front(), values[values.size() / 2]);
    EXPECT_GT(values.front(), 0.5f * values[values.size() / 2]);
}

TEST(Render, Eq3To5AloneIsOneOctaveWithoutSkyLightAndAir) {
    // --octaves 1 --ambient 0 --no-atmosphere: single scattering of white sunlight and the
    // attenuated ground only, so a grey ground gives a grey image. With --octaves 1 alone the
    // bluish sky light and the low sun's reddening still tint it (README, docs/rendering.md).
    CloudModel m = smallModel({{{16, 16, 4}, 8, 0.3f}});
    RenderOptions o = testView(m);
    o.extinction = 0.8f;
    o.sunElevationDeg = 12;
    o.octaves = 1;
    auto tint = [&](const RenderOptions& ro) {
        RenderResult r = renderModel(m, flatGround({0.3f, 0.3f, 0.3f}), ro);
        float most = 0, brightest = 0;
        for (size_t i = 0; i < r.radiance.rgb.size(); i += 3) {
            const float* p = &r.radiance.rgb[i];
            most = std::max({most, std::abs(p[0] - p[1]), std::abs(p[1] - p[2])});
            brightest = std::max(brightest, p[1]);
        }
        return most / brightest;
    };
    EXPECT_GT(tint(o), 0.01f);
    o.ambient = 0;
    o.sunlightThroughAir = false;
    EXPECT_LT(tint(o), 1e-6f);
    EXPECT_LT(relativeRms(m, o, {0.3f, 0.3f, 0.3f}), 0.01);
}

TEST(Render, OverlappingMetaballsMatchTheBruteForceReference) {
    CloudModel m =
        smallModel({{{12, 14, 4}, 7, 0.25f}, {{19, 17, 5}, 6, 0.4f}, {{15, 20, 7}, 4, 0.5f}, {{16, 12, 3}, 9, 0.1f}});
    RenderOptions o = testView(m);
    o.extinction = 1.0f;
    o.sunElevationDeg = 25;
    EXPECT_LT(relativeRms(m, o, {0.3f, 0.3f, 0.3f}), 0.01);
}

TEST(Render, FittedRealPatchMatchesTheBruteForceReference) {
    // A 64 x 64 patch of the Irma frame around the eye, fitted with 60 metaballs.
    Image frame = loadImage(test::sample("irma_goes13_ir_20170907_1215Z.png"));
    FitInputs in;
    in.imageName = "patch";
    in.target = makeImage(64, 64);
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) in.target.pixels[size_t(y) * 64 + x] = frame.at(380 + x, 262 + y);
    in.pixelSizeKm = 2.0;  // a 128 km patch keeps the fine test lattice small
    // The clouds of the eye wall alone (Otsu's split and the median clear value, the defaults
    // before issue 15): the default floor would spread metaballs over the whole patch and grow
    // the fine lattice past its budget. The detail field is on (the default), so the reference
    // checks the renderer's detail path too.
    FitOptions fo;
    fo.maxMetaballs = 60;
    fo.threshold = estimateThreshold(in.target);
    fo.backgroundValue = estimateBackgroundValue(in.target, *fo.threshold);
    FitResult fit = fitMetaballs(in, fo);
    ASSERT_FALSE(fit.model.detail.empty());
    ASSERT_GT(fit.model.metaballs.size(), 20u);
    RenderOptions o;
    o.view = View::lookAt;
    o.width = 32;
    o.height = 24;
    o.eye = {64, 225, 75};
    o.target = {64, 64, 1};
    o.fovDeg = 45;
    o.sunElevationDeg = 30;
    o.volume.voxelKm = 0.5f;
    o.volume.voxelZKm = 0.025f;
    o.volume.maxNodes = 60'000'000;
    o.stepVoxels = 0.25f;
    o.multipleScattering = MultipleScattering::column;
    RenderResult fast = renderModel(fit.model, flatGround({0.1f, 0.1f, 0.1f}), o);
    ASSERT_EQ(fast.stats.voxel.z, 0.025f) << "the lattice was coarsened: raise maxNodes";
    EXPECT_LT(relativeRms(fit.model, o, {0.1f, 0.1f, 0.1f}), 0.01);  // multiple scattering by columns
    // With their slabs facing where the sunlight comes in (the default): as close, and not the
    // columns' picture (the eye wall's sunlit side).
    o.multipleScattering = MultipleScattering::faces;
    EXPECT_LT(relativeRms(fit.model, o, {0.1f, 0.1f, 0.1f}), 0.01);
    const RenderResult faces = renderModel(fit.model, flatGround({0.1f, 0.1f, 0.1f}), o);
    const double apart = relativeRmsBetween(faces.radiance.rgb, fast.radiance.rgb);
    std::printf("faces against the columns: relative RMS %.4f%%\n", 100 * apart);
    EXPECT_GT(apart, 0.01);
    o.multipleScattering = MultipleScattering::octaves;
    EXPECT_LT(relativeRms(fit.model, o, {0.1f, 0.1f, 0.1f}), 0.01);
}

TEST(Render, ZeroExtinctionShowsTheBareGround) {
    CloudModel m = smallModel({{{16, 16, 4}, 8, 0.3f}});
    RenderOptions o = testView(m);
    o.extinction = 0.0f;
    o.ambient = 0.0f;
    Vec3 colour{0.2f, 0.5f, 0.1f};
    RenderResult r = renderModel(m, flatGround(colour), o);
    float sunZ = sunDirection(o.sunAzimuthDeg, o.sunElevationDeg).z;
    const Vec3 sunlight = sunlightColour(o);
    for (int y = 0; y < r.radiance.height; ++y)
        for (int x = 0; x < r.radiance.width; ++x) {
            Ray ray = generateRay(r.camera, float(x) + 0.5f, float(y) + 0.5f);
            if (ray.dir.z >= 0) continue;
            const float* p = &r.radiance.rgb[(size_t(y) * r.radiance.width + x) * 3];
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(p[c], colour[c] * sunZ * sunlight[c], 1e-5) << x << "," << y;
        }
}

TEST(Render, ShadowFallsWhereTheSunSays) {
    // One metaball 6 km up; sun from the east (azimuth 90) at 45 degrees: the shadow's centre
    // lies 6 km west of the point below the metaball.
    CloudModel m = smallModel({{{16, 16, 6}, 3, 2.0f}});
    m.verticalScale = 1.0f;
    RenderOptions o;
    o.view = View::satellite;
    o.width = 64;
    o.height = 64;
    o.sunAzimuthDeg = 90;
    o.sunElevationDeg = 45;
    o.extinction = 5.0f;
    o.ambient = 0.0f;
    o.volume.voxelKm = 0.25f;
    o.volume.voxelZKm = 0.1f;
    RenderResult r = renderModel(m, flatGround({0.5f, 0.5f, 0.5f}), o);
    // Darkest ground pixel on row y = 16 km, away from the metaball itself.
    int row = 32, darkest = -1;
    float least = 1e9f;
    for (int x = 0; x < 64; ++x) {
        float wx = (x + 0.5f) * 0.5f;
        if (std::abs(wx - 16) < 3.5f) continue;  // under the cloud
        float v = r.radiance.rgb[(size_t(row) * 64 + x) * 3];
        if (v < least) least = v, darkest = x;
    }
    float shadowX = (darkest + 0.5f) * 0.5f;
    EXPECT_NEAR(shadowX, 16.0f - 6.0f, 0.75f);
    float lit = r.radiance.rgb[(size_t(row) * 64 + 60) * 3];
    EXPECT_LT(least, 0.5f * lit);
}

TEST(Render, SatelliteViewWithOverheadSunResemblesTheSource) {
    FitInputs in = test::maskedIrmaFrame();
    FitOptions fo;
    fo.maxMetaballs = 3000;
    FitResult fit = fitMetaballs(in, fo);
    RenderOptions o;
    o.view = View::satellite;
    o.width = o.height = 0;
    o.sunElevationDeg = 90;
    Image bg = makeImage(720, 480, *fit.backgroundValue);
    RenderResult r = renderModel(fit.model, groundFromBackground(bg), o);
    ASSERT_EQ(r.radiance.width, 720);
    // Pearson correlation of the render's luminance with the source over the unmasked pixels.
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, n = 0;
    for (size_t i = 0; i < in.target.size(); ++i) {
        if (!in.target.valid[i]) continue;
        double a = in.target.pixels[i];
        double b =
            0.2126 * r.radiance.rgb[3 * i] + 0.7152 * r.radiance.rgb[3 * i + 1] + 0.0722 * r.radiance.rgb[3 * i + 2];
        sa += a, sb += b, saa += a * a, sbb += b * b, sab += a * b, n += 1;
    }
    double corr = (sab - sa * sb / n) / std::sqrt((saa - sa * sa / n) * (sbb - sb * sb / n));
    EXPECT_GE(corr, 0.7);
    RecordProperty("correlation", std::to_string(corr));
    std::printf("satellite-view correlation with the source: %.3f\n", corr);
}

TEST(Render, DetailNoiseIsSeenUpCloseNotFromTheSatellite) {
    // Noise erosion below the pixel (core/noise.h): a satellite view at the model's resolution,
    // whose pixels are larger than the noise, is unchanged; finer pixels see it, with the same
    // mean; a close view changes; the same seed gives the same picture.
    CloudModel m = test::squareModel(32, 0.5f, {{{16, 16, 4}, 8, 0.3f}, {{10, 12, 4}, 5, 0.3f}});
    RenderOptions o;
    o.view = View::satellite;
    o.width = o.height = 0;
    o.sunElevationDeg = 60;
    RenderResult plain = renderModel(m, {}, o);
    o.noise.amount = 1.0f;
    RenderResult native = renderModel(m, {}, o);
    EXPECT_EQ(native.radiance.rgb, plain.radiance.rgb);

    // 4x finer pixels: a footprint of 0.25 km, half the noise's scale (half of a 1 km pixel).
    o.width = o.height = 128;
    RenderResult fine = renderModel(m, {}, o);
    o.noise.amount = 0.0f;
    RenderResult fineFlat = renderModel(m, {}, o);
    double sumNoise = 0, sumFlat = 0, diff = 0;
    for (size_t i = 0; i < fine.radiance.rgb.size(); ++i) {
        sumNoise += fine.radiance.rgb[i];
        sumFlat += fineFlat.radiance.rgb[i];
        diff += std::abs(fine.radiance.rgb[i] - fineFlat.radiance.rgb[i]);
    }
    EXPECT_GT(diff / sumFlat, 0.02);  // the noise is there
    // The density's mean is kept exactly, the light's nearly: light is not linear in density
    // (a cloud with holes lets more through and scatters less; measured 0.967 here).
    EXPECT_NEAR(sumNoise / sumFlat, 1.0, 0.05);
    std::printf("detail noise at 4x: mean ratio %.4f, mean |change| %.3f\n", sumNoise / sumFlat, diff / sumFlat);

    o.noise.amount = 1.0f;
    o.noise.seed = 2;
    RenderResult otherSeed = renderModel(m, {}, o);
    EXPECT_NE(otherSeed.radiance.rgb, fine.radiance.rgb);
    o.noise.seed = 1;
    EXPECT_EQ(renderModel(m, {}, o).radiance.rgb, fine.radiance.rgb);
}

// The march queues the noise's samples in fours for the default light (albedo 1; render.cpp,
// docs/rendering.md "Acceleration" 10) and takes them one at a time for the others: an albedo
// just below kConservativeAlbedo takes the other path with nearly the same light. The two must
// differ with the noise as they do without it: a sample lost, doubled or misplaced by the queue
// shows as a larger difference.
TEST(Render, TheNoisesQueueKeepsEverySample) {
    // Cloud down to the ground, seen from above through it: the last samples of a ray (the last
    // four in the queue) are in cloud and seen.
    CloudModel m = smallModel({{{16, 16, 1}, 10, 0.3f}, {{10, 20, 3}, 4, 0.5f}, {{22, 10, 1}, 5, 0.6f}});
    RenderOptions o = testView(m);
    o.width = 96;
    o.height = 64;
    o.eye = {16, 30, 25};
    o.target = {16, 16, 0};
    o.extinction = 0.4f;
    o.noise.scaleKm = 1.0f;
    auto difference = [&](float amount) {
        o.noise.amount = amount;
        o.albedo = 1.0f;
        const RenderResult queued = renderModel(m, flatGround({0, 0, 0}), o);
        o.albedo = 0.99985f;
        const RenderResult single = renderModel(m, flatGround({0, 0, 0}), o);
        return relativeRmsBetween(queued.radiance.rgb, single.radiance.rgb);
    };
    const double plain = difference(0.0f), noisy = difference(1.0f);
    o.albedo = 1.0f;
    o.noise.amount = 0.0f;
    const RenderResult flat = renderModel(m, flatGround({0, 0, 0}), o);
    o.noise.amount = 1.0f;
    const RenderResult eroded = renderModel(m, flatGround({0, 0, 0}), o);
    const double noise = relativeRmsBetween(eroded.radiance.rgb, flat.radiance.rgb);
    std::printf("albedo 1 against 0.99985: %.4f%% without the noise, %.4f%% with it (the noise itself: %.2f%%)\n",
                100 * plain, 100 * noisy, 100 * noise);
    EXPECT_GT(noise, 0.02);  // the noise is on
    EXPECT_LT(noisy, 2 * plain + 1e-4);
}

TEST(Camera, SatelliteRaysLandOnTheirPixels) {
    Camera c = makeSatelliteCamera(FieldExtent{80, 40}, 40, 20, 10);  // 40 x 20 pixels of 2 km
    Ray r = generateRay(c, 3.5f, 7.5f);
    EXPECT_NEAR(r.origin.x, 7.0f, 1e-4);
    EXPECT_NEAR(r.origin.y, 15.0f, 1e-4);
    EXPECT_EQ(r.dir.z, -1.0f);
    Vec3 east = sunDirection(90, 0), north = sunDirection(0, 0), up = sunDirection(0, 90);
    EXPECT_NEAR(east.x, 1, 1e-6);
    EXPECT_NEAR(north.y, -1, 1e-6);
    EXPECT_NEAR(up.z, 1, 1e-6);
}

TEST(Camera, ObliqueViewKeepsTheFieldInFrame) {
    CloudModel m = smallModel({});
    m.width = 720;
    m.height = 480;
    m.pixelSizeKm = 8;
    Camera c = makeObliqueCamera(FieldExtent{float(m.width * m.pixelSizeKm), float(m.height * m.pixelSizeKm)}, 20, 30,
                                 180, 40, 1280, 720);
    for (Vec3 corner : {Vec3{0, 0, 0}, Vec3{5760, 0, 0}, Vec3{0, 3840, 20}, Vec3{5760, 3840, 20}}) {
        Vec3 q = corner - c.eye;
        float z = dot(q, c.forward);
        ASSERT_GT(z, 0);
        EXPECT_LE(std::abs(dot(q, c.up) / (z * c.tanHalfFovY)), 1.0f);
    }
    EXPECT_NEAR(std::asin(-c.forward.z) * 180 / kPi, 30, 1.0);  // looking down at 30 degrees
    EXPECT_GT(c.eye.y, 3840 / 2);                               // from the south
}

TEST(Render, WritesPngAndExr) {
    test::TempDir dir;
    RgbImage img{4, 2, std::vector<float>(24, 0.5f)};
    writeRender(dir.file("a.png"), img, 0);
    writeRender(dir.file("a.exr"), img, 0);
    EXPECT_GT(std::filesystem::file_size(dir.file("a.png")), 0u);
    EXPECT_GT(std::filesystem::file_size(dir.file("a.exr")), 0u);
    Imf::RgbaInputFile in(dir.file("a.exr").c_str());
    Imath::Box2i box = in.dataWindow();
    EXPECT_EQ(box.max.x - box.min.x + 1, 4);
    std::vector<Imf::Rgba> px(8);
    in.setFrameBuffer(px.data(), 1, 4);
    in.readPixels(box.min.y, box.max.y);
    EXPECT_NEAR(float(px[5].g), 0.5f, 1e-3);  // linear radiance, not tone-mapped
    EXPECT_THROW(writeRender(dir.file("a.bmp"), img, 0), Error);
}

// A ground texture of 8-bit RGB is decoded from its 8-bit values (loadImageRgb8 and a table of the
// 256 values): exactly the linear reflectance the float channels give (loadImageChannels, v / 255,
// then sRGB decoding), for every value of every channel;
// a grey file, which the fast path declines, its grey in all three channels.
TEST(Render, GroundOf8BitRgbIsTheFloatChannelsDecoded) {
    test::TempDir dir;
    const int w = 256, h = 2;
    std::vector<uint8_t> rgb(size_t(w) * h * 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            uint8_t* px = &rgb[(size_t(y) * w + size_t(x)) * 3];
            px[0] = uint8_t(x);
            px[1] = uint8_t(255 - x);
            px[2] = uint8_t((x * 7 + y * 101) % 256);
        }
    writePngRgb(dir.file("rgb.png"), w, h, rgb);
    int fw = 0, fh = 0;
    std::array<std::vector<uint8_t>, 3> planes;
    ASSERT_TRUE(loadImageRgb8(dir.file("rgb.png"), {}, fw, fh, planes));
    EXPECT_EQ(fw, w);
    EXPECT_EQ(fh, h);
    const RgbImage fast = loadGround(dir.file("rgb.png"));
    const std::array<Image, 3> channels = loadImageChannels(dir.file("rgb.png"));
    ASSERT_EQ(fast.rgb.size(), channels[0].size() * 3);
    size_t differ = 0;
    for (size_t i = 0; i < channels[0].size(); ++i)
        for (size_t c = 0; c < 3; ++c) {
            const float want = srgbToLinear(std::clamp(channels[c].pixels[i], 0.0f, 1.0f));
            differ += fast.rgb[3 * i + c] != want;
            EXPECT_EQ(float(rgb[3 * i + c]) / 255.0f, channels[c].pixels[i]);
        }
    EXPECT_EQ(differ, 0u);
    EXPECT_FLOAT_EQ(fast.rgb[3 * 255], 1.0f);  // red 255: white reflectance
    EXPECT_EQ(fast.rgb[0], 0.0f);
    // A grey file: not 8-bit RGB, so loadImageChannels; its grey replicated.
    Image grey = makeImage(4, 1, 0.0f);
    for (int x = 0; x < 4; ++x) grey.pixels[size_t(x)] = float(x * 60) / 255.0f;
    writePng(dir.file("grey.png"), grey);
    EXPECT_FALSE(loadImageRgb8(dir.file("grey.png"), {}, fw, fh, planes));
    const RgbImage g = loadGround(dir.file("grey.png"));
    ASSERT_EQ(g.rgb.size(), 12u);
    for (int x = 0; x < 4; ++x) {
        EXPECT_NEAR(g.rgb[size_t(3 * x)], srgbToLinear(float(x * 60) / 255.0f), 1e-6f);
        EXPECT_EQ(g.rgb[size_t(3 * x)], g.rgb[size_t(3 * x + 2)]);
    }
    // Resampling asked for: the fast path declines.
    LoadOptions resample;
    resample.resampleTo = std::pair{128, 1};
    EXPECT_FALSE(loadImageRgb8(dir.file("rgb.png"), resample, fw, fh, planes));
}

// The tone map keeps each pixel's colour: decoded back to linear light, a gold pixel's luminance
// is the curve's value of its radiance's luminance, its hue is the radiance's and, while no
// channel reaches 1, so are its red/green/blue ratios (within the 8-bit rounding); at 3x, where
// red would pass 1, red is 1 and the pixel keeps more of its colour than the curve on each channel
// alone gave it. A grey is the curve's value, and the exposure is 2^ev.
TEST(Render, ToneMapKeepsEachPixelsColour) {
    const float gold[3] = {1.0f, 0.72f, 0.45f};
    const std::vector<float> levels = {0.1f, 0.3f, 1.0f, 3.0f};
    RgbImage img{int(levels.size()), 1, {}};
    for (float L : levels)
        for (float c : gold) img.rgb.push_back(L * c);
    const std::vector<uint8_t> out = toneMap(img, 0);
    const float hue = (gold[1] - gold[2]) / (gold[0] - gold[2]);
    float lastLuma = 0;
    for (size_t i = 0; i < levels.size(); ++i) {
        const float r = srgbToLinear(out[3 * i] / 255.0f), g = srgbToLinear(out[3 * i + 1] / 255.0f),
                    b = srgbToLinear(out[3 * i + 2] / 255.0f);
        const float L = levels[i], luma = 0.2126f * r + 0.7152f * g + 0.0722f * b;
        const float want = acesFilmic(L * (0.2126f * gold[0] + 0.7152f * gold[1] + 0.0722f * gold[2]));
        EXPECT_NEAR(luma, want, 0.02f * want) << L;
        EXPECT_GT(luma, lastLuma) << L;
        lastLuma = luma;
        EXPECT_NEAR((g - b) / (r - b), hue, 0.04f) << L;
        if (L <= 1.0f) {
            EXPECT_NEAR(g / r, gold[1], gold[1] * 0.03f) << L;
            EXPECT_NEAR(b / r, gold[2], gold[2] * 0.03f) << L;
        } else {
            EXPECT_EQ(out[3 * i], 255);
            EXPECT_LT(b / r, 0.97f * acesFilmic(L * gold[2]) / acesFilmic(L * gold[0])) << L;
        }
    }
    // Greys: the curve itself; the exposure doubles the radiance per stop.
    RgbImage grey{2, 1, {0.25f, 0.25f, 0.25f, 0.5f, 0.5f, 0.5f}};
    const std::vector<uint8_t> g0 = toneMap(grey, 0), g1 = toneMap(grey, 1);
    for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(g0[size_t(c)], std::lround(linearToSrgb(acesFilmic(0.25f)) * 255.0f));
        EXPECT_EQ(g1[size_t(c)], g0[size_t(3 + c)]);
    }
    // Black and negative radiance (never from the renderer) map to 0.
    RgbImage dark{1, 1, {0.0f, -1.0f, 0.0f}};
    const std::vector<uint8_t> d = toneMap(dark, 0);
    EXPECT_EQ(d[0] + d[1] + d[2], 0);
    // Where the curve reaches 1 (luminance 7.24) the pixel is white, however coloured; and so is
    // a radiance whose square would overflow, or an infinite one, not black or NaN.
    RgbImage bright{3, 1, {20.0f, 14.4f, 9.0f, 1e30f, 7e29f, 4e29f, INFINITY, 1.0f, 0.5f}};
    for (uint8_t v : toneMap(bright, 0)) EXPECT_EQ(v, 255);
    EXPECT_EQ(acesFilmic(1e30f), 1.0f);
    EXPECT_EQ(acesFilmic(INFINITY), 1.0f);
}

}  // namespace
}  // namespace nephele

namespace nephele {
namespace {

TEST(Render, VerticalExaggerationScalesHeightsAndThicknesses) {
    CloudModel m = test::squareModel(32, 0.25f, {{{16, 16, 3}, 8, 0.3f}, {{10, 12, 4}, 5, 0.3f}});
    CloudModel tall = m;
    tall.verticalScale *= 3;
    for (Metaball& b : tall.metaballs) b.center[2] *= 3;
    RenderOptions o;
    o.view = View::lookAt;
    o.width = 32;
    o.height = 24;
    o.eye = {16, 60, 20};
    o.target = {16, 16, 2};
    o.extinction = 1.0f;
    RgbImage ground{2, 2, std::vector<float>(12, 0.3f)};
    RenderResult a = renderModel(tall, ground, o);
    o.verticalExaggeration = 3;
    RenderResult b = renderModel(m, ground, o);
    EXPECT_EQ(a.radiance.rgb, b.radiance.rgb);
}

TEST(Render, NoSpacingLosesTheClouds) {
    // Regression: rays entering through the lattice's top face were dropped when the number of
    // cell levels was a multiple of the macro block, so some spacings rendered no cloud at all.
    CloudModel m = smallModel({{{16, 16, 4}, 8, 0.3f}, {{10, 12, 5}, 5, 0.3f}});
    RenderOptions o;
    o.width = 48;
    o.height = 32;
    o.extinction = 1.0f;
    std::vector<double> means;
    for (int levels = 60; levels < 72; ++levels) {
        o.volume.voxelZKm = 8.0f / float(levels);
        RenderResult r = renderModel(m, {2, 2, std::vector<float>(12, 0.3f)}, o);
        double s = 0;
        for (float v : r.radiance.rgb) s += v;
        means.push_back(s / double(r.radiance.rgb.size()));
    }
    double lo = *std::min_element(means.begin(), means.end()), hi = *std::max_element(means.begin(), means.end());
    EXPECT_LT((hi - lo) / hi, 0.02);
}

// The Henyey-Greenstein phase function is a probability density over the sphere: it integrates
// to 1 for any asymmetry (midpoint rule in cos theta; the azimuth gives 2 pi), and its mean
// cosine is g.
TEST(Shading, HenyeyGreensteinIntegratesToOneWithMeanCosineG) {
    for (float g : {-0.7f, 0.0f, 0.3f, 0.8f, 0.9f}) {
        const int n = 200000;
        double total = 0, meanCos = 0;
        for (int i = 0; i < n; ++i) {
            const double mu = -1.0 + (i + 0.5) * 2.0 / n;
            const double p = phaseHG(float(mu), g) * 2 * std::numbers::pi * 2.0 / n;
            total += p;
            meanCos += mu * p;
        }
        EXPECT_NEAR(total, 1.0, 1e-4) << "g = " << g;
        EXPECT_NEAR(meanCos, g, 1e-3) << "g = " << g;
    }
}

// The column's two-stream solution: with albedo 1 the flux reflected at the top, the diffuse
// flux out of the bottom and the direct beam through the column add up to the incident flux
// (pi mu0 for F0 = 1); with albedo < 1 they add up to less; the reflection grows with the
// column's optical depth, and the general solution (albedo 0.9995) approaches the conservative
// one in columns up to optical depth 8.
TEST(Shading, SkyLightIsDimmerAndLessBlueAtALowSun) {
    // Noon is kSkyColour exactly (the renders of an overhead sun do not change); a lower sun's
    // sky is dimmer in every channel and less blue; none at 6 degrees below the horizon.
    const Vec3 noon = skyLight(1.0f, true);
    EXPECT_FLOAT_EQ(noon.x, kSkyColour.x);
    EXPECT_FLOAT_EQ(noon.z, kSkyColour.z);
    Vec3 previous = noon;
    for (float deg : {60.0f, 35.0f, 20.0f, 10.0f, 5.0f, 2.0f}) {
        const Vec3 sky = skyLight(std::sin(deg * kPi / 180), true);
        EXPECT_LT(sky.z, previous.z) << deg;
        EXPECT_GT(sky.x / sky.z, previous.x / previous.z) << deg;
        if (deg == 10.0f)
            std::printf("sky light at 10 degrees / noon: %.3f %.3f %.3f\n", sky.x / noon.x, sky.y / noon.y,
                        sky.z / noon.z);
        previous = sky;
    }
    const Vec3 night = skyLight(std::sin(-6.5f * kPi / 180), true);
    EXPECT_EQ(night.x + night.y + night.z, 0.0f);
    EXPECT_EQ(skyLight(0.5f, false).z, kSkyColour.z);  // no air: the constant sky
}

// SunFrame::face against geometry: a point deep under a plane face tilted toward the sun, in a
// uniform medium, has depths straight up and toward the sun d / (n . up) and d / (n . sun); the
// face found from them is that plane (its sun cosine n . sun, the eye's n . eye), between the
// top (tauUp = mu0 tauSun) and a wall facing the sun (beyond it, still facing the sun).
TEST(Shading, TheLitFaceIsThePlaneTheDepthsCameThrough) {
    const Vec3 sun = sunDirection(135, 20), up{0, 0, 1};
    const Vec3 toward = normalize(Vec3{sun.x, sun.y, 0});
    const Vec3 eye = normalize(Vec3{0.3f, -0.5f, 0.8f});
    const SunFrame frame(sun, up);
    const float zenith = std::acos(sun.z), d = 1e5f;
    for (float f : {0.0f, 0.2f, 0.5f, 0.8f, 0.99f}) {
        const float alpha = f * zenith;
        const Vec3 n = up * std::cos(alpha) + toward * std::sin(alpha);
        const LitFace face = frame.face(eye, d / dot(n, up), d / dot(n, sun));
        EXPECT_NEAR(face.mu0, dot(n, sun), 1e-4f) << f;
        EXPECT_NEAR(face.muEye, dot(n, eye), 1e-4f) << f;
    }
    const LitFace top = frame.face(eye, sun.z * 3.0f, 3.0f);
    EXPECT_FLOAT_EQ(top.mu0, sun.z);
    EXPECT_FLOAT_EQ(top.muEye, eye.z);
    const LitFace wall = frame.face(eye, 1e6f, 1.0f);  // far beyond a wall facing the sun
    EXPECT_FLOAT_EQ(wall.mu0, 1.0f);
    EXPECT_NEAR(wall.muEye, dot(eye, sun), 1e-6f);
    const LitFace shaded = frame.face(eye, 1.0f, 50.0f);  // cloud toward the sun, none above
    EXPECT_FLOAT_EQ(shaded.mu0, sun.z);
    const SunFrame overhead({0, 0, 1}, up);
    EXPECT_FLOAT_EQ(overhead.face(eye, 100.0f, 1.0f).mu0, 1.0f);
    // Near the surface (depths within a mean free path) the face leans toward the top.
    const Vec3 n = up * std::cos(0.5f * zenith) + toward * std::sin(0.5f * zenith);
    const float shallow = frame.face(eye, 0.1f / dot(n, up), 0.1f / dot(n, sun)).mu0;
    EXPECT_GT(shallow, sun.z);
    EXPECT_LT(shallow, dot(n, sun) - 0.05f);
}

TEST(Shading, ColumnScatteringConservesEnergy) {
    for (float mu0 : {0.17f, 0.5f, 1.0f})
        for (float tc : {0.1f, 1.0f, 8.0f, 40.0f}) {
            auto balance = [&](float albedo, float& reflected) {
                const ColumnScattering ms(0.8f, albedo, mu0);
                const float t = ms.scale * tc;
                float I0, I1, J0, J1;
                ms.moments(0, t, I0, I1);
                ms.moments(t, t, J0, J1);
                reflected = 2 * kPi * (I0 / 2 + I1 / 3);
                const float down = 2 * kPi * (J0 / 2 - J1 / 3);
                return reflected + down + kPi * mu0 * std::exp(-t / ms.mu0);
            };
            float r1, r09, r0999;
            EXPECT_NEAR(balance(1.0f, r1), kPi * mu0, 1e-4 * kPi) << "mu0 " << mu0 << ", tau " << tc;
            EXPECT_LT(balance(0.9f, r09), kPi * mu0) << "mu0 " << mu0 << ", tau " << tc;
            balance(0.9995f, r0999);  // (in thicker columns the many scatterings absorb more)
            if (tc <= 8) {
                EXPECT_NEAR(r0999, r1, 0.02 * r1 + 1e-4) << "mu0 " << mu0 << ", tau " << tc;
            }
            EXPECT_LT(r09, r1);
            if (tc > 1) {
                float thinner;
                balance(1.0f, thinner);
                const ColumnScattering ms(0.8f, 1.0f, mu0);
                float I0, I1;
                ms.moments(0, ms.scale * tc / 2, I0, I1);
                EXPECT_GT(r1, 2 * kPi * (I0 / 2 + I1 / 3));
            }
        }
}

// The marches' four-at-a-time light (columnLight) is the scalar ColumnScattering's, lane by lane,
// with a different sun and eye cosine in each lane (the globe's march) and a slab deeper than the
// column's own (its top read toward the sun), and the exact-slab factor of each lane on the
// multiply scattered terms alone.
TEST(Shading, ColumnLightIsTheScalarColumnsLightInEachLane) {
    const ColumnScattering base(0.8f, 1.0f, 1.0f);
    const float k = base.scale, cSingle = 0.7f, cPeak = 0.3f;
    const float sigmaH[4] = {0.01f, 0.3f, 2.0f, 0.05f}, tauSun[4] = {0.0f, 0.8f, 12.0f, 40.0f},
                column[4] = {0.5f, 0.2f, 30.0f, 60.0f}, m[4] = {1.0f, 0.5f, 0.17f, 0.02f},
                mu[4] = {1.0f, 0.3f, -0.4f, 0.9f}, slab[4] = {1.0f, 0.8f, 1.3f, 2.0f};
    simd::F stepT, stepTs;
    const simd::F emitted = columnLight(base, simd::load(sigmaH), simd::load(tauSun), simd::load(column), simd::load(m),
                                        simd::load(mu), simd::load(slab), cSingle, cPeak, stepT, stepTs);
    for (int i = 0; i < 4; ++i) {
        ColumnScattering ms = base;
        ms.setSun(m[i]);
        const float dT = std::exp(-sigmaH[i]), dTs = std::exp(-k * sigmaH[i]);
        const float sunT = std::exp(-tauSun[i]), beam = std::exp(-k * tauSun[i]);
        const float tCol = m[i] * k * tauSun[i];
        const float diffuse = ms.diffuseSource(tCol, std::max(tCol, k * column[i]), mu[i], beam) * kSunIrradiance / kPi;
        const float expected = (1 - dT) * cSingle * sunT + (1 - dTs) * slab[i] * (cPeak * (beam - sunT) + diffuse);
        EXPECT_NEAR(emitted[i], expected, 2e-6f * std::abs(expected) + 1e-9f) << "lane " << i;
        EXPECT_NEAR(stepT[i], dT, 2e-7f) << "lane " << i;
        EXPECT_NEAR(stepTs[i], dTs, 2e-7f) << "lane " << i;
        EXPECT_GT(expected, 0.0f) << "lane " << i;
    }
}

// One octave loop serves both renderers: it is the sum of a^i p(cos; c^i g) exp(-b^i tau).
TEST(Shading, OctavesSumTheirTermsAsWrenningeEtAlWriteThem) {
    const float cosTheta = 0.4f, g = 0.8f, tau = 2.5f;
    for (int n : {1, 3, 6, 16}) {
        const Octaves octaves(cosTheta, g, n);
        double expected = 0;
        for (int i = 0; i < n; ++i)
            expected += std::pow(kOctaveA, i) * phaseHG(cosTheta, g * std::pow(kOctaveC, float(i))) *
                        std::exp(-std::pow(kOctaveB, i) * tau);
        EXPECT_NEAR(octaves.inScattered(std::exp(-tau)), expected, 1e-5 * expected) << n << " octaves";
    }
}

}  // namespace
}  // namespace nephele
