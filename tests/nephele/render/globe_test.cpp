#include "nephele/render/globe.h"
#include "nephele/render/atmosphere.h"
#include "nephele/render/render.h"

#include "nephele/core/synthesis.h"
#include "nephele/util/error.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

namespace nephele {
namespace {

constexpr int kW = 360, kH = 180;  // one pixel a degree

// A whole-Earth model with one metaball at each (lat, lon).
CloudModel globeModel(std::vector<LatLon> where, float radiusPx = 4) {
    CloudModel m;
    m.width = kW;
    m.height = kH;
    m.pixelSizeKm = mapPixelSizeKm(kW);
    m.verticalScale = 0.005f;  // 3 km thick at 6 px (111 km a pixel): a real cloud layer
    m.projection.kind = MapProjection::Kind::equirectangular;
    m.synthesis.backgroundValue = 0.1f;
    for (LatLon p : where) {
        double x = 0, y = 0;
        mapFromLatLon(m.projection, kW, kH, p, x, y);
        m.metaballs.push_back({{float(x), float(y), 0.05f}, radiusPx, 1.0f});  // 5.6 km up
    }
    return m;
}

RgbImage blackGround() { return {2, 1, std::vector<float>(6, 0.0f)}; }

RenderOptions globeView(LatLon eye, LatLon sun, bool atmosphere) {
    RenderOptions o;
    o.view = View::globe;
    o.width = o.height = 96;
    o.fovDeg = 0;
    o.ambient = 0;
    o.globe = {eye.latDeg, eye.lonDeg, 20000, sun.latDeg, sun.lonDeg, atmosphere};
    return o;
}

Vec3 pixel(const RenderResult& r, int x, int y) {
    const float* p = &r.radiance.rgb[(size_t(y) * size_t(r.radiance.width) + size_t(x)) * 3];
    return {p[0], p[1], p[2]};
}

TEST(Globe, AMetaballLandsUnderTheCameraAboveItsLatitudeAndLongitude) {
    const LatLon where{30, 45};
    CloudModel m = globeModel({where});
    RenderResult r = renderGlobe(m, blackGround(), globeView(where, where, false));
    // The brightest pixel is the image centre: the cloud sits at (30 N, 45 E) on the sphere.
    int bx = 0, by = 0;
    float best = -1;
    for (int y = 0; y < r.radiance.height; ++y)
        for (int x = 0; x < r.radiance.width; ++x)
            if (float v = pixel(r, x, y).x; v > best) best = v, bx = x, by = y;
    EXPECT_GT(best, 0.1f);
    EXPECT_NEAR(bx, 48, 1.5);
    EXPECT_NEAR(by, 48, 1.5);
    // From above the antipode the cloud is out of sight: all black.
    RenderResult far = renderGlobe(m, blackGround(), globeView({-30, -135}, where, false));
    float sum = 0;
    for (float v : far.radiance.rgb) sum += v;
    EXPECT_EQ(sum, 0.0f);
}

TEST(Globe, NorthIsUpAndEastIsRight) {
    CloudModel m = globeModel({{20, 0}, {0, 20}});  // one north, one east of (0, 0)
    RenderResult r = renderGlobe(m, blackGround(), globeView({0, 0}, {0, 0}, false));
    float top = 0, right = 0, bottom = 0, left = 0;
    for (int y = 0; y < 96; ++y)
        for (int x = 0; x < 96; ++x) {
            float v = pixel(r, x, y).x;
            if (y < 40 && std::abs(x - 48) < 8) top += v;
            if (y > 56 && std::abs(x - 48) < 8) bottom += v;
            if (x > 56 && std::abs(y - 48) < 8) right += v;
            if (x < 40 && std::abs(y - 48) < 8) left += v;
        }
    EXPECT_GT(top, 10 * bottom + 0.1f);
    EXPECT_GT(right, 10 * left + 0.1f);
}

TEST(Globe, TheNightSideIsDark) {
    // Grey ground, sun over (0, 0), camera over (0, 120): its centre is 120 degrees from the
    // sub-solar point and gets no sunlight, so it is black; the day side is lit.
    CloudModel m = globeModel({{0, 120}, {0, 10}});
    RgbImage grey{2, 1, std::vector<float>(6, 0.3f)};
    RenderResult night = renderGlobe(m, grey, globeView({0, 120}, {0, 0}, true));
    const Vec3 c = pixel(night, 48, 48);
    EXPECT_LT(c.x + c.y + c.z, 1e-4f);
    RenderResult day = renderGlobe(m, grey, globeView({0, 10}, {0, 0}, true));
    const Vec3 d = pixel(day, 48, 48);
    EXPECT_GT(d.x + d.y + d.z, 0.3f);
}

TEST(Globe, CloudsAtTheTerminatorAreRedderThanAtNoon) {
    // The same cloud seen from above: the sun overhead, then 85 degrees away (a 5 degree sun).
    const LatLon where{0, 0};
    CloudModel m = globeModel({where}, 6);
    CloudModel clear = m;
    clear.metaballs.clear();
    const RenderOptions noonView = globeView(where, where, true), duskView = globeView(where, {0, 85}, true);
    const Vec3 a = pixel(renderGlobe(m, blackGround(), noonView), 48, 48),
               b = pixel(renderGlobe(m, blackGround(), duskView), 48, 48);
    const Vec3 airNoon = pixel(renderGlobe(clear, blackGround(), noonView), 48, 48),
               airDusk = pixel(renderGlobe(clear, blackGround(), duskView), 48, 48);
    ASSERT_GT(b.z, 0.0f) << a.x << " " << a.y << " " << a.z << " / " << b.x << " " << b.y << " " << b.z;
    // The pixel is redder, though the blue air in front of the cloud is a third of its blue at
    // dusk (the cloud, lit at a grazing angle, is dim).
    EXPECT_GT(b.x / b.z, 1.1f * a.x / a.z);
    // The cloud's own light (the pixel less the cloud-free one: the air in front taken away, and
    // that below the cloud, which it hides) is reddened as the sunlight that reaches it: the
    // air's transmittance at its middle (5.6 km) for the 5 degree sun over the overhead one's.
    // (Without sky light every sun term has that colour: this checks the air's tint reaches the
    // cloud, whatever the multiple scattering; AWideLayerIsLitByColumnsAsInTheFlatViews checks
    // the columns.)
    const Vec3 sunDusk = sunlightAt(earthTransmittance(), 5.6f, std::sin(5.0f * 3.14159265f / 180.0f)),
               sunNoon = sunlightAt(earthTransmittance(), 5.6f, 1.0f);
    const float reddening = (sunDusk.x / sunDusk.z) / (sunNoon.x / sunNoon.z);  // 2.5
    const float cloudNoon = (a.x - airNoon.x) / (a.z - airNoon.z), cloudDusk = (b.x - airDusk.x) / (b.z - airDusk.z);
    EXPECT_GT(cloudDusk / cloudNoon, 0.8f * reddening);
    EXPECT_LT(cloudDusk / cloudNoon, 1.25f * reddening);
}

// The pixel where camera c sees point p.
std::pair<int, int> project(const Camera& c, Vec3 p) {
    Vec3 d = normalize(p - c.eye);
    float f = dot(d, c.forward), aspect = float(c.width) / float(c.height);
    float u = dot(d, c.right) / f / (c.tanHalfFovY * aspect), v = dot(d, c.up) / f / c.tanHalfFovY;
    return {int((u + 1) / 2 * float(c.width)), int((1 - v) / 2 * float(c.height))};
}

TEST(Globe, ThePoleIsOnePoint) {
    // Clouds on the map's rows near the top, but only at the eastern longitudes: at the pole
    // itself the map's columns all meet, so the view from above must not show them as a star.
    CloudModel m = globeModel({});
    for (int x = 0; x < kW / 2; x += 3)
        for (float y : {1.5f, 4.5f, 7.5f}) m.metaballs.push_back({{float(x), y, 0.05f}, 4.0f, 1.0f});
    RenderOptions o = globeView({90, 0}, {90, 0}, false);
    o.width = o.height = 400;
    RenderResult r = renderGlobe(m, blackGround(), o);
    for (float lat : {88.5f, 89.5f}) {
        const float R = float(kEarthRadiusKm) + 5;
        auto [x0, y0] = project(r.camera, ecefFromLatLon({lat, 0}, R));
        auto [x1, y1] = project(r.camera, ecefFromLatLon({lat, -180}, R));
        const float a = pixel(r, x0, y0).x, b = pixel(r, x1, y1).x;
        EXPECT_GT(a, 0.01f);
        EXPECT_NEAR(a, b, 0.02f * a) << lat;  // the zonal mean of the 84 degree ring
    }
}

TEST(Globe, CloudsCastShadowsAwayFromALowSun) {
    // A cloud at (0, 0), 167 km in radius, 11 km up; the sun 5 degrees above the eastern horizon.
    // The ground 60 km beyond its western edge lies in its shadow; 60 km beyond its eastern edge
    // it is as bright as without the cloud.
    CloudModel m;
    m.width = 720;
    m.height = 360;
    m.pixelSizeKm = mapPixelSizeKm(720);
    m.verticalScale = 0.02f;
    m.projection.kind = MapProjection::Kind::equirectangular;
    m.synthesis.backgroundValue = 0.1f;
    m.metaballs.push_back({{360.0f, 180.0f, 0.2f}, 3.0f, 1.0f});
    CloudModel clear = m;
    clear.metaballs.clear();
    RgbImage grey{2, 1, std::vector<float>(6, 0.5f)};
    RenderOptions o = globeView({0, 0}, {0, 85}, false);
    o.globe.altitudeKm = 3000;
    o.width = o.height = 300;
    o.extinction = 2.0f;
    RenderResult withCloud = renderGlobe(m, grey, o), without = renderGlobe(clear, grey, o);
    const double edgeDeg = (3.0 * m.pixelSizeKm + 60.0) / (kEarthRadiusKm * 3.14159265358979 / 180);
    auto ground = [&](const RenderResult& r, double lon) {
        auto [x, y] = project(r.camera, ecefFromLatLon({0, lon}, kEarthRadiusKm));
        return pixel(r, x, y).x;
    };
    EXPECT_LT(ground(withCloud, -edgeDeg), 0.5f * ground(without, -edgeDeg));  // shadowed
    EXPECT_NEAR(ground(withCloud, edgeDeg), ground(without, edgeDeg), 0.01f * ground(without, edgeDeg));
    EXPECT_GT(ground(without, edgeDeg), 0.0f);
}

// Multiple scattering on the globe is the flat views' (by columns, radial ones), which the light
// check holds against a path tracer: a wide layer seen from straight above has the flat
// satellite view's radiance, under an overhead sun over a black ground (the clouds alone) and
// under a 30 degree sun over a grey one (the sun's cosine set at the point, the ground lit by the
// column's diffuse light and seen through the delta-scaled transmittance); the octaves, which the
// globe used before, are far brighter than path tracing on such thin cloud.
TEST(Globe, AWideLayerIsLitByColumnsAsInTheFlatViews) {
    CloudModel m = globeModel({});
    for (int x = 160; x <= 200; x += 2)
        for (int y = 70; y <= 110; y += 2) m.metaballs.push_back({{float(x), float(y), 0.05f}, 4.0f, 0.3f});
    CloudModel flat = m;
    flat.projection = {};
    const RgbImage grey{2, 1, std::vector<float>(6, 0.5f)};
    struct Case {
        float sunElevationDeg;
        const RgbImage& ground;
    };
    for (const Case& c : {Case{90, blackGround()}, Case{30, grey}}) {
        RenderOptions f;
        f.view = View::satellite;
        f.width = kW;
        f.height = kH;
        f.sunElevationDeg = c.sunElevationDeg;  // the layer is uniform: the azimuth does not matter
        f.sunlightThroughAir = false;
        f.ambient = 0;
        f.extinction = 0.4f;  // the layer's optical depth about 1.5: thin cloud, where the octaves err most
        f.volume.voxelKm = float(m.pixelSizeKm) / 2;  // one lattice for both views
        f.volume.voxelZKm = 0.25f;
        f.stepVoxels = 0.1f;  // converged (the default step gives 0.8% less here)
        const RenderResult flatView = renderModel(flat, c.ground, f);
        // The sub-solar point 90 - elevation degrees east of the layer's middle at (0, 0).
        RenderOptions o = globeView({0, 0}, {0, 90 - c.sunElevationDeg}, false);
        o.globe.altitudeKm = 2000;
        o.fovDeg = 2;  // 70 km across: every ray looks straight down on the layer's middle
        o.extinction = f.extinction;
        o.volume = f.volume;
        const RenderResult columns = renderGlobe(m, c.ground, o);
        // Lit through its top (a uniform layer has no sunlit side), the faces are the columns.
        o.multipleScattering = MultipleScattering::faces;
        EXPECT_NEAR(pixel(renderGlobe(m, c.ground, o), 48, 48).x, pixel(columns, 48, 48).x,
                    0.005f * pixel(columns, 48, 48).x);
        o.multipleScattering = MultipleScattering::octaves;
        const RenderResult octaves = renderGlobe(m, c.ground, o);
        const float expected = pixel(flatView, kW / 2, kH / 2).x;  // (0, 0): the map's middle
        ASSERT_GT(expected, 0.01f);
        const float got = pixel(columns, 48, 48).x, before = pixel(octaves, 48, 48).x;
        // Measured: 1.5% above at 90 degrees, the octaves 8.3x.
        EXPECT_NEAR(got, expected, 0.03f * expected) << c.sunElevationDeg << " degrees; octaves " << before;
        EXPECT_GT(before, 1.2f * expected) << c.sunElevationDeg << " degrees";
        std::printf("sun %g degrees: flat %.5f, globe %.5f, octaves %.5f\n", c.sunElevationDeg, expected, got, before);
    }
}

TEST(Globe, ThePlanarModelIsRefused) {
    CloudModel m = globeModel({{0, 0}});
    m.projection = {};
    EXPECT_THROW(renderGlobe(m, blackGround(), globeView({0, 0}, {0, 0}, true)), Error);
}

TEST(Globe, FootprintsWrapAcrossTheMapsEdges) {
    // A metaball on the left edge also brightens the right edge of the synthesized map: the
    // footprint is periodic (pixel 358's centre is 2.5 px from x = 1 across the edge, as pixel 3's).
    CloudModel m = globeModel({});
    m.metaballs.push_back({{1.0f, 90.0f, 0.1f}, 6.0f, 0.5f});
    std::vector<float> bg(size_t(kW) * kH, 0.1f);
    std::vector<float> synth = synthesize(m, bg);
    auto at = [&](int x, int y) { return synth[size_t(y) * kW + size_t(x)]; };
    EXPECT_GT(at(kW - 2, 90), 0.1f + 1e-3f);  // 3 px left of the centre, across the edge
    EXPECT_NEAR(at(kW - 2, 90), at(3, 90), 1e-6f);
    EXPECT_FLOAT_EQ(at(kW / 2, 90), 0.1f);
    EXPECT_EQ(wrappedMetaballs(m).size(), 2u);
}

}  // namespace
}  // namespace nephele

