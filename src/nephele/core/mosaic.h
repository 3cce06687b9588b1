// mosaic.h: several geostationary disks, each fitted in its own satellite's view, made one
// whole-Earth model: each point of the globe taken from the satellite that sees it most
// directly, the seams between satellites blended (docs/geostationary.md, "Several disks").
#pragma once

#include "nephele/core/geo.h"
#include "nephele/core/image.h"
#include "nephele/core/model.h"

#include <span>
#include <string>
#include <vector>

namespace nephele {

struct MosaicOptions {
    int width = 0;         // the map's width in pixels (2:1); 0: the finest disk's pixel size
    double seamDeg = 5.0;  // the blend across a seam, in satellite zenith angle (degrees)
};

// Throws UsageError for a seam outside (0, 90] degrees or a width that is not 0 or even in
// [16, 65536].
void checkMosaicOptions(const MosaicOptions& options);

// The widest map a mosaic makes by default (a 1 km disk would give 40,000 pixels).
inline constexpr int kMaxMosaicWidth = 8192;

struct MosaicDisk {
    const CloudModel* model = nullptr;  // a geostationary model (projection.kind == geostationary)
    const Image* background = nullptr;  // its Ib at its size; null: the model's constant
    std::string name;                   // for messages and the model's source
};

// What each disk gave.
struct MosaicPart {
    std::string name;
    size_t metaballsIn = 0, metaballsKept = 0;
    double leadArea = 0;  // the fraction of the Earth's surface where this disk has the largest weight
};

struct MosaicResult {
    CloudModel model;  // equirectangular, lonWest -180
    Image background;  // Ib of each map pixel: the disks' blended by the weights; 0 where none sees
    std::vector<MosaicPart> parts;
    double unseenArea = 0;  // the fraction of the Earth's surface no disk sees
};

// The weight of each disk at the ground point p (weights.size() == disks.size()): a disk sees p
// where its satellite is above p's horizon and p's pixel lies within its image and its disk.
// With theta_k the satellite zenith angle of disk k at p and theta_min the smallest over the
// disks that see p, s_k = max(0, 1 - (theta_k - theta_min) / seamDeg) and w_k = s_k / sum s:
// 1 for the most direct disk wherever the next is more than seamDeg further from the zenith,
// a linear blend across the seam, and all zero where no disk sees p. The weights sum to 1 (or 0).
void mosaicWeights(std::span<const MosaicDisk> disks, LatLon p, double seamDeg, std::span<double> weights);

// The most round metaballs one disk metaball becomes (its footprint's elongation, below), and
// the elongation below which it stays one.
inline constexpr int kMaxMosaicSplit = 16;
inline constexpr double kMosaicRoundRatio = 1.3;

// The whole-Earth model of the disks. Each metaball of disk k lands where its disk puts it on
// the sphere (its pixel's line of sight at its height: the parallax corrected); metaballs of
// weight 0 are dropped. Its footprint there is the disk's pixels' footprint: R px times range x
// scan angle across the line of sight and 1 / cos(zenith) times that along it, which the map
// (footprints round in it, docs/globe.md) stretches east-west by 1 / cos(latitude). That ellipse
// becomes round metaballs of its minor semi-axis in a row along its major one (at most
// kMaxMosaicSplit), which together hold its integral of the vertical optical depth: cos(zenith)
// w_k times the disk's column along the ray (the cosine that the globe renderer applies to a
// disk's density), vs the count-weighted mean of the disks' vertical scales. The detail field and the background
// are the disks' blended by the weights, each looked up where its satellite sees the point
// (the detail at the disk's median metaball height). Throws Error naming a disk that is not
// geostationary.
MosaicResult mosaicDisks(std::span<const MosaicDisk> disks, const MosaicOptions& options);

}  // namespace nephele
