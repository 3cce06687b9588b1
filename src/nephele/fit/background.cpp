#include "nephele/fit/background.h"

#include "nephele/fit/classify.h"
#include "nephele/io/png.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

Image compositeBackground(const std::vector<Image>& images, const std::vector<std::string>& names,
                          const BackgroundOptions& options) {
    if (images.empty()) throw Error("no image given to build a background from");
    if (!(options.percentile >= 0 && options.percentile <= 100))
        throw Error(fmt::format("percentile must be in [0, 100], got {}", options.percentile));
    const Image& first = images.front();
    for (size_t k = 1; k < images.size(); ++k)
        if (images[k].width != first.width || images[k].height != first.height)
            throw fileError(
                names[k], fmt::format("is {}x{} pixels but {} is {}x{}: a background needs one region", images[k].width,
                                      images[k].height, names[0], first.width, first.height));
    Image out = makeImage(first.width, first.height, 0.0f);
    out.geo = first.geo;
    out.conversion = first.conversion;
    tbb::parallel_for(0, first.height, [&](int y) {
        std::vector<float> values;
        for (int x = 0; x < first.width; ++x) {
            size_t i = size_t(y) * size_t(first.width) + size_t(x);
            values.clear();
            for (const Image& img : images)
                if (img.valid[i]) values.push_back(img.pixels[i]);
            if (values.empty()) {
                out.valid[i] = 0;
                continue;
            }
            size_t rank = size_t(std::floor(options.percentile / 100.0 * double(values.size() - 1)));
            std::nth_element(values.begin(), values.begin() + ptrdiff_t(rank), values.end());
            out.pixels[i] = values[rank];
        }
    });
    return out;
}

namespace {

// The clear-sky peak of the window of 2B around each of the bx x by block centres over the
// pixels of one surface class (water == cls; every pixel when cls < 0), or -1 where a window has
// too few of them or its peak lies above guard (cloud covers it).
std::vector<float> windowPeaks(const Image& image, const LocalBackgroundOptions& options, int cls, int B, int bx,
                               int by, float guard) {
    const int W = image.width, H = image.height;
    std::vector<float> block(size_t(bx) * size_t(by), -1.0f);  // -1: unknown
    tbb::parallel_for(0, by, [&](int j) {
        for (int i = 0; i < bx; ++i) {
            const int x0 = std::max(0, i * B - B / 2), x1 = std::min(W, (i + 1) * B + B / 2);
            const int y0 = std::max(0, j * B - B / 2), y1 = std::min(H, (j + 1) * B + B / 2);
            Image window = makeImage(x1 - x0, y1 - y0, 0.0f);
            size_t ofClass = 0;
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    const size_t k = size_t(y) * size_t(W) + size_t(x),
                                 w = size_t(y - y0) * size_t(window.width) + size_t(x - x0);
                    const bool in = cls < 0 || (*options.water)[k] == cls;
                    ofClass += in ? 1 : 0;
                    window.pixels[w] = image.pixels[k];
                    window.valid[w] = in ? image.valid[k] : 0;
                }
            const double valid = double(window.validCount());
            if (valid < options.minValidShare * double(ofClass) || (cls >= 0 && valid < kMinClassPixels)) continue;
            const float mode = estimateClearSky(window).mode;
            if (mode <= guard) block[size_t(j) * size_t(bx) + size_t(i)] = mode;
        }
    });
    return block;
}

// Blocks without a peak (under wide cloud): the mean of their known neighbours, growing inward
// ring by ring. False (block unchanged) when no block is known.
bool fillFromNeighbours(std::vector<float>& block, int bx, int by) {
    if (std::none_of(block.begin(), block.end(), [](float v) { return v >= 0; })) return false;
    for (bool missing = true; missing;) {
        missing = false;
        std::vector<float> next = block;
        for (int j = 0; j < by; ++j)
            for (int i = 0; i < bx; ++i) {
                if (block[size_t(j) * size_t(bx) + size_t(i)] >= 0) continue;
                double sum = 0;
                int n = 0;
                for (int dj = -1; dj <= 1; ++dj)
                    for (int di = -1; di <= 1; ++di) {
                        const int a = i + di, b = j + dj;
                        if (a < 0 || b < 0 || a >= bx || b >= by) continue;
                        const float v = block[size_t(b) * size_t(bx) + size_t(a)];
                        if (v >= 0) sum += v, ++n;
                    }
                if (n > 0) next[size_t(j) * size_t(bx) + size_t(i)] = float(sum / n);
                else missing = true;
            }
        block = std::move(next);
    }
    return true;
}

}  // namespace

