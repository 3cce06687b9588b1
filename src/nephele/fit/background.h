// background.h: a cloud-free background from a sequence of images of one region (beyond the
// paper, which assembled it by hand): the per-pixel low percentile over time.
#pragma once

#include "nephele/core/geo.h"
#include "nephele/core/image.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace nephele {

// Clouds are brighter than what lies under them (visible and infrared alike), and they move:
// a low percentile over time sees through them wherever the pixel was clear in enough frames.
// The 10th percentile (default) needs one clear frame in ten and, unlike the minimum, ignores
// the darkest outliers (noise, cloud shadows) once there are more than ten frames.
struct BackgroundOptions {
    float percentile = 10;  // 0 = minimum, 50 = median
};

// The composite: per pixel, the nearest-rank percentile of the valid values (masked pixels are
// ignored); a pixel masked in every image stays masked. Throws Error naming an image whose size
// differs from the first's.
Image compositeBackground(const std::vector<Image>& images, const std::vector<std::string>& names,
                          const BackgroundOptions& options = {});

// One image's own clear-sky surface, pixel by pixel (--background local; issue 15 item 1): a
// constant Ib makes warm land under-fitted and cool land or bright ground into cloud, because the
// cloud-free surface is not one value. Around each of a grid of block centres, the clear-sky peak
// (estimateClearSky) of the valid pixels within a window of 2 blocks a side, so each window finds
// its own surface. A window with too few valid pixels, or whose peak lies more than guardWidths
// times (threshold - mode) above the whole image's clear-sky threshold (cloud covers it), takes
// the mean of its known neighbours (then the image's clear-sky mode). Values are read bilinearly
// between the block centres and quantised
// to 16 bits (as the model's background PNG holds them). Defined on masked pixels too.
//
// With water (each pixel's surface: waterFromSurfaceMap), water and land find their surface
// apart: each window's peak over its water pixels and over its land pixels (each class with at
// least kMinClassPixels valid pixels there, and minValidShare of the class's pixels there valid,
// under the same guard), filled and interpolated per class, and each pixel reads its own class's
// (a pixel of no surface, off a disk, reads the peaks over all pixels, as without water).
// In infrared a sea is often cooler than the land around it (by day in summer, the Mediterranean
// beside the Sahara): a window of mostly land puts the sea above the surface, and the fit models it
// as a wide thin cloud. Within coastPixels of the other class (the map's coasts are as uncertain
// as its pixels, in the image's pixels) a pixel takes the higher of the two surfaces: a pixel of
// the wrong class then loses thin cloud rather than showing the other surface's excess as a line
// of cloud.
inline constexpr uint8_t kLand = 0, kWater = 1, kNoSurface = 2;
inline constexpr int kMinClassPixels = 64;
inline constexpr int kCoastPixels = 2;
struct LocalBackgroundOptions {
    int blockPixels = 0;       // 0: a sixteenth of the image's smaller side, at least 16
    float guardWidths = 2.0f;  // the highest surface: threshold + 2 (threshold - mode)
    float minValidShare = 0.25f;
    const std::vector<uint8_t>* water = nullptr;  // optional: the image's size, kWater, kLand or kNoSurface
    int coastPixels = kCoastPixels;               // the coasts' band: the map's pixel in the image's, at least 2
};
Image localBackground(const Image& image, const LocalBackgroundOptions& options = {});

// kWater or kLand under each pixel of a width x height image in projection (geostationary: the
// disk's pixels; equirectangular: a whole-Earth map), from an equirectangular map of the Earth's
// surface colour (red, green, blue in [0, 1]; twice as wide as high, from 180 W and 90 N, as
// NASA's Blue Marble): water where it is dark, the channels' sum below kWaterSum (the Blue
// Marble's seas and lakes are 5-31 of 765 8-bit levels, its darkest land, forest, 70 and more),
// land where it is brighter or has no data. Pixels off a disk are kNoSurface. Throws Error (no
// file named: the caller names it) when the map is not 2:1 or the projection is planar.
inline constexpr float kWaterSum = 40.0f / 255.0f;
std::vector<uint8_t> waterFromSurfaceMap(const std::array<Image, 3>& map, const MapProjection& projection, int width,
                                         int height);

}  // namespace nephele
