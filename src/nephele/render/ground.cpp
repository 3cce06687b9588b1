#include "nephele/render/ground.h"

#include "nephele/render/tonemap.h"

#include <algorithm>
#include <array>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace nephele {

RgbImage groundFromBackground(const Image& background) {
    RgbImage out{background.width, background.height, std::vector<float>(background.size() * 3)};
    for (size_t i = 0; i < background.size(); ++i) {
        float v = srgbToLinear(std::clamp(background.pixels[i], 0.0f, 1.0f));
        out.rgb[3 * i] = out.rgb[3 * i + 1] = out.rgb[3 * i + 2] = v;
    }
    return out;
}

RgbImage modelGround(const CloudModel& model, const std::function<Image()>& background) {
    if (model.synthesis.backgroundValue) return groundFromBackground(makeImage(1, 1, *model.synthesis.backgroundValue));
    return groundFromBackground(background());
}

RgbImage loadGround(const std::string& path, const LoadOptions& options) {
    RgbImage out;
    std::array<std::vector<uint8_t>, 3> rgb8;
    if (loadImageRgb8(path, options, out.width, out.height, rgb8)) {
        // The 256 values of a channel decoded once: what the float path below gives for v / 255.
        std::array<float, 256> linear;
        for (int v = 0; v < 256; ++v) linear[size_t(v)] = srgbToLinear(std::clamp(float(v) / 255.0f, 0.0f, 1.0f));
        out.rgb.resize(rgb8[0].size() * 3);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, rgb8[0].size(), 1 << 15),
                          [&](const tbb::blocked_range<size_t>& r) {
                              for (size_t i = r.begin(); i < r.end(); ++i)
                                  for (size_t c = 0; c < 3; ++c) out.rgb[3 * i + c] = linear[rgb8[c][i]];
                          });
        return out;
    }
    std::array<Image, 3> channels = loadImageChannels(path, options);
    out.width = channels[0].width;
    out.height = channels[0].height;
    out.rgb.resize(channels[0].size() * 3);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, channels[0].size(), 1 << 15), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t i = r.begin(); i < r.end(); ++i)
                for (int c = 0; c < 3; ++c)
                    out.rgb[3 * i + size_t(c)] = srgbToLinear(std::clamp(channels[size_t(c)].pixels[i], 0.0f, 1.0f));
        });
    return out;
}

}  // namespace nephele
