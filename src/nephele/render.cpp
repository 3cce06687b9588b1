#include "nephele/render.h"

#include "nephele/atmosphere.h"
#include "nephele/error.h"
#include "nephele/globe.h"
#include "nephele/file_io.h"
#include "nephele/interrupt.h"
#include "nephele/limits.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <ImfRgbaFile.h>
#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

namespace nephele {

namespace {

constexpr float kPi = 3.14159265358979f;
static_assert(kOctaveB == 0.5f, "shade() takes exp(-b^i tau) by repeated square roots");

float srgbToLinear(float v) {
    return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}
float linearToSrgb(float v) {
    return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

}  // namespace

Vec3 sampleRgb(const RgbImage& image, const BilinearTaps& t) {
    auto px = [&](int a, int b, int c) { return image.rgb[(size_t(b) * size_t(image.width) + size_t(a)) * 3 + size_t(c)]; };
    float out[3];
    for (int c = 0; c < 3; ++c) out[c] = bilinear(t, px(t.x0, t.y0, c), px(t.x1, t.y0, c), px(t.x0, t.y1, c), px(t.x1, t.y1, c));
    return {out[0], out[1], out[2]};
}

namespace {

struct GroundSampler {
    const RgbImage& image;
    float widthKm, heightKm;
    Vec3 mean;

