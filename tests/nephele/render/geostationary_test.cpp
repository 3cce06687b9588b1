// The geostationary projection end to end: the fixed grid against PROJ (through GDAL), and the
// round trip of issue 19: nephele's globe render of a known whole-Earth model seen from a
// geostationary satellite, fitted back with the geostationary projection, puts the clouds back
// where they are on the sphere (the parallax of their height corrected).
#include "nephele/core/geo.h"
#include "nephele/fit/fit.h"
#include "nephele/io/georef.h"
#include "nephele/render/globe.h"
#include "nephele/render/render.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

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
    // PROJ's +proj=geos on the sphere, sweep y (Meteosat, Himawari) or x (GOES-R): x and y are h
    // times the scan angles.
    const bool sweepX = GetParam();
    MapProjection g = meteosatFrame(500, 512, 512, 140.7);
    g.sweepX = sweepX;
    OGRSpatialReference geos, ll;
    ASSERT_EQ(
        geos.importFromProj4(sweepX ? "+proj=geos +h=35786000 +lon_0=140.7 +sweep=x +R=6371000 +units=m +no_defs"
                                    : "+proj=geos +h=35786000 +lon_0=140.7 +sweep=y +R=6371000 +units=m +no_defs"),
        OGRERR_NONE);
    ASSERT_EQ(ll.importFromProj4("+proj=longlat +R=6371000 +no_defs"), OGRERR_NONE);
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
    EXPECT_NEAR(geoPixelSizeKm(g), 35786.0 * std::asin(6371.0 / 42157.0) / 479, 1e-9);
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
    EXPECT_NEAR(v->diskRadiusPx, std::asin(6371.0 / (6371.0 + 35785.863)) * 35785863.0 / step, 1e-6);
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
            "its scan angle of 1 rad a pixel puts the Earth's limb 0.1517 pixels");
    EXPECT_TRUE(geostationaryFromFile(write("good.tif", {-8 * step, step, 0, 8 * step, 0, -step})).has_value());
}

// The round trip. Three clouds with 12 km tops on a whole-Earth model, rendered by the globe
// renderer from the satellite above 0 E and resampled into its fixed grid (the globe camera
// is a pinhole; the satellite scans in equal angles), then fitted with the geostationary
// projection and cloud tops at 12 km (what --heights ir gives for such tops).
TEST(Geostationary, AGlobeRenderFittedBackPutsTheCloudsWhereTheyAre) {
    constexpr int kMapW = 1024, kMapH = 512;
    const LatLon clouds[] = {{20, 45}, {28, 38}, {12, 52}};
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

    // The satellite's fixed grid: 8 km pixels at the sub-satellite point; the image is the
    // window of it around the clouds.
    const double radiusPx8 = std::asin(6371.0 / 42157.0) * 35786.0 / 8.0;
    const int W = 300, H = 300;
    double wx = 0, wy = 0;
    MapProjection disk = meteosatFrame(radiusPx8, 0, 0);
    {
        const Vec3 mid = ecefFromLatLon({20, 45}, kEarthRadiusKm);
        const double q[3] = {mid.x, mid.y, mid.z};
        ASSERT_TRUE(geoPixelFromPoint(disk, q, wx, wy));
    }
    disk.diskCx = W / 2.0 - wx, disk.diskCy = H / 2.0 - wy;  // the window's centre at 20 N 45 E

    // Render with a pinhole camera from the satellite covering the window, oversampled 2x.
    const Vec3 eye = geoSatellitePosition(disk);
    double centre[3];
    ASSERT_TRUE(geoPointFromPixel(disk, W / 2.0, H / 2.0, 0, centre));
    Camera cam;
    cam.width = cam.height = 2 * W;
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
    const RenderResult r = renderGlobe(known, RgbImage{2, 1, std::vector<float>(6, 0.0f)}, o);

    // Resample into the fixed grid: each pixel's line of sight, where the pinhole image has it.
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
    ASSERT_GT(peak, 0.0f);
    for (float& v : target.pixels) v = 0.8f * v / peak;

    FitInputs in;
    in.target = target;
    in.imageName = "globe render";
    in.projection = disk;
    in.pixelSizeKm = geoPixelSizeKm(disk);
    ASSERT_NEAR(in.pixelSizeKm, 8.0, 1e-6);
    in.cloudTopsKm = makeImage(W, H, topKm);
    FitOptions fo;
    fo.maxMetaballs = 300;
    fo.backgroundValue = 0.0f;
    fo.threshold = 0.02f;
    fo.detail = DetailMode::none;
    const FitResult fit = fitMetaballs(in, fo);
    ASSERT_EQ(fit.model.projection, disk);
    ASSERT_GT(fit.model.metaballs.size(), 3u);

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
        EXPECT_LT(errCorrected, in.pixelSizeKm) << "cloud at " << c.latDeg << "," << c.lonDeg;
        // Without the correction the cloud sits ~ h tan(zenith) further from the sub-satellite point.
        EXPECT_GT(errNaive, in.pixelSizeKm) << "cloud at " << c.latDeg << "," << c.lonDeg;
        std::printf("cloud %g,%g: %.2f km off corrected, %.2f km uncorrected\n", c.latDeg, c.lonDeg, errCorrected,
                    errNaive);
    }
}

}  // namespace
}  // namespace nephele
