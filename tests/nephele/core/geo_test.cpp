#include "nephele/core/geo.h"

#include "nephele/util/error.h"

#include <cmath>

#include <gtest/gtest.h>

namespace nephele {
namespace {

void expectNear(Vec3 a, Vec3 b, float tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

TEST(Geo, KnownPointsOnTheSphere) {
    const float R = float(kEarthRadiusKm);
    expectNear(ecefFromLatLon({0, 0}, R), {R, 0, 0}, 1e-3f);
    expectNear(ecefFromLatLon({0, 90}, R), {0, R, 0}, 1e-2f);
    expectNear(ecefFromLatLon({90, 123}, R), {0, 0, R}, 1e-2f);
    expectNear(ecefFromLatLon({0, 180}, R), {-R, 0, 0}, 1e-2f);
    // 45 N 45 W: z = R / sqrt 2, x = R / 2, y = -R / 2.
    expectNear(ecefFromLatLon({45, -45}, R), {R / 2, -R / 2, R / std::sqrt(2.0f)}, 1e-2f);
    for (double lat : {-80.0, -12.5, 0.0, 33.3, 89.0})
        for (double lon : {-179.0, -60.0, 0.0, 45.0, 170.0}) {
            LatLon back = latLonFromEcef(ecefFromLatLon({lat, lon}, R + 10));
            EXPECT_NEAR(back.latDeg, lat, 1e-3);
            EXPECT_NEAR(back.lonDeg, lon, 1e-3);
        }
}

TEST(Geo, MapPixelsAndTheirLatitudesAndLongitudes) {
    MapProjection p{MapProjection::Kind::equirectangular, -180};
    LatLon c = latLonFromMap(p, 2048, 1024, 1024, 512);
    EXPECT_DOUBLE_EQ(c.latDeg, 0);
    EXPECT_DOUBLE_EQ(c.lonDeg, 0);
    LatLon corner = latLonFromMap(p, 2048, 1024, 0, 0);
    EXPECT_DOUBLE_EQ(corner.latDeg, 90);
    EXPECT_DOUBLE_EQ(corner.lonDeg, -180);
    double x = 0, y = 0;
    mapFromLatLon(p, 2048, 1024, {-45, 90}, x, y);
    EXPECT_DOUBLE_EQ(x, 1536);
    EXPECT_DOUBLE_EQ(y, 768);
    mapFromLatLon(p, 2048, 1024, {0, 180}, x, y);  // the right edge is the left edge
    EXPECT_DOUBLE_EQ(x, 0);
    // A map centred on 180 (left edge at 0 E).
    MapProjection pacific{MapProjection::Kind::equirectangular, 0};
    EXPECT_DOUBLE_EQ(latLonFromMap(pacific, 2048, 1024, 1024, 0).lonDeg, 180);
}

TEST(Geo, TheMapsLeftAndRightEdgesMeet) {
    MapProjection p{MapProjection::Kind::equirectangular, -180};
    for (double y : {10.0, 300.0, 512.0, 1000.0}) {
        Vec3 left = ecefFromLatLon(latLonFromMap(p, 2048, 1024, 0, y), kEarthRadiusKm);
        Vec3 right = ecefFromLatLon(latLonFromMap(p, 2048, 1024, 2048, y), kEarthRadiusKm);
        expectNear(left, right, 1e-2f);
    }
}

TEST(Geo, FootprintsNarrowTowardThePoles) {
    double ew0 = 0, ns0 = 0, ew80 = 0, ns80 = 0;
    footprintExtentKm(2048, 1024, 512, 10, ew0, ns0);                        // equator
    footprintExtentKm(2048, 1024, 512 - 80.0 / 180 * 1024, 10, ew80, ns80);  // 80 N
    EXPECT_NEAR(ns0, 20 * 2 * 3.14159265 * 6371 / 2048, 1e-6);
    EXPECT_NEAR(ew0, ns0, 1e-9);
    EXPECT_NEAR(ew80, ew0 * std::cos(80 * 3.14159265358979 / 180), 1e-6);  // 5.8x narrower in km
    EXPECT_LT(ew80, 0.18 * ew0);
    EXPECT_DOUBLE_EQ(ns80, ns0);  // never wider than at the equator
}

TEST(Geo, ParsesLatLon) {
    LatLon p = parseLatLon("12.5,-60", "--sun-latlon");
    EXPECT_DOUBLE_EQ(p.latDeg, 12.5);
    EXPECT_DOUBLE_EQ(p.lonDeg, -60);
    EXPECT_THROW(parseLatLon("95,0", "--sun-latlon"), Error);
    EXPECT_THROW(parseLatLon("12", "--sun-latlon"), Error);
    EXPECT_THROW(parseLatLon("1,2,3", "--sun-latlon"), Error);
}

}  // namespace
}  // namespace nephele
