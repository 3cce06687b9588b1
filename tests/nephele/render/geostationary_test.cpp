// The geostationary projection end to end: the fixed grid against PROJ (through GDAL), and the
// round trip of issue 19: nephele's globe render of a known whole-Earth model seen from a
// geostationary satellite, fitted back with the geostationary projection, puts the clouds back
// where they are on the sphere (the parallax of their height corrected).
#include "nephele/core/geo.h"
#include "nephele/core/mosaic.h"
#include "nephele/fit/fit.h"
#include "nephele/fit/map_sector.h"
#include "nephele/io/georef.h"
#include "nephele/render/globe.h"
#include "nephele/render/render.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <span>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>

#include "test_util.h"

namespace nephele {
namespace {

MapProjection meteosatFrame(double radiusPx, double cx, double cy, double subLon = 0) {
    MapProjection g;
    g.kind = MapProjection::Kind::geostationary;
    g.subLonDeg = subLon;
    g.diskCx = cx, g.diskCy = cy, g.diskRadiusPx = radiusPx;
    return g;
}

Vec3 toVec(const double p[3]) { return {float(p[0]), float(p[1]), float(p[2])}; }

class FixedGrid : public testing::TestWithParam<bool> {};

TEST_P(FixedGrid, IsProjsGeos) {
    // PROJ's +proj=geos on WGS84, sweep y (Meteosat, Himawari) or x (GOES-R): x and y are h
    // times the scan angles; a geodetic latitude and longitude is nephele's sphere point of the
    // same latitude and longitude.
    const bool sweepX = GetParam();
    MapProjection g = meteosatFrame(500, 512, 512, 140.7);
    g.sweepX = sweepX;
    OGRSpatialReference geos, ll;
    ASSERT_EQ(
        geos.importFromProj4(sweepX ? "+proj=geos +h=35786000 +lon_0=140.7 +sweep=x +ellps=WGS84 +units=m +no_defs"
                                    : "+proj=geos +h=35786000 +lon_0=140.7 +sweep=y +ellps=WGS84 +units=m +no_defs"),
        OGRERR_NONE);
    ASSERT_EQ(ll.importFromProj4("+proj=longlat +ellps=WGS84 +no_defs"), OGRERR_NONE);
    ll.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    geos.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    std::unique_ptr<OGRCoordinateTransformation> t(OGRCreateCoordinateTransformation(&ll, &geos));
    ASSERT_TRUE(t);
    const double a = geoScanAnglePerPixel(g);
    for (double lat : {-60.0, -20.0, 0.0, 35.0, 70.0})
        for (double dlon : {-65.0, -30.0, 0.0, 12.0, 55.0}) {
            if (greatCircleKm({lat, 140.7 + dlon}, {0, 140.7}) > 8000) continue;  // beyond the limb
            double x = 140.7 + dlon, y = lat;
            ASSERT_TRUE(t->Transform(1, &x, &y));
            const Vec3 p = ecefFromLatLon({lat, 140.7 + dlon}, kEarthRadiusKm);
            const double q[3] = {p.x, p.y, p.z};
            double px = 0, py = 0;
            ASSERT_TRUE(geoPixelFromPoint(g, q, px, py));
            EXPECT_NEAR(px, 512 + x / 35786000.0 / a, 2e-3) << lat << "," << dlon;
            EXPECT_NEAR(py, 512 - y / 35786000.0 / a, 2e-3) << lat << "," << dlon;
            double back[3];
            ASSERT_TRUE(geoPointFromPixel(g, px, py, 0, back));
            EXPECT_NEAR(greatCircleKm(latLonFromEcef(toVec(back)), {lat, 140.7 + dlon}), 0, 1e-2);
        }
}

INSTANTIATE_TEST_SUITE_P(Geostationary, FixedGrid, testing::Values(false, true),
                         [](const testing::TestParamInfo<bool>& i) { return i.param ? "SweepX" : "SweepY"; });

TEST(Geostationary, PixelsAndPointsRoundTrip) {
    const MapProjection g = meteosatFrame(479, 500, 500);
    // The sub-satellite point is the disk's centre, seen straight down.
    double p[3];
    ASSERT_TRUE(geoPointFromPixel(g, 500, 500, 0, p));
    EXPECT_NEAR(p[0], kEarthRadiusKm, 1e-6);
    EXPECT_NEAR(geoCosZenith(g, 500, 500), 1.0, 1e-9);
    // The limb: the ray through the disk's edge grazes the sphere.
    EXPECT_FALSE(geoPointFromPixel(g, 500 + 479.5, 500, 0, p));
    EXPECT_TRUE(geoPointFromPixel(g, 500 + 478.5, 500, 0, p));
    EXPECT_LT(geoCosZenith(g, 500 + 478.5, 500), 0.12);
    // The pixel at the sub-satellite point: h x the scan angle (11.3 km for MTG's 479 px radius).
    EXPECT_NEAR(geoPixelSizeKm(g), 35786.0 * std::asin(6378.137 / 42164.137) / 479, 1e-9);
    for (double x : {40.0, 260.0, 500.0, 777.0, 950.0})
        for (double y : {80.0, 300.0, 640.0, 900.0})
            for (double h : {0.0, 12.0}) {
                if (!geoPointFromPixel(g, x, y, h, p)) continue;
                double bx = 0, by = 0;
                ASSERT_TRUE(geoPixelFromPoint(g, p, bx, by));
                EXPECT_NEAR(bx, x, 1e-6);
                EXPECT_NEAR(by, y, 1e-6);
                EXPECT_NEAR(length(toVec(p)), kEarthRadiusKm + h, 1e-3);
            }
    // The far side is hidden.
    const Vec3 far = ecefFromLatLon({0, 180}, kEarthRadiusKm + 10);
    const double q[3] = {far.x, far.y, far.z};
    double bx = 0, by = 0;
    EXPECT_FALSE(geoPixelFromPoint(g, q, bx, by));
}

TEST(Geostationary, TheSatelliteAndTheDiskComeFromAGeosGeoTiff) {
    // A 2 km fixed grid window (sweep x, as GOES-R) over 140.7 E whose pixel (10, 20) is the disk's centre.
    test::TempDir dir;
    const std::string path = dir.file("himawari.tif");
    GDALAllRegister();
    GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
    ASSERT_NE(gtiff, nullptr);
    GDALDataset* ds = gtiff->Create(path.c_str(), 64, 48, 1, GDT_Byte, nullptr);
    ASSERT_NE(ds, nullptr);
    OGRSpatialReference srs;
    ASSERT_EQ(srs.importFromProj4("+proj=geos +h=35785863 +lon_0=140.7 +sweep=x +R=6371000 +units=m +no_defs"),
              OGRERR_NONE);
    ds->SetSpatialRef(&srs);
    const double step = 2000.0;  // metres of h x scan angle
    double gt[6] = {-10 * step, step, 0, 20 * step, 0, -step};
    ds->SetGeoTransform(gt);
    GDALClose(GDALDataset::ToHandle(ds));
    const auto v = geostationaryFromFile(path);
    ASSERT_TRUE(v.has_value());
    EXPECT_NEAR(v->subLonDeg, 140.7, 1e-9);
    EXPECT_NEAR(v->satHeightKm, 35785.863, 1e-6);
    EXPECT_TRUE(v->sweepX);
    EXPECT_NEAR(v->diskCx, 10, 1e-9);
    EXPECT_NEAR(v->diskCy, 20, 1e-9);
    EXPECT_NEAR(v->diskRadiusPx, std::asin(6378.137 / (6378.137 + 35785.863)) * 35785863.0 / step, 1e-6);
    EXPECT_NEAR(v->scanAnglePerPixel, step / 35785863.0, 1e-15);
    EXPECT_TRUE(v->noSubLon.empty() && v->noHeight.empty() && v->noSweep.empty());  // no grid mapping to lack them
    EXPECT_FALSE(geostationaryFromFile(test::sample("irma_goes13_ir_20170907_1215Z.png")).has_value());
}

// A +proj=geos geotransform that is no fixed grid is refused naming the file: pixels not square
// in scan angle (a scale_factor missing on one axis), rows running north, a limb under a pixel
// from the centre (scan angles in radians taken for metres the other way round).
TEST(Geostationary, AGeosGeoTiffThatIsNoFixedGridIsRefused) {
    test::TempDir dir;
    GDALAllRegister();
    GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
    ASSERT_NE(gtiff, nullptr);
    auto write = [&](const std::string& name, std::array<double, 6> gt) {
        const std::string path = dir.file(name);
        GDALDataset* ds = gtiff->Create(path.c_str(), 16, 16, 1, GDT_Byte, nullptr);
        OGRSpatialReference srs;
        srs.importFromProj4("+proj=geos +h=35786023 +lon_0=-75 +sweep=x +R=6371000 +units=m +no_defs");
        ds->SetSpatialRef(&srs);
        ds->SetGeoTransform(gt.data());
        GDALClose(GDALDataset::ToHandle(ds));
        return path;
    };
    const double step = 2004.0;
    auto refusal = [](const std::string& path) {
        try {
            geostationaryFromFile(path);
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("(accepted)");
    };
    auto refused = [&](const std::string& name, std::array<double, 6> gt, const std::string& message) {
        const std::string what = refusal(write(name, gt));
        EXPECT_NE(what.find(name + ": " + message), std::string::npos) << what;
    };
    refused("unequal.tif", {-8 * step, step, 0, 8 * step, 0, -2 * step}, "the scan angle of a pixel is");
    refused("north.tif", {-8 * step, step, 0, -8 * step, 0, step}, "its +proj=geos geotransform runs north");
    refused("radians.tif", {-8 * 35786023.0, 35786023.0, 0, 8 * 35786023.0, 0, -35786023.0},
            "its scan angle of 1 rad a pixel puts the Earth's limb 0.1519 pixels");
    EXPECT_TRUE(geostationaryFromFile(write("good.tif", {-8 * step, step, 0, 8 * step, 0, -step})).has_value());
}

// A whole-Earth model of clouds with 12 km tops at the given places (map of 1024 x 512).
CloudModel knownClouds(std::span<const LatLon> clouds) {
    constexpr int kMapW = 1024, kMapH = 512;
    CloudModel known;
    known.width = kMapW, known.height = kMapH;
    known.pixelSizeKm = mapPixelSizeKm(kMapW);  // 39.1 km
    known.projection.kind = MapProjection::Kind::equirectangular;
    known.synthesis.backgroundValue = 0.0f;
    const float radiusPx = 1.6f, topKm = 12.0f, halfKm = 2.5f;
    known.verticalScale = float(halfKm / (radiusPx * known.pixelSizeKm));
    for (LatLon c : clouds) {
        double x = 0, y = 0;
        mapFromLatLon(known.projection, kMapW, kMapH, c, x, y);
        known.metaballs.push_back({{float(x), float(y), float((topKm - halfKm) / known.pixelSizeKm)}, radiusPx, 0.4f});
    }
    return known;
}

// The square window W x H (W == H) of the fixed grid (8 km pixels at the sub-satellite point) of the satellite
// above subLon whose centre is at centre; its image: the globe renderer's view of known from
// the satellite (a pinhole, oversampled 2x), resampled along each pixel's line of sight (the
// satellite scans in equal angles), scaled to a peak of 0.8 (normalise) or as rendered.
Image satelliteView(const CloudModel& known, double subLon, LatLon centreLL, int W, int H, MapProjection& disk,
                    bool normalise = true, std::optional<float> extinction = std::nullopt) {
    const double radiusPx8 = std::asin(kWgs84EquatorialKm / (kWgs84EquatorialKm + 35786.0)) * 35786.0 / 8.0;
    double wx = 0, wy = 0;
    disk = meteosatFrame(radiusPx8, 0, 0, subLon);
    {
        const Vec3 mid = ecefFromLatLon(centreLL, kEarthRadiusKm);
        const double q[3] = {mid.x, mid.y, mid.z};
        EXPECT_TRUE(geoPixelFromPoint(disk, q, wx, wy));
    }
    disk.diskCx = W / 2.0 - wx, disk.diskCy = H / 2.0 - wy;  // the window's centre there

    const Vec3 eye = geoSatellitePosition(disk);
    double centre[3];
    EXPECT_TRUE(geoPointFromPixel(disk, W / 2.0, H / 2.0, 0, centre));
    Camera cam;
    cam.width = 2 * W, cam.height = 2 * H;
    cam.eye = eye;
    cam.forward = normalize(toVec(centre) - eye);
    cam.right = normalize(cross(cam.forward, Vec3{0, 0, 1}));
    cam.up = cross(cam.right, cam.forward);
    cam.tanHalfFovY = float(std::tan(0.6 * H * geoScanAnglePerPixel(disk)));
    RenderOptions o;
    o.view = View::globe;
    o.width = cam.width, o.height = cam.height;
    o.camera = cam;
    o.ambient = 0;
    o.globe = {0, 0, 35786, 0, 0, false};
    o.extinction = extinction;
    const RenderResult r = renderGlobe(known, RgbImage{2, 1, std::vector<float>(6, 0.0f)}, o);

    Image target = makeImage(W, H, 0.0f);
    float peak = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double p[3];
            if (!geoPointFromPixel(disk, x + 0.5, y + 0.5, 0, p)) {  // beyond the limb: off the Earth
                target.valid[size_t(y) * W + size_t(x)] = 0;
                continue;
            }
            const Vec3 d = toVec(p) - eye;
            const float f = dot(d, cam.forward);
            const float u = dot(d, cam.right) / f / cam.tanHalfFovY, v = dot(d, cam.up) / f / cam.tanHalfFovY;
            const float px = (u + 1) * 0.5f * float(cam.width) - 0.5f, py = (1 - v) * 0.5f * float(cam.height) - 0.5f;
            const int i0 = std::clamp(int(std::floor(px)), 0, cam.width - 2),
                      j0 = std::clamp(int(std::floor(py)), 0, cam.height - 2);
            const float tx = std::clamp(px - float(i0), 0.0f, 1.0f), ty = std::clamp(py - float(j0), 0.0f, 1.0f);
            auto lum = [&](int i, int j) {
                const float* c = &r.radiance.rgb[(size_t(j) * size_t(cam.width) + size_t(i)) * 3];
                return (c[0] + c[1] + c[2]) / 3.0f;
            };
            const float a = lum(i0, j0) + tx * (lum(i0 + 1, j0) - lum(i0, j0));
            const float b = lum(i0, j0 + 1) + tx * (lum(i0 + 1, j0 + 1) - lum(i0, j0 + 1));
            target.pixels[size_t(y) * W + size_t(x)] = a + ty * (b - a);
            peak = std::max(peak, a + ty * (b - a));
        }
    EXPECT_GT(peak, 0.0f);
    if (normalise)
        for (float& v : target.pixels) v = 0.8f * v / std::max(peak, 1e-6f);
    return target;
}

// The fit of a satellite's window with cloud tops at 12 km (what --heights ir gives for such tops).
FitResult fitWindow(const Image& target, const MapProjection& disk, int maxMetaballs) {
    FitInputs in;
    in.target = target;
    in.imageName = "globe render";
    in.projection = disk;
    in.pixelSizeKm = geoPixelSizeKm(disk);
    in.cloudTopsKm = makeImage(target.width, target.height, 12.0f);
    FitOptions fo;
    fo.maxMetaballs = maxMetaballs;
    fo.backgroundValue = 0.0f;
    fo.threshold = 0.02f;
    fo.detail = DetailMode::none;
    return fitMetaballs(in, fo);
}

// The round trip. Three clouds with 12 km tops on a whole-Earth model, rendered by the globe
// renderer from the satellite above 0 E and resampled into its fixed grid, then fitted with the
// geostationary projection.
TEST(Geostationary, AGlobeRenderFittedBackPutsTheCloudsWhereTheyAre) {
    const LatLon clouds[] = {{20, 45}, {28, 38}, {12, 52}};
    const CloudModel known = knownClouds(clouds);
    const int W = 300, H = 300;
    MapProjection disk;
    const Image target = satelliteView(known, 0, {20, 45}, W, H, disk);
    const FitResult fit = fitWindow(target, disk, 300);
    const double pixelKm = geoPixelSizeKm(disk);
    ASSERT_NEAR(pixelKm, 8.0, 1e-6);
    ASSERT_EQ(fit.model.projection, disk);
    ASSERT_GE(fit.model.metaballs.size(), 3u);  // at least one for each cloud (checked below)

    // Each cloud's place: the density-weighted mean of the fitted metaballs near it, on the
    // sphere where its pixel's line of sight reaches its height (corrected), or where it
    // reaches the ground (the position the image shows: the parallax uncorrected).
    const double km = fit.model.pixelSizeKm;
    for (LatLon c : clouds) {
        Vec3 corrected{0, 0, 0}, naive{0, 0, 0};
        double weight = 0;
        for (const Metaball& b : fit.model.metaballs) {
            double p[3], g[3];
            ASSERT_TRUE(geoPointFromPixel(disk, b.center[0], b.center[1], b.center[2] * km, p));
            ASSERT_TRUE(geoPointFromPixel(disk, b.center[0], b.center[1], 0, g));
            if (greatCircleKm(latLonFromEcef(toVec(p)), c) > 150) continue;
            const double w = double(b.density) * b.radius * b.radius * b.radius;
            corrected = corrected + normalize(toVec(p)) * float(w);
            naive = naive + normalize(toVec(g)) * float(w);
            weight += w;
        }
        ASSERT_GT(weight, 0) << "no metaball near " << c.latDeg << "," << c.lonDeg;
        const double errCorrected = greatCircleKm(latLonFromEcef(corrected), c);
        const double errNaive = greatCircleKm(latLonFromEcef(naive), c);
        EXPECT_LT(errCorrected, pixelKm) << "cloud at " << c.latDeg << "," << c.lonDeg;
        // Without the correction the cloud sits ~ h tan(zenith) further from the sub-satellite point.
        EXPECT_GT(errNaive, pixelKm) << "cloud at " << c.latDeg << "," << c.lonDeg;
        std::printf("cloud %g,%g: %.2f km off corrected, %.2f km uncorrected\n", c.latDeg, c.lonDeg, errCorrected,
                    errNaive);
    }
}

// A disk model's projection and size only, for the weights.
CloudModel diskOnly(double subLon, double radiusPx = 500) {
    CloudModel m;
    m.width = m.height = int(2 * radiusPx + 2);
    m.projection = meteosatFrame(radiusPx, radiusPx + 1, radiusPx + 1, subLon);
    m.pixelSizeKm = geoPixelSizeKm(m.projection);
    return m;
}

TEST(Mosaic, TheMostDirectSatelliteLeadsAndTheSeamIsBlended) {
    const CloudModel a = diskOnly(0), b = diskOnly(60), c = diskOnly(140);
    const MosaicDisk disks[] = {{&a, nullptr, "a"}, {&b, nullptr, "b"}, {&c, nullptr, "c"}};
    double w[3];
    // Beyond the seams: the satellite overhead alone.
    mosaicWeights(disks, {0, 5}, 5.0, w);
    EXPECT_EQ(w[0], 1.0);
    EXPECT_EQ(w[1] + w[2], 0.0);
    mosaicWeights(disks, {-10, 62}, 5.0, w);
    EXPECT_EQ(w[1], 1.0);
    // Halfway between two satellites on the equator: equal zenith angles, half each.
    mosaicWeights(disks, {0, 30}, 5.0, w);
    EXPECT_NEAR(w[0], 0.5, 1e-6);  // float ground points
    EXPECT_NEAR(w[1], 0.5, 1e-6);
    EXPECT_EQ(w[2], 0.0);
    // No satellite sees the far side of the Earth from all three.
    mosaicWeights(disks, {0, -110}, 5.0, w);
    EXPECT_EQ(w[0] + w[1] + w[2], 0.0);
    // Everywhere: the weights sum to 1 where a satellite sees the point, and change
    // continuously across the seams (no step larger than a 0.1 degree step of the point allows).
    double prev[3] = {0, 0, 0};
    for (double lon = -60; lon <= 200; lon += 0.1) {
        mosaicWeights(disks, {12, lon}, 5.0, w);
        const double sum = w[0] + w[1] + w[2];
        EXPECT_NEAR(sum, 1.0, 1e-12) << lon;
        if (lon > -59.9) {
            for (int k = 0; k < 3; ++k) EXPECT_LT(std::abs(w[k] - prev[k]), 0.05) << lon;
        }
        std::copy(w, w + 3, prev);
    }
}

// Each cloud's place on the sphere and its integral of the vertical optical depth (sum of
// q R^3 vs over the metaballs within 150 km; in map pixels of the mosaic).
struct CloudMass {
    LatLon place;
    double mass = 0;
    size_t metaballs = 0;
};
CloudMass cloudIn(const CloudModel& m, LatLon c) {
    CloudMass out;
    Vec3 sum{0, 0, 0};
    for (const Metaball& b : m.metaballs) {
        const LatLon ll = latLonFromMap(m.projection, m.width, m.height, b.center[0], b.center[1]);
        if (greatCircleKm(ll, c) > 150) continue;
        const double w = double(b.density) * b.radius * b.radius * b.radius * m.verticalScale;
        sum = sum + ecefFromLatLon(ll, 1.0) * float(w);
        out.mass += w;
        ++out.metaballs;
    }
    out.place = latLonFromEcef(sum);
    return out;
}

// Two satellites, above 0 E and 60 E, see three clouds with 12 km tops: one nearer each
// satellite and one on the seam between them. Each window is fitted in its satellite's view and
// the two made one whole-Earth model.
TEST(Mosaic, TwoSatellitesFitBackIntoOneWholeEarthModel) {
    const LatLon nearA{18, 20}, seam{15, 30}, nearB{12, 40};
    const LatLon clouds[] = {nearA, seam, nearB};
    const CloudModel known = knownClouds(clouds);
    MapProjection gridA, gridB;
    const Image imageA = satelliteView(known, 0, seam, 360, 360, gridA);
    const Image imageB = satelliteView(known, 60, seam, 360, 360, gridB);
    const FitResult fitA = fitWindow(imageA, gridA, 400), fitB = fitWindow(imageB, gridB, 400);
    const MosaicDisk both[] = {{&fitA.model, nullptr, "A"}, {&fitB.model, nullptr, "B"}};
    MosaicOptions o;
    o.width = 4096;  // 9.8 km pixels
    const MosaicResult m = mosaicDisks(both, o);
    const MosaicResult onlyA = mosaicDisks(std::span(both, 1), o), onlyB = mosaicDisks(std::span(both + 1, 1), o);
    ASSERT_EQ(m.model.projection.kind, MapProjection::Kind::equirectangular);
    ASSERT_EQ(m.model.width, 4096);

    for (LatLon c : clouds) {
        const CloudMass all = cloudIn(m.model, c), a = cloudIn(onlyA.model, c), b = cloudIn(onlyB.model, c);
        std::printf("cloud %g,%g: %.2f km off; mass %.4g (A alone %.4g, B alone %.4g), %zu metaballs\n", c.latDeg,
                    c.lonDeg, greatCircleKm(all.place, c), all.mass, a.mass, b.mass, all.metaballs);
        ASSERT_GT(a.mass, 0);
        ASSERT_GT(b.mass, 0);
        // Where it is, parallax corrected: within a pixel of the fixed grids (8 km).
        EXPECT_LT(greatCircleKm(all.place, c), 8.0) << c.latDeg << "," << c.lonDeg;
        // Both satellites' fits, made whole-Earth alone, hold the same cloud: the footprint's
        // elongation and cos(zenith) undo the slant view (zenith 20 to 48 degrees here).
        EXPECT_NEAR(a.mass / b.mass, 1.0, 0.25) << c.latDeg << "," << c.lonDeg;
    }
    // Beyond the seam each cloud is its nearer satellite's alone: exactly the metaballs that
    // satellite's fit gives by itself.
    EXPECT_EQ(cloudIn(m.model, nearA).mass, cloudIn(onlyA.model, nearA).mass);
    EXPECT_EQ(cloudIn(m.model, nearA).metaballs, cloudIn(onlyA.model, nearA).metaballs);
    EXPECT_EQ(cloudIn(m.model, nearB).mass, cloudIn(onlyB.model, nearB).mass);
    EXPECT_EQ(cloudIn(m.model, nearB).metaballs, cloudIn(onlyB.model, nearB).metaballs);
    // On the seam, half of each: the mean of the two, not their sum.
    const double seamAll = cloudIn(m.model, seam).mass;
    const double seamA = cloudIn(onlyA.model, seam).mass, seamB = cloudIn(onlyB.model, seam).mass;
    EXPECT_NEAR(seamAll / (0.5 * (seamA + seamB)), 1.0, 0.05);
    // The satellites' shares of the Earth: 0 E leads west of 30 E, 60 E east of it, in the windows.
    EXPECT_GT(m.parts[0].leadArea, 0.0);
    EXPECT_GT(m.parts[1].leadArea, 0.0);
    EXPECT_GT(m.unseenArea, 0.9);  // two windows of 2,900 km see a small part of the Earth
}

// A disk model of known metaballs (64 km radius, at satellite zenith angles of 15 to 62
// degrees), made whole-Earth alone, seen from its own satellite looks as the disk model does:
// the same clouds in the same pixels with the same optical depth (the cos(zenith) that the
// globe renderer applies to a disk's density, here in the metaballs' densities; the footprint
// stretched along the line of sight). Rendered optically thin (extinction 0.02 / km: radiance
// in proportion to the optical depth), summed over the window and compared pixel by pixel.
TEST(Mosaic, ADiskMadeWholeEarthLooksAsTheDiskFromItsSatellite) {
    const double radiusPx8 = std::asin(kWgs84EquatorialKm / (kWgs84EquatorialKm + 35786.0)) * 35786.0 / 8.0;
    CloudModel disk;
    disk.width = disk.height = int(2 * radiusPx8) + 2;
    disk.projection = meteosatFrame(radiusPx8, disk.width / 2.0, disk.height / 2.0, 0);
    disk.pixelSizeKm = geoPixelSizeKm(disk.projection);
    disk.verticalScale = 0.5f;
    disk.synthesis.backgroundValue = 0.0f;
    const LatLon places[] = {{15, 30}, {5, 14}, {28, 44}, {10, 50}, {25, 20}, {-2, 40}};
    for (LatLon c : places) {
        const Vec3 p = ecefFromLatLon(c, kEarthRadiusKm + 6.0);
        const double q[3] = {p.x, p.y, p.z};
        double x = 0, y = 0;
        ASSERT_TRUE(geoPixelFromPoint(disk.projection, q, x, y));
        disk.metaballs.push_back({{float(x), float(y), float(6.0 / disk.pixelSizeKm)}, 8.0f, 0.5f});
    }
    const MosaicDisk one[] = {{&disk, nullptr, "disk"}};
    MosaicOptions o;
    o.width = 4096;
    const MosaicResult m = mosaicDisks(one, o);
    ASSERT_EQ(m.parts[0].metaballsKept, disk.metaballs.size());
    MapProjection grid;
    const Image fromDisk = satelliteView(disk, 0, {15, 32}, 400, 400, grid, false, 0.02f);
    const Image fromMap = satelliteView(m.model, 0, {15, 32}, 400, 400, grid, false, 0.02f);
    double sd = 0, sm = 0, sdm = 0, sdd = 0, smm = 0, n = 0;
    for (size_t i = 0; i < fromDisk.size(); ++i) {
        if (!fromDisk.valid[i]) continue;
        const double d = fromDisk.pixels[i], mm = fromMap.pixels[i];
        sd += d, sm += mm, sdm += d * mm, sdd += d * d, smm += mm * mm, n += 1;
    }
    const double corr = (sdm - sd * sm / n) / std::sqrt((sdd - sd * sd / n) * (smm - sm * sm / n));
    std::printf("the whole-Earth model's radiance / the disk's %.4f, correlation %.4f\n", sm / sd, corr);
    EXPECT_NEAR(sm / sd, 1.0, 0.05);
    EXPECT_GT(corr, 0.97);
}

TEST(Mosaic, RefusesADiskThatIsNotGeostationary) {
    const CloudModel a = diskOnly(0);
    CloudModel flat;
    flat.width = flat.height = 10;
    const MosaicDisk disks[] = {{&a, nullptr, "a.json"}, {&flat, nullptr, "flat.json"}};
    try {
        mosaicDisks(disks, {});
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("flat.json"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("not a geostationary"), std::string::npos) << e.what();
    }
}

// A map of a disk (an equidistant-cylindrical sector across the date line, as GeoIPS's GK-2A
// sector is) resampled back into the satellite's fixed grid: a marker at a known latitude and
// longitude lands on the fixed-grid pixel that sees it.
TEST(MapSector, AMapOfTheDiskComesBackIntoTheFixedGrid) {
    const std::array<double, 4> bounds{38.2711, -89.9289, 218.1289, 89.9289};  // GeoIPS geokompsat
    const int mapW = 900, mapH = 900;
    const LatLon marker{-18.0, 158.0};  // the Coral Sea
    Image map = makeImage(mapW, mapH, 0.1f);
    for (int y = 0; y < mapH; ++y)
        for (int x = 0; x < mapW; ++x) {
            const double lon = bounds[0] + (x + 0.5) / mapW * (bounds[2] - bounds[0]);
            const double lat = bounds[3] - (y + 0.5) / mapH * (bounds[3] - bounds[1]);
            if (greatCircleKm({lat, lon}, marker) < 150) map.pixels[size_t(y) * mapW + size_t(x)] = 0.9f;
            if (greatCircleKm({lat, lon}, {0, 128.2}) > 9000) map.valid[size_t(y) * mapW + size_t(x)] = 0;
        }
    FitInputSpec spec;
    spec.image = "sector.png";
    spec.projection.kind = MapProjection::Kind::geostationary;
    spec.subLonDeg = 128.2;
    spec.mapBounds = bounds;
    const FitInputs in = fitInputsFromImages(map, std::nullopt, std::nullopt, spec);
    const MapProjection& g = in.projection;
    ASSERT_TRUE(g.isGeostationary());
    EXPECT_EQ(g.subLonDeg, 128.2);
    // The sub-satellite pixel as large as the map's along the equator (179.86 degrees / 900 px).
    EXPECT_NEAR(in.pixelSizeKm, (bounds[2] - bounds[0]) / mapW * std::numbers::pi / 180 * kEarthRadiusKm, 1e-9);
    EXPECT_EQ(in.target.width, fixedGridSize(g));
    // The marker's centre: the bright pixels' mean, against the pixel that sees the marker.
    double sx = 0, sy = 0, n = 0;
    for (int y = 0; y < in.target.height; ++y)
        for (int x = 0; x < in.target.width; ++x)
            if (in.target.valid[size_t(y) * size_t(in.target.width) + size_t(x)] && in.target.at(x, y) > 0.5f)
                sx += x + 0.5, sy += y + 0.5, n += 1;
    ASSERT_GT(n, 10);
    const Vec3 p = ecefFromLatLon(marker, kEarthRadiusKm);
    const double q[3] = {p.x, p.y, p.z};
    double mx = 0, my = 0;
    ASSERT_TRUE(geoPixelFromPoint(g, q, mx, my));
    EXPECT_NEAR(sx / n, mx, 0.5);
    EXPECT_NEAR(sy / n, my, 0.5);
    // Beyond 9,000 km from the sub-satellite point the map is masked, and so is the grid.
    size_t validFar = 0;
    for (int y = 0; y < in.target.height; ++y)
        for (int x = 0; x < in.target.width; ++x) {
            double ground[3];
            if (!geoPointFromPixel(g, x + 0.5, y + 0.5, 0, ground)) continue;
            if (greatCircleKm(latLonFromEcef(toVec(ground)), {0, 128.2}) > 9100 &&
                in.target.valid[size_t(y) * size_t(in.target.width) + size_t(x)])
                ++validFar;
        }
    EXPECT_EQ(validFar, 0u);
}

}  // namespace
}  // namespace nephele