    Vec3 at(float x, float y) const {
        if (image.width == 0 || x < 0 || y < 0 || x >= widthKm || y >= heightKm) return mean;
        return sampleRgb(image, bilinearTaps(image.width, image.height, x / widthKm * float(image.width) - 0.5f,
                                             y / heightKm * float(image.height) - 0.5f, false));
    }
};

struct Scene {
    const Lattice& rho;
    const SunDepth* tau;  // null: the sun is below the horizon
    const MacroGrid& macro;
    const GroundSampler& ground;
    Vec3 sun;
    float extinction, albedo, g, ambient, stepVoxels;
    int octaves;
    Vec3 sunColour;  // sunlight through the air (sunlightColour)
};

// Parametric interval of the ray inside the box [lo, hi]; false if it misses.
bool clipToBox(const Ray& r, Vec3 lo, Vec3 hi, float& t0, float& t1) {
    t0 = 0;
    t1 = INFINITY;
    for (int a = 0; a < 3; ++a) {
        float o = r.origin[a], d = r.dir[a];
        if (std::abs(d) < 1e-12f) {
            if (o < lo[a] || o > hi[a]) return false;
            continue;
        }
        float ta = (lo[a] - o) / d, tb = (hi[a] - o) / d;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return t0 < t1;
}

Vec3 shade(const Scene& s, const Ray& ray) {
    Vec3 L{0, 0, 0};
    float T = 1.0f;
    const Lattice& rho = s.rho;
    // Where the ray meets the ground (z = 0).
    float tGround = ray.dir.z < 0 && ray.origin.z >= 0 ? -ray.origin.z / ray.dir.z : INFINITY;

    // Eq. 4 along the ray through the cloud volume, with the phase weights of the octaves
    // (constant along a ray for a directional sun).
    float t0, t1;
    if (clipToBox(ray, rho.origin, rho.upper(), t0, t1)) {
        t1 = std::min(t1, tGround);
        const float cosTheta = dot(s.sun, ray.dir);
        std::array<float, 16> weight{};
        float a = 1, gi = s.g;
        for (int i = 0; i < s.octaves; ++i, a *= kOctaveA, gi *= kOctaveC) weight[size_t(i)] = a * phaseHG(cosTheta, gi);
        const float skyIn = s.ambient * kSunIrradiance / kPi;  // isotropic sky radiance
        const float dt = s.stepVoxels / std::max({std::abs(ray.dir.x) / rho.voxel.x, std::abs(ray.dir.y) / rho.voxel.y,
                                                  std::abs(ray.dir.z) / rho.voxel.z});
        const float cellX = rho.voxel.x * MacroGrid::kBlock, cellY = rho.voxel.y * MacroGrid::kBlock,
                    cellZ = rho.voxel.z * MacroGrid::kBlock;
        // The camera can be thousands of km away: keep the ray parameter in double so that
        // small steps still advance it.
        double t = t0;
        while (t < t1 && T > 1e-4f) {
            Vec3 p = ray.origin + ray.dir * float(t);
            // Skip blocks of the macro grid that hold no density.
            float fi = (p.x - rho.origin.x) / cellX, fj = (p.y - rho.origin.y) / cellY, fk = (p.z - rho.origin.z) / cellZ;
            // On the box's faces (where rays enter) the index can round to the far side:
            // clamp it; only a point clearly outside ends the march.
            constexpr float kSlack = 1e-3f;
            if (!(fi > -kSlack && fj > -kSlack && fk > -kSlack) || fi > float(s.macro.bx) + kSlack ||
                fj > float(s.macro.by) + kSlack || fk > float(s.macro.bz) + kSlack)
                break;
            int bi = std::clamp(int(fi), 0, s.macro.bx - 1), bj = std::clamp(int(fj), 0, s.macro.by - 1),
                bk = std::clamp(int(fk), 0, s.macro.bz - 1);
            if (s.macro.at(bi, bj, bk) <= 0) {
                float exit = INFINITY;
                const float lo[3] = {rho.origin.x + cellX * float(bi), rho.origin.y + cellY * float(bj), rho.origin.z + cellZ * float(bk)};
                const float size[3] = {cellX, cellY, cellZ};
                for (int ax = 0; ax < 3; ++ax) {
                    float d = ray.dir[ax];
                    if (d > 1e-12f) exit = std::min(exit, (lo[ax] + size[ax] - p[ax]) / d);
                    else if (d < -1e-12f) exit = std::min(exit, (lo[ax] - p[ax]) / d);
                }
                t += double(std::max(exit, 0.0f)) + 1e-3 * dt;  // exit >= 0: p lies in this block
                continue;
            }
            float h = float(std::min(double(dt), t1 - t));
            Vec3 mid = ray.origin + ray.dir * float(t + 0.5 * h);
            t += h;
            float density = rho.sample(mid);
            if (density <= 0) continue;
            float sigma = s.extinction * density;
            // In-scattered light J: sunlight through the optical depth toward the sun (Eq. 5),
            // one term per octave, plus sky light.
            float J = 0;
            if (s.tau) {
                float tauSun = s.tau->at(mid);
                float trans = std::exp(-tauSun);  // exp(-b^i tau) by repeated square roots (b = 1/2)
                for (int i = 0; i < s.octaves; ++i) {
                    J += weight[size_t(i)] * trans;
                    trans = std::sqrt(trans);
                }
                J *= kSunIrradiance;
            }
            float dT = std::exp(-sigma * h);
            float scattered = T * (1.0f - dT) * s.albedo;
            L = L + s.sunColour * (J * scattered) + kSkyColour * (skyIn * scattered);
            T *= dT;
        }
    }

    // The ground, lit by the sun through the clouds (their shadows) and by the sky (Eq. 3's Ib).
    if (std::isfinite(tGround)) {
        Vec3 p = ray.origin + ray.dir * tGround;
        Vec3 refl = s.ground.at(p.x, p.y);
        float direct = 0;
        if (s.tau && s.sun.z > 0) direct = kSunIrradiance * s.sun.z * std::exp(-s.tau->atGround(p.x, p.y));
        Vec3 E = s.sunColour * direct + kSkyColour * (s.ambient * kSunIrradiance);
        L = L + Vec3{refl.x * E.x, refl.y * E.y, refl.z * E.z} * (T / kPi);
    } else {
        // Sky above the horizon: brighter toward the horizon.
        float up = std::max(0.0f, ray.dir.z);
        L = L + kSkyColour * (T * s.ambient * (1.5f - up));
    }
    return L;
}

}  // namespace

float phaseHG(float cosTheta, float g) {
    float denom = 1.0f + g * g - 2.0f * g * cosTheta;
    return (1.0f - g * g) / (4.0f * kPi * denom * std::sqrt(denom));
}

RgbImage groundFromBackground(const Image& background) {
    RgbImage out{background.width, background.height, std::vector<float>(background.size() * 3)};
    for (size_t i = 0; i < background.size(); ++i) {
        float v = srgbToLinear(std::clamp(background.pixels[i], 0.0f, 1.0f));
        out.rgb[3 * i] = out.rgb[3 * i + 1] = out.rgb[3 * i + 2] = v;
    }
    return out;
}

RgbImage loadGround(const std::string& path, const LoadOptions& options) {
    RgbImage out;
    std::array<Image, 3> channels = loadImageChannels(path, options);
    out.width = channels[0].width;
    out.height = channels[0].height;
    out.rgb.resize(channels[0].size() * 3);
    for (size_t i = 0; i < channels[0].size(); ++i)
        for (int c = 0; c < 3; ++c) out.rgb[3 * i + size_t(c)] = srgbToLinear(std::clamp(channels[size_t(c)].pixels[i], 0.0f, 1.0f));
    return out;
}

float cloudTopKm(const CloudModel& model) {
    float top = 0;
    for (const Metaball& m : model.metaballs) top = std::max(top, m.center[2] + model.verticalScale * m.radius);
    return float(top * model.pixelSizeKm);
}

float defaultExtinction(const CloudModel& model) {
    double column = maxColumnIntegral(model);
    return column > 0 ? float(8.0 / column) : 1.0f;
}

Camera renderCamera(const CloudModel& model, const RenderOptions& o) {
    const float topKm = std::max(cloudTopKm(model), 0.1f);
    switch (o.view) {
        case View::satellite:
            return makeSatelliteCamera(model, o.width > 0 ? o.width : model.width, o.height > 0 ? o.height : model.height, topKm);
        case View::oblique:
            return makeObliqueCamera(model, topKm, o.obliqueElevationDeg, o.obliqueAzimuthDeg, o.fovDeg, o.width, o.height);
        case View::globe:
            return makeGlobeCamera({o.globe.eyeLatDeg, o.globe.eyeLonDeg}, o.globe.altitudeKm, o.fovDeg,
                                   o.width > 0 ? o.width : 1024, o.height > 0 ? o.height : 1024);
        case View::lookAt: break;
    }
    return makeLookAtCamera(o.eye, o.target, o.fovDeg, o.width, o.height);
}

const CloudModel& verticallyExaggerated(const CloudModel& model, float factor, CloudModel& scaled) {
    if (!(factor > 0)) throw Error(fmt::format("vertical exaggeration must be > 0, got {}", factor));
    if (factor == 1.0f) return model;
    scaled = model;
    scaled.verticalScale *= factor;
    for (Metaball& m : scaled.metaballs) m.center[2] *= factor;
    return scaled;
}

void requireImageMemory(const Camera& camera) {
    // Linear radiance, then 8-bit or half-float pixels for the file.
    requireMemory(fmt::format("a {} x {} image", camera.width, camera.height), uint64_t(camera.width) * uint64_t(camera.height) * 20);
}

Vec3 sunlightColour(const RenderOptions& o) {
    if (!o.sunlightThroughAir) return {1, 1, 1};
    const TransmittanceTable& air = earthTransmittance();
    const Vec3 overhead = air.at(1.0f, 1.0f), here = air.at(1.0f, std::sin(o.sunElevationDeg * kPi / 180.0f));
    return {here.x / overhead.x, here.y / overhead.y, here.z / overhead.z};
}

float skylightScale(const RenderOptions& o) {
    return o.sunlightThroughAir ? std::clamp((o.sunElevationDeg + 6.0f) / 26.0f, 0.0f, 1.0f) : 1.0f;
}

RenderResult renderModel(const CloudModel& source, const RgbImage& groundImage, const RenderOptions& o) {
    if (o.view == View::globe) return renderGlobe(source, groundImage, o);
    if (source.projection.wraps() && o.view != View::satellite && !o.camera)
        throw Error("a whole-Earth (equirectangular) model is seen with --view globe or --view satellite");
    const auto start = std::chrono::steady_clock::now();
    CloudModel exaggerated;
    const CloudModel& model = verticallyExaggerated(source, o.verticalExaggeration, exaggerated);
    Camera cam = o.camera ? *o.camera : renderCamera(model, o);
    requireImageMemory(cam);
    if (o.octaves < 1 || o.octaves > 16) throw Error(fmt::format("octaves must be 1 to 16, got {}", o.octaves));
    RenderResult result;
    Lattice rho = buildDensityLattice(model, o.volume);
    result.stats.nodes = int64_t(rho.values.size());
    result.stats.voxel = rho.voxel;

    // Extinction c (Eq. 5): given, or such that the densest column has optical depth 8.
    const float c = o.extinction ? *o.extinction : defaultExtinction(model);
    result.stats.extinction = c;

    Vec3 sun = sunDirection(o.sunAzimuthDeg, o.sunElevationDeg);
    std::optional<SunDepth> tau;
    if (sun.z > 1e-3f) tau = buildSunDepth(rho, sun, c);
    MacroGrid macro = buildMacroGrid(rho);

    result.camera = cam;

    GroundSampler ground{groundImage, float(model.width * model.pixelSizeKm), float(model.height * model.pixelSizeKm), {}};
    double sum[3] = {0, 0, 0};
    for (size_t i = 0; i < groundImage.rgb.size(); ++i) sum[i % 3] += groundImage.rgb[i];
    size_t texels = std::max<size_t>(1, groundImage.rgb.size() / 3);
    ground.mean = {float(sum[0] / texels), float(sum[1] / texels), float(sum[2] / texels)};

    Scene scene{rho, tau ? &*tau : nullptr, macro, ground, sun, c, o.albedo, o.g, o.ambient * skylightScale(o), o.stepVoxels, o.octaves,
                sunlightColour(o)};
    result.radiance = traceImage(cam, [&](const Ray& ray) { return shade(scene, ray); });
    result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

RgbImage traceImage(const Camera& cam, const std::function<Vec3(const Ray&)>& shadeRay) {
    RgbImage img{cam.width, cam.height, std::vector<float>(size_t(cam.width) * size_t(cam.height) * 3, 0.0f)};
    tbb::parallel_for(0, cam.height, [&](int y) {
        if (interrupted()) return;  // finish quickly; throw below
        for (int x = 0; x < cam.width; ++x) {
            const Vec3 L = shadeRay(generateRay(cam, float(x) + 0.5f, float(y) + 0.5f));
            float* p = &img.rgb[(size_t(y) * size_t(cam.width) + size_t(x)) * 3];
            p[0] = L.x;
            p[1] = L.y;
            p[2] = L.z;
        }
    });
    checkInterrupt();
    return img;
}

std::vector<uint8_t> toneMap(const RgbImage& radiance, float exposureEv) {
    const float scale = std::exp2(exposureEv);
    std::vector<uint8_t> out(radiance.rgb.size());
    for (size_t i = 0; i < out.size(); ++i) {
        float x = std::max(0.0f, radiance.rgb[i] * scale);
        float mapped = std::clamp((x * (2.51f * x + 0.03f)) / (x * (2.43f * x + 0.59f) + 0.14f), 0.0f, 1.0f);
        out[i] = uint8_t(std::lround(linearToSrgb(mapped) * 255.0f));
    }
    return out;
}

void writeRender(const std::string& path, const RgbImage& radiance, float exposureEv) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
    if (ext == ".png") {
        writePngRgb(path, radiance.width, radiance.height, toneMap(radiance, exposureEv));
        return;
    }
    if (ext != ".exr") throw fileError(path, "unknown image type; use .png (tone-mapped) or .exr (linear)");
    std::vector<Imf::Rgba> pixels(size_t(radiance.width) * size_t(radiance.height));
    for (size_t i = 0; i < pixels.size(); ++i)
        pixels[i] = Imf::Rgba(radiance.rgb[3 * i], radiance.rgb[3 * i + 1], radiance.rgb[3 * i + 2], 1.0f);
    writeFileAtomicWith(path, ".exr", [&](const std::string& tmp) {
        try {
            Imf::RgbaOutputFile file(tmp.c_str(), radiance.width, radiance.height, Imf::WRITE_RGBA);
            file.setFrameBuffer(pixels.data(), 1, size_t(radiance.width));
            file.writePixels(radiance.height);
        } catch (const std::exception& e) {
            throw fileError(path, std::string("cannot write EXR: ") + e.what());
        }
    });
}

}  // namespace nephele