namespace nephele {
namespace {

// A render cache gives the renders of one model the same pictures as renders without it, and a
// changed model is rebuilt (a miss), never drawn from the lattices of the one before.
TEST(RenderCache, ReusedLatticesGiveTheSamePicturesAndAChangedModelIsRebuilt) {
    CloudModel m = globeModel({{10, -40}, {-5, -30}, {20, -60}}, 6);
    RenderCache cache;
    for (LatLon sun : {LatLon{10, -40}, LatLon{0, 10}, LatLon{30, -80}}) {
        const RenderOptions o = globeView({10, -40}, sun, true);
        const RenderResult cached = renderModel(m, blackGround(), o, &cache), plain = renderModel(m, blackGround(), o);
        EXPECT_EQ(cached.radiance.rgb, plain.radiance.rgb);
    }
    EXPECT_EQ(cache.misses, 1);
    EXPECT_EQ(cache.hits, 2);
    m.metaballs[1].density *= 0.5f;  // another model: rebuilt, and the picture changes
    const RenderOptions o = globeView({10, -40}, {10, -40}, true);
    const RenderResult changed = renderModel(m, blackGround(), o, &cache), alone = renderModel(m, blackGround(), o);
    EXPECT_EQ(cache.misses, 2);
    EXPECT_EQ(changed.radiance.rgb, alone.radiance.rgb);

    // Flat views: the density lattice and macro grid shared by views with other suns and
    // cameras, and with the noise erosion (which dilates its own copy of the macro grid). The
    // spacing is given, as an animation gives it: else each camera's footprint on this
    // Earth-wide field would choose its own coarse lattice (VolumeOptions), tested below.
    CloudModel flat = m;
    flat.projection = {};
    RenderCache flatCache;
    for (int i = 0; i < 3; ++i) {
        RenderOptions f;
        f.width = 64;
        f.height = 36;
        f.volume.voxelKm = float(flat.pixelSizeKm);
        f.sunElevationDeg = 20.0f + 25.0f * float(i);
        f.obliqueAzimuthDeg = 90.0f * float(i);
        if (i == 2) {
            f.noise.amount = 1.0f;
            f.noise.scaleKm = 2000.0f;  // larger than the pixels: the erosion is on
        }
        const RenderResult cached = renderModel(flat, blackGround(), f, &flatCache),
                           uncached = renderModel(flat, blackGround(), f);
        EXPECT_EQ(cached.radiance.rgb, uncached.radiance.rgb) << i;
    }
    EXPECT_EQ(flatCache.misses, 1);
    EXPECT_EQ(flatCache.hits, 2);
    // A thumbnail's pixels are: it gets its own coarse lattice (a miss), the same picture as
    // without the cache, and a second one of the same size reuses it.
    RenderOptions thumb;
    thumb.width = 32;
    thumb.height = 18;
    const RenderResult small = renderModel(flat, blackGround(), thumb, &flatCache);
    EXPECT_GE(small.stats.voxel.x, 4.0f * float(flat.pixelSizeKm));
    EXPECT_EQ(small.radiance.rgb, renderModel(flat, blackGround(), thumb).radiance.rgb);
    EXPECT_EQ(flatCache.misses, 2);
    thumb.sunElevationDeg = 60;
    renderModel(flat, blackGround(), thumb, &flatCache);
    EXPECT_EQ(flatCache.misses, 2);
    RenderOptions exaggerated;
    exaggerated.width = 64;
    exaggerated.height = 36;
    exaggerated.volume.voxelKm = float(flat.pixelSizeKm);
    exaggerated.verticalExaggeration = 3;
    EXPECT_EQ(renderModel(flat, blackGround(), exaggerated, &flatCache).radiance.rgb,
              renderModel(flat, blackGround(), exaggerated).radiance.rgb);
    EXPECT_EQ(flatCache.misses, 3);
}

}  // namespace
}  // namespace nephele
