// model.h: the cloud model and its JSON file (the contract in DESIGN.md, "The model file").
#pragma once

#include "nephele/core/geo.h"
#include "nephele/core/metaball.h"

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace nephele {

// How the fitted image is synthesized (Eq. 6): I = kappa1 * Ib + gain * sum_k q_k F(b_k, R_k).
struct Synthesis {
    float kappa1 = 1.0f;  // attenuation of the background, kappa_1
    float gain = 1.0f;    // I_sun * beta(phi) * kappa_2
    // The background Ib: a constant value, or a grey image (path relative to the model file).
    std::optional<float> backgroundValue;
    std::string backgroundImage;
};

// Where the model came from; informative, not needed to rebuild Eq. 6.
struct ModelSource {
    std::string image;    // the fitted file as given to nephele
    std::string method;   // "paper", "grid", "refined" or "mp"
    float threshold = 0;  // cloud/background split used
};

// Beyond the paper (model version 2, docs/model-format.md): what the metaball budget cannot
// hold, one factor a pixel. factor[j * width + i] = D(i, j) >= 0 multiplies the metaball density
// of Eq. 1 along the whole vertical column over pixel (i, j), so Eq. 6 of the whole model is
// kappa1 Ib + D gain sum_k q_k F(b_k, R_k): non-negative, and the 3D shape stays the metaballs'.
// The file stores D as uint16 codes of kDetailStep, so D is in [0, kDetailMaxFactor].
struct DetailField {
    std::vector<float> factor;  // width * height of the model; empty: no detail (D = 1)
    bool empty() const { return factor.empty(); }
};
// A step of 2^-13 holds D = 1 (no modulation) exactly, and every code is an exact float.
inline constexpr float kDetailStep = 1.0f / 8192.0f;
inline constexpr float kDetailMaxFactor = 65535.0f * kDetailStep;  // 7.99988
// d clamped to [0, kDetailMaxFactor] and rounded to the file's steps (NaN gives 1).
float quantiseDetail(float d);

// Noise erosion below the pixel (model version 2; core/noise.h): the render's detail for close
// views. amount 0 is off (the pure metaballs and D).
struct DetailNoise {
    float amount = 0;   // in [0, 1]
    float scaleKm = 0;  // the size of the noise's largest features; 0: half the model's pixel size
    uint32_t seed = 1;
    bool active() const { return amount > 0; }
};
// The noise's scale in km for model: its scaleKm, or half its pixel size.
float noiseScaleKm(const DetailNoise& noise, double pixelSizeKm);

struct CloudModel {
    int width = 0;  // source image size in pixels
    int height = 0;
    double pixelSizeKm = 1.0;    // world kilometres per pixel
    float baseHeight = 0.0f;     // base plane of Sect. 3.2, pixels above the ground
    float verticalScale = 1.0f;  // a metaball is a spheroid with vertical semi-axis scale * R
    Synthesis synthesis;
    ModelSource source;
    MapProjection projection;
    std::vector<Metaball> metaballs;
    DetailField detail;  // version 2; empty for the paper's pure metaballs
    DetailNoise noise;   // version 2 when active

    // The period of x in pixels on a map that wraps, 0 otherwise (as wrapX and wrapDx take it).
    int wrapWidth() const { return projection.wraps() ? width : 0; }
};

// The metaballs, plus, for a map that wraps, a copy shifted by -width or +width of each one whose
// footprint crosses the right or left edge: the set whose footprints cover [0, width) exactly as
// the periodic field does.
std::vector<Metaball> wrappedMetaballs(const CloudModel& model);

// D at image-plane point (x, y), in pixels: bilinear between pixel centres, clamped within the
// image's edge pixels (x periodic on a map that wraps), 1 beyond the image (nothing was observed
// there) and for a model without detail.
float detailAt(const CloudModel& model, float x, float y);

inline constexpr const char* kModelFormat = "nephele.clouds";
// The version a model is written with: 1 (the paper's pure metaballs, DESIGN.md's contract);
// 2 when it carries a detail field; 3 when its metaballs carry ids (coherent fits), with or
// without detail. All three are read.
inline constexpr int kModelVersion = 3;
int modelVersion(const CloudModel& model);
// Models of larger images are refused as corrupt (a 21,696 x 21,696 full disk has 4.7e8 pixels).
inline constexpr int64_t kMaxModelPixels = int64_t(1) << 31;

// Writes the model as JSON, atomically. Throws Error naming path.
void writeModel(const std::string& path, const CloudModel& model);
void writeModel(std::ostream& out, const CloudModel& model);

// Reads and validates a model file. Throws Error naming path and the bad key.
CloudModel readModel(const std::string& path);
CloudModel readModel(std::istream& in, const std::string& name);

}  // namespace nephele