Image localBackground(const Image& image, const LocalBackgroundOptions& options) {
    const int W = image.width, H = image.height;
    if (options.water && options.water->size() != image.size())
        throw Error(
            fmt::format("the water mask holds {} pixels but the image {}", options.water->size(), image.size()));
    const ClearSky clear = estimateClearSky(image);
    const int B = options.blockPixels > 0 ? options.blockPixels : std::max(16, std::min(W, H) / 16);
    const int bx = (W + B - 1) / B, by = (H + B - 1) / B;
    // A peak above `guard` is cloud that covers the window.
    const float guard = clear.threshold + options.guardWidths * (clear.threshold - clear.mode);
    std::vector<float> all = windowPeaks(image, options, -1, B, bx, by, guard);
    if (!fillFromNeighbours(all, bx, by)) std::fill(all.begin(), all.end(), clear.mode);
    // Water and land apart, each from its own windows (the guard is the whole image's: a class's
    // own would be raised by a deck of low cloud over much of the sea); a class found nowhere
    // reads all.
    std::vector<float> classes[2];
    std::vector<uint8_t> coast;
    if (options.water) {
        for (int cls : {kLand, kWater}) {
            size_t count = 0;
            for (size_t k = 0; k < image.size(); ++k) count += image.valid[k] && (*options.water)[k] == cls ? 1 : 0;
            if (count < size_t(kMinClassPixels)) continue;
            classes[cls] = windowPeaks(image, options, cls, B, bx, by, guard);
            if (!fillFromNeighbours(classes[cls], bx, by)) classes[cls].clear();
        }
        // The coasts: pixels with both a water and a land pixel within coastPixels (a square;
        // pixels of no surface are neither).
        std::vector<uint8_t> water(image.size()), land(image.size());
        for (size_t k = 0; k < image.size(); ++k) {
            water[k] = (*options.water)[k] == kWater;
            land[k] = (*options.water)[k] == kLand;
        }
        const int r = std::max(0, options.coastPixels);
        water = dilatedSquare(water, W, H, r);
        land = dilatedSquare(land, W, H, r);
        coast.resize(image.size());
        for (size_t k = 0; k < image.size(); ++k) coast[k] = water[k] && land[k];
    }
    // Bilinear between the block centres, quantised as the model's 16-bit background PNG holds it.
    Image out = makeImage(W, H, 0.0f);
    out.geo = image.geo;
    out.conversion = image.conversion;
    tbb::parallel_for(0, H, [&](int y) {
        const float fy = std::clamp((float(y) + 0.5f) / float(B) - 0.5f, 0.0f, float(by - 1));
        const int j0 = std::min(int(fy), by - 1), j1 = std::min(j0 + 1, by - 1);
        const float ty = fy - float(j0);
        for (int x = 0; x < W; ++x) {
            const float fx = std::clamp((float(x) + 0.5f) / float(B) - 0.5f, 0.0f, float(bx - 1));
            const int i0 = std::min(int(fx), bx - 1), i1 = std::min(i0 + 1, bx - 1);
            const float tx = fx - float(i0);
            auto read = [&](const std::vector<float>& block) {
                auto at = [&](int i, int j) { return block[size_t(j) * size_t(bx) + size_t(i)]; };
                return (1 - ty) * ((1 - tx) * at(i0, j0) + tx * at(i1, j0)) +
                       ty * ((1 - tx) * at(i0, j1) + tx * at(i1, j1));
            };
            const size_t k = size_t(y) * size_t(W) + size_t(x);
            float v;
            if (!options.water) {
                v = read(all);
            } else if ((*options.water)[k] != kWater && (*options.water)[k] != kLand) {
                v = read(all);  // no surface (off a disk)
            } else {
                const int cls = (*options.water)[k];
                const std::vector<float>& own = classes[cls].empty() ? all : classes[cls];
                const std::vector<float>& other = classes[1 - cls].empty() ? all : classes[1 - cls];
                v = coast[k] ? std::max(read(own), read(other)) : read(own);
            }
            out.pixels[k] = quantize16(v);
        }
    });
    return out;
}

std::vector<uint8_t> waterFromSurfaceMap(const std::array<Image, 3>& map, const MapProjection& projection, int width,
                                         int height) {
    const int mw = map[0].width, mh = map[0].height;
    if (mw <= 1 || std::abs(mw - 2 * mh) > 1)
        throw Error(
            fmt::format("is {}x{} pixels: a surface map is an equirectangular map of the whole Earth, twice "
                        "as wide as high (from 180 W and 90 N, as the Blue Marble)",
                        mw, mh));
    if (!projection.onSphere()) throw Error("a surface map is for an image on the sphere, not a planar one");
    std::vector<uint8_t> water(size_t(width) * size_t(height), kNoSurface);
    MapProjection from180W;  // the map's frame: from 180 W and 90 N
    from180W.kind = MapProjection::Kind::equirectangular;
    tbb::parallel_for(0, height, [&](int y) {
        for (int x = 0; x < width; ++x) {
            const std::optional<LatLon> at = latLonOfPixel(projection, width, height, x + 0.5, y + 0.5);
            if (!at) continue;  // off the disk
            double mx = 0, my = 0;
            mapFromLatLon(from180W, mw, mh, *at, mx, my);
            const size_t m =
                size_t(std::clamp(int(my), 0, mh - 1)) * size_t(mw) + size_t(std::clamp(int(mx), 0, mw - 1));
            // A map pixel without data (alpha, NoData) is land: no water surface is assumed there.
            const bool dark = map[0].valid[m] && map[0].pixels[m] + map[1].pixels[m] + map[2].pixels[m] < kWaterSum;
            water[size_t(y) * size_t(width) + size_t(x)] = dark ? kWater : kLand;
        }
    });
    return water;
}

}  // namespace nephele
