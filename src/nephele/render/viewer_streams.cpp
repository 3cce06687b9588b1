#include "nephele/render/viewer_streams.h"

#include "nephele/render/slab_factor.h"
#include "nephele/render/tonemap.h"
#include "nephele/util/base64.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>

#include <zlib.h>

namespace nephele {

std::string deflateBase64(std::span<const uint8_t> bytes) {
    uLongf size = compressBound(uLong(bytes.size()));
    std::vector<uint8_t> out(size);
    if (compress2(out.data(), &size, bytes.data(), uLong(bytes.size()), 6) != Z_OK)
        throw Error("the viewer's data: zlib compression failed");
    out.resize(size);
    return base64Encode(out);
}

std::vector<uint8_t> srgbaBytes(const RgbImage& image) {
    std::vector<uint8_t> rgba(size_t(image.width) * size_t(image.height) * 4);
    for (size_t i = 0; i < size_t(image.width) * size_t(image.height); ++i) {
        for (size_t c = 0; c < 3; ++c)
            rgba[4 * i + c] = uint8_t(std::lround(linearToSrgb(std::clamp(image.rgb[3 * i + c], 0.0f, 1.0f)) * 255.0f));
        rgba[4 * i + 3] = 255;
    }
    return rgba;
}

std::vector<uint8_t> densityBytes(std::span<const float> values, float scale) {
    std::vector<uint8_t> bytes(values.size());
    const float toByte = scale > 0 ? 255.0f / scale : 0.0f;
    for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = uint8_t(std::clamp(std::lround(values[i] * toByte), 0L, 255L));
    return bytes;
}

nlohmann::json jsonVec(Vec3 v) { return nlohmann::json::array({v.x, v.y, v.z}); }

nlohmann::json slabTableJson() {
    const SlabTable t = slabTable();
    return {{"g", t.g},
            {"albedo", t.albedo},
            {"log2_tc_min", t.log2TcMin},
            {"tc_count", t.tcCount},
            {"phi_count", t.phiCount},
            {"mu0", t.mu0},
            {"mu", t.mu},
            {"factors", t.factors}};
}

}  // namespace nephele
