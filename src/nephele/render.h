// render.h: images of a cloud model from any viewpoint with the sun anywhere (Eq. 3-5 of
// [Dobashi 1999]): single scattering of sunlight attenuated toward the sun and the eye, sky
// light, and a ground lit by the sun and shadowed by the clouds. See docs/rendering.md.
#pragma once

#include "nephele/bilinear.h"
#include "nephele/camera.h"
#include "nephele/image.h"
#include "nephele/model.h"
#include "nephele/volume.h"

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace nephele {

// A linear RGB image, 3 floats a pixel, row-major.
struct RgbImage {
    int width = 0, height = 0;
    std::vector<float> rgb;
};

// The image's colour between the four pixels of t (bilinear.h).
Vec3 sampleRgb(const RgbImage& image, const BilinearTaps& t);

// The ground's reflectance (linear RGB in [0, 1]) stretched over the model's image extent.
// PNG/JPEG values are sRGB-encoded and decoded here; a grey image gives grey ground.
RgbImage loadGround(const std::string& path, const LoadOptions& options = {});
// The model's own background (Ib of Eq. 6) as grey ground, read as sRGB-encoded reflectance.
RgbImage groundFromBackground(const Image& background);

// Constants of the shading model (docs/rendering.md), public so that references can match it.
inline constexpr float kSunIrradiance = 3.14159265358979f;  // a white Lambertian under an overhead sun has radiance 1
// Multiple-scattering octaves (Wrenninge, Kulla and Lundqvist 2013): octave i scatters with
// weight a^i, sees the sun through b^i of the optical depth, with phase asymmetry c^i g.
inline constexpr float kOctaveA = 0.75f, kOctaveB = 0.5f, kOctaveC = 0.5f;
inline constexpr Vec3 kSkyColour{0.55f, 0.70f, 1.0f};

// satellite, oblique and lookAt see a flat field; globe the whole Earth (globe.h).
enum class View { satellite, oblique, lookAt, globe };

// The globe view: where the camera is and where the sun is overhead.
struct GlobeOptions {
    double eyeLatDeg = 15, eyeLonDeg = -60;  // the point under the camera
    double altitudeKm = 35786;               // geostationary, where the images were taken
    double sunLatDeg = 5, sunLonDeg = -40;   // the sub-solar point
    bool atmosphere = true;                  // Rayleigh and Mie scattering (atmosphere.h)
};

struct RenderOptions {
    View view = View::oblique;
    int width = 1280, height = 720;  // satellite view: 0 x 0 means the model's size
    Vec3 eye, target;                // lookAt, km
    float fovDeg = 40;               // vertical field of view (perspective)
    float obliqueElevationDeg = 30, obliqueAzimuthDeg = 180;
    float sunAzimuthDeg = 135, sunElevationDeg = 35;
    // c of Eq. 5, per km per unit density; default: the densest column has optical depth 8.
    std::optional<float> extinction;
    float albedo = 1.0f;        // single-scattering albedo of cloud droplets
    float g = 0.8f;             // Henyey-Greenstein asymmetry of the phase function
    int octaves = 6;            // 1: single scattering only (Eq. 4); more: multiple-scattering octaves
    float ambient = 0.15f;      // sky light, as a fraction of the sun's irradiance
    float exposureEv = 0.0f;    // PNG only
    VolumeOptions volume;
    float stepVoxels = 0.5f;    // view-ray step, in voxels along the ray's dominant axis
    std::optional<Camera> camera;  // overrides view (animations keep one camera for all frames)
    // Heights and vertical semi-axes times this (1 = true scale). Weather clouds are a thin
    // layer over thousands of km: exaggerating it shows their relief from an oblique camera.
    float verticalExaggeration = 1.0f;
    GlobeOptions globe;
    // Sunlight through the atmosphere: reddened when the sun is low (1 = on; atmosphere.h),
    // relative to an overhead sun so that midday colours stay white.
    bool sunlightThroughAir = true;
};

// The sunlight colour of the flat views for options' sun elevation: transmittance through the
// atmosphere to 1 km height relative to the overhead sun's; white when sunlightThroughAir is off.
Vec3 sunlightColour(const RenderOptions& options);
// The sky light's share at options' sun elevation: 1 from 20 degrees up, falling linearly to 0
// at 6 degrees below the horizon (civil twilight); 1 when sunlightThroughAir is off.
float skylightScale(const RenderOptions& options);

// model with heights and vertical semi-axes times factor (> 0; Error otherwise): model itself
// when factor is 1, else scaled, which it fills.
const CloudModel& verticallyExaggerated(const CloudModel& model, float factor, CloudModel& scaled);

// Refuses (Error) a render of camera's size whose pixels would exceed the memory budget.
void requireImageMemory(const Camera& camera);

// The camera of options for model (its view, size, and the clouds' top for the oblique framing).
Camera renderCamera(const CloudModel& model, const RenderOptions& options);
// Height of the highest metaball top, km.
float cloudTopKm(const CloudModel& model);
// The default extinction c: the densest column has optical depth 8.
float defaultExtinction(const CloudModel& model);

struct RenderStats {
    float extinction = 0;
    int64_t nodes = 0;
    Vec3 voxel;
    double seconds = 0;
};

struct RenderResult {
    RgbImage radiance;  // linear; a white Lambertian ground under an overhead sun is 1
    Camera camera;
    RenderStats stats;
};

// Renders model over ground (its size sets only the texture resolution).
RenderResult renderModel(const CloudModel& model, const RgbImage& ground, const RenderOptions& options);

// The radiance shadeRay gives each pixel's ray, rows in parallel. Ctrl-C ends it early with
// Interrupted (interrupt.h).
RgbImage traceImage(const Camera& camera, const std::function<Vec3(const Ray&)>& shadeRay);

// Henyey-Greenstein phase function (per steradian) for the cosine between the light's
// propagation direction and the scattered direction.
float phaseHG(float cosTheta, float g);

// Exposure 2^ev, the ACES filmic curve (Narkowicz 2015) and the sRGB encoding, to 8 bits.
std::vector<uint8_t> toneMap(const RgbImage& radiance, float exposureEv);

// Writes the render: .png tone-mapped, .exr linear (half-float RGBA). Atomic; Error on failure.
void writeRender(const std::string& path, const RgbImage& radiance, float exposureEv);

}  // namespace nephele
