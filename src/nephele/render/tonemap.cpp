#include "nephele/render/tonemap.h"

#include "nephele/io/exr.h"
#include "nephele/io/png.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace nephele {

float srgbToLinear(float v) { return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f); }
float linearToSrgb(float v) { return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f; }

std::vector<uint8_t> toneMap(const RgbImage& radiance, float exposureEv) {
    const float scale = std::exp2(exposureEv);
    std::vector<uint8_t> out(radiance.rgb.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, out.size(), 1 << 16), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
            float x = std::max(0.0f, radiance.rgb[i] * scale);
            float mapped = std::clamp((x * (2.51f * x + 0.03f)) / (x * (2.43f * x + 0.59f) + 0.14f), 0.0f, 1.0f);
            out[i] = uint8_t(std::lround(linearToSrgb(mapped) * 255.0f));
        }
    });
    return out;
}

void writeRender(const std::string& path, const RgbImage& radiance, float exposureEv) {
    if (hasExtension(path, ".png")) {
        writePngRgb(path, radiance.width, radiance.height, toneMap(radiance, exposureEv));
        return;
    }
    if (!hasExtension(path, ".exr"))
        throw fileError(path, "unknown image type; use .png (tone-mapped) or .exr (linear)");
    writeExr(path, radiance);
}

}  // namespace nephele
