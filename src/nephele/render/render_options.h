// render_options.h: what `nephele render` is asked for (view, camera, sun, the cloud's optics,
// exposure) and what it gives back; below render.h and globe.h, which both take them. The
// constants of the shading model are public here so that references can match it.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/core/volume.h"
#include "nephele/render/camera.h"
#include "nephele/util/vec3.h"

#include <chrono>
#include <cstdint>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace nephele {

// Constants of the shading model (docs/rendering.md), public so that references can match it.
inline constexpr float kSunIrradiance =
    std::numbers::pi_v<float>;  // a white Lambertian under an overhead sun has radiance 1
// Multiple-scattering octaves (Wrenninge, Kulla and Lundqvist 2013): octave i scatters with
// weight a^i, sees the sun through b^i of the optical depth, with phase asymmetry c^i g.
inline constexpr float kOctaveA = 0.75f, kOctaveB = 0.5f, kOctaveC = 0.5f;
inline constexpr Vec3 kSkyColour{0.55f, 0.70f, 1.0f};

// How light scattered more than once is approximated (docs/light-check.md): by independent
// columns in the delta-Eddington approximation (ColumnScattering, shading.h; checked against
// Cycles' path tracing; on the globe the columns are radial), or by the octaves of Wrenninge et al.
// faces: the columns with each point's slab facing the side the sunlight comes in by (SunFrame::face,
// shading.h), brighter on sunlit sides under a low sun; not drawn by the browser viewer.
enum class MultipleScattering { column, faces, octaves };
// Its name as --multiple-scattering takes it.
const char* multipleScatteringName(MultipleScattering m);

// satellite, oblique and lookAt see a flat field; globe the whole Earth (globe.h).
enum class View { satellite, oblique, lookAt, globe };

// The globe view: where the camera is and where the sun is overhead.
struct GlobeOptions {
    double eyeLatDeg = 15, eyeLonDeg = -60;  // the point under the camera
    double altitudeKm = 35786;               // geostationary, where the images were taken
    double sunLatDeg = 5, sunLonDeg = -40;   // the sub-solar point
    bool atmosphere = true;                  // Rayleigh and Mie scattering (atmosphere.h)
};

// Overrides of the model's noise erosion (DetailNoise, core/noise.h): --detail-noise AMOUNT,
// --detail-noise-scale KM, --detail-noise-seed N; unset keeps the model's.
struct NoiseOverride {
    std::optional<float> amount, scaleKm;
    std::optional<uint32_t> seed;
};
// The model's noise settings with the overrides applied.
DetailNoise resolveNoise(const DetailNoise& model, const NoiseOverride& override);

struct RenderOptions {
    View view = View::oblique;
    int width = 1280, height = 720;  // satellite view: 0 x 0 means the model's size
    Vec3 eye, target;                // lookAt, km
    float fovDeg = 40;               // vertical field of view (perspective)
    float obliqueElevationDeg = 30, obliqueAzimuthDeg = 180;
    float sunAzimuthDeg = 135, sunElevationDeg = 35;
    // c of Eq. 5, per km per unit density; default: the densest column has optical depth 8.
    std::optional<float> extinction;
    float albedo = 1.0f;  // single-scattering albedo of cloud droplets
    float g = 0.8f;       // Henyey-Greenstein asymmetry of the phase function
    int octaves = 6;      // 1: single scattering only (Eq. 4); more: multiple scattering
    MultipleScattering multipleScattering = MultipleScattering::faces;  // octaves: with `octaves` octaves
    float ambient = 0.15f;    // sky light, as a fraction of the sun's irradiance
    float exposureEv = 0.0f;  // PNG only
    VolumeOptions volume;
    float stepVoxels = 1.0f;  // longest view-ray step, in voxels along the ray's dominant axis (--step; flat views)
    NoiseOverride noise;      // noise erosion below the pixel (flat views)
    std::optional<Camera> camera;  // overrides view (animations keep one camera for all frames)
    // Heights and vertical semi-axes times this (1 = true scale). Weather clouds are a thin
    // layer over thousands of km: exaggerating it shows their relief from an oblique camera.
    float verticalExaggeration = 1.0f;
    GlobeOptions globe;
    // Sunlight through the atmosphere: reddened when the sun is low (1 = on; atmosphere.h),
    // relative to an overhead sun so that midday colours stay white.
    bool sunlightThroughAir = true;
};

