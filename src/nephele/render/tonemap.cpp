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

float acesFilmic(float x) {
    x = std::max(0.0f, x);
    if (!(x < 8.0f)) return 1.0f;  // the curve passes 1 at 7.24; beyond, x^2 could overflow
    return std::clamp((x * (2.51f * x + 0.03f)) / (x * (2.43f * x + 0.59f) + 0.14f), 0.0f, 1.0f);
}

// The luminance of linear sRGB (Rec. 709 primaries, ITU-R BT.709).
constexpr float kLumaR = 0.2126f, kLumaG = 0.7152f, kLumaB = 0.0722f;

std::vector<uint8_t> toneMap(const RgbImage& radiance, float exposureEv) {
    const float scale = std::exp2(exposureEv);
    const size_t pixels = radiance.rgb.size() / 3;
    std::vector<uint8_t> out(pixels * 3);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, pixels, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t p = r.begin(); p < r.end(); ++p) {
            const float* in = &radiance.rgb[3 * p];
            float c[3] = {std::max(0.0f, in[0] * scale), std::max(0.0f, in[1] * scale), std::max(0.0f, in[2] * scale)};
            // The curve on the luminance; the channels scaled by the same factor, then moved toward
            // the grey of that luminance only as far as needed to bring the largest to 1.
            const float y = kLumaR * c[0] + kLumaG * c[1] + kLumaB * c[2];
            const float fy = acesFilmic(y), k = y > 0.0f ? fy / y : 0.0f;
            if (fy >= 1.0f) {  // white (keep below is 0), also for an infinite radiance
                for (int ch = 0; ch < 3; ++ch) out[3 * p + size_t(ch)] = 255;
                continue;
            }
            for (float& v : c) v *= k;
            const float m = std::max({c[0], c[1], c[2]});
            const float keep = m > 1.0f ? (1.0f - fy) / (m - fy) : 1.0f;
            for (int ch = 0; ch < 3; ++ch) {
                const float v = std::clamp(fy + keep * (c[ch] - fy), 0.0f, 1.0f);
                out[3 * p + size_t(ch)] = uint8_t(std::lround(linearToSrgb(v) * 255.0f));
            }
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
