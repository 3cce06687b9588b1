// camera.h: the views of `nephele render`: the satellite's (orthographic, straight down, the
// source image's frame), an oblique perspective over the whole cloud field, or any look-at.
#pragma once

#include "nephele/core/geo.h"
#include "nephele/util/vec3.h"

namespace nephele {

struct Ray {
    Vec3 origin;
    Vec3 dir;  // unit
};

enum class Projection { orthographic, perspective };

struct Camera {
    Projection projection = Projection::perspective;
    int width = 0, height = 0;
    Vec3 eye, forward, right, up;         // orthonormal; up is the screen's up
    float tanHalfFovY = 0.36f;            // perspective
    float halfWidth = 1, halfHeight = 1;  // orthographic extent, km
};

// The ray through image point (px, py), pixel units from the top-left corner.
Ray generateRay(const Camera& camera, float px, float py);

// The ground a flat model covers, km: [0, widthKm] x [0, heightKm] (x east, y south).
struct FieldExtent {
    float widthKm = 0, heightKm = 0;
};

// Straight down over the model's image extent, so pixel (i, j) of a width x height render sees
// the same ground as source pixel (i, j) scaled by the size ratio.
Camera makeSatelliteCamera(FieldExtent field, int width, int height, float topKm);

// Perspective from eye toward target, vertical field of view fovYDeg, z up.
Camera makeLookAtCamera(Vec3 eye, Vec3 target, float fovYDeg, int width, int height);

// Perspective looking at the centre of the field [0, W] x [0, H] x [0, topKm] from
// elevationDeg above the horizon, from the compass direction azimuthDeg (180 = from the south),
// as close as keeps the whole extent in frame.
Camera makeObliqueCamera(FieldExtent field, float topKm, float elevationDeg, float azimuthDeg, float fovYDeg, int width,
                         int height);

// The camera above eye at altitudeKm, looking at the Earth's centre, north up; fovDeg 0
// frames the whole disk and the atmosphere's limb (the globe view).
Camera makeGlobeCamera(LatLon eye, double altitudeKm, float fovDeg, int width, int height);

// Unit vector toward the sun: azimuth clockwise from north (north = -y, east = +x), elevation
// above the horizon, both in degrees.
Vec3 sunDirection(float azimuthDeg, float elevationDeg);

}  // namespace nephele