struct RenderStats {
    float extinction = 0;
    int64_t nodes = 0;
    Vec3 voxel;
    double seconds = 0;
    // Wall seconds of each stage in order (the lattice, the extinction, the sun's optical depth,
    // ..., the rays): what `--verbose` prints and animation.json records.
    std::vector<std::pair<std::string, double>> stages;
    // Adds the seconds since `since` as a stage and returns now.
    std::chrono::steady_clock::time_point stage(const char* name, std::chrono::steady_clock::time_point since);
};

// What a render builds from the model alone (the density lattice and its macro grid, the
// globe's volume), kept for the next render of the same model: the views of one model, or the
// frames of a globe animation whose sun moves over one model. A render looks it up by a
// fingerprint of the model's contents and the lattice options, so a changed model is rebuilt,
// never served stale. One render at a time; it holds the lattices' memory until destroyed.
struct RenderCache {
    uint64_t key = 0;            // the fingerprint of what is held (it includes the view kind)
    std::shared_ptr<void> held;  // render.cpp's flat lattices or globe.cpp's volume
    const void* type = nullptr;  // which of them (a tag per held type)
    int hits = 0, misses = 0;    // renders that found it, renders that built it
};
// What cache holds for key, else build()'s result, then held in its place (the old one freed
// first). Without a cache, build() alone.
template <class T, class Build>
std::shared_ptr<T> cachedOrBuilt(RenderCache* cache, uint64_t key, Build&& build) {
    static const char tag = 0;
    if (cache && cache->held && cache->key == key && cache->type == &tag) {
        ++cache->hits;
        return std::static_pointer_cast<T>(cache->held);
    }
    if (cache) {
        cache->held.reset();
        ++cache->misses;
    }
    auto made = std::make_shared<T>(build());
    if (cache) {
        cache->key = key;
        cache->held = made;
        cache->type = &tag;
    }
    return made;
}
// The fingerprint the cache uses: FNV-1a over everything of model and options the lattices
// depend on (size, pixel size, vertical scale, projection, metaballs, detail field, the lattice
// options, the vertical exaggeration and the view kind).
uint64_t latticeFingerprint(const CloudModel& model, const RenderOptions& options);

struct RenderResult {
    RgbImage radiance;  // linear; a white Lambertian ground under an overhead sun is 1
    Camera camera;
    RenderStats stats;
};

// A render as `nephele render` and the Python module ask for it, partly in words: the view
// ("satellite", "oblique" or "globe"), --eye and --target "X,Y,Z" in km, --size "WxH",
// --phase "hg:G", --eye-latlon and --sun-latlon "LAT,LON"; the rest in options.
struct RenderRequest {
    std::string view = "oblique", eye, target, size, phase = "hg:0.8", multipleScattering = "faces";
    std::string eyeLatLon, sunLatLon;
    std::optional<float> voxelKm, fov;
    bool noAtmosphere = false;
    RenderOptions options;
};
// The checks that need no model, for a caller to run right after parsing (the CLI): each value
// in its range and each word known; throws UsageError naming the flag ("--albedo must be in
// [0, 1], got 2"). toRenderOptions runs them too.
void checkRenderRequest(const RenderRequest& request);
// The checked options (throws UsageError naming the flag for a value out of its range, a bad
// word, or flags that do not go together); the look-at target defaults to the model's centre.
RenderOptions toRenderOptions(const RenderRequest& request, const CloudModel& model);

}  // namespace nephele
