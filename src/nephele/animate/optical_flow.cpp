#include "nephele/animate/optical_flow.h"

#include "nephele/animate/cv_api.h"
#include "nephele/core/image.h"
#include "nephele/util/error.h"
#include "nephele/util/module.h"

#include <algorithm>
#include <cmath>

#include <string>
#include <vector>

#include <fmt/format.h>

namespace nephele {

namespace {

// The OpenCV module's functions. Throws Error when it cannot be loaded.
const NepheleCvApi& api() {
    static const NepheleCvApi* table =
        static_cast<const NepheleCvApi*>(moduleApi("cv", NEPHELE_CV_API_ENTRY, NEPHELE_CV_API_VERSION));
    return *table;
}

}  // namespace

Flow opticalFlow(const Image& a, const Image& b, bool wraps) {
    if (a.width != b.width || a.height != b.height)
        throw Error(fmt::format("images of different sizes ({}x{} and {}x{}) have no common flow", a.width, a.height,
                                b.width, b.height));
    if (wraps) {
        // Widen both maps by an eighth of their width on each side (DIS's coarsest level sees
        // motion of tens of pixels), compute, and keep the middle.
        const int pad = std::min(a.width, std::max(16, a.width / 8));
        Flow wide = opticalFlow(wrapColumns(a, pad), wrapColumns(b, pad), false);
        Flow out;
        out.width = a.width;
        out.height = a.height;
        out.wraps = true;
        out.dense.resize(size_t(a.width) * size_t(a.height));
        for (int y = 0; y < a.height; ++y)
            std::copy_n(wide.dense.begin() + std::ptrdiff_t(size_t(y) * size_t(wide.width) + size_t(pad)), a.width,
                        out.dense.begin() + std::ptrdiff_t(size_t(y) * size_t(a.width)));
        return out;
    }
    const NepheleCvApi& cv = api();
    auto to8 = [&](const Image& img) {
        std::vector<uint8_t> m(img.size()), mask(img.size());
        bool masked = false;
        for (size_t i = 0; i < img.size(); ++i) {
            m[i] = uint8_t(std::lround(std::clamp(img.pixels[i], 0.0f, 1.0f) * 255));
            mask[i] = img.valid[i] ? 0 : 255;
            masked = masked || !img.valid[i];
        }
        // Fill masked pixels (overlays) from their surroundings, so they do not pin the flow.
        if (masked && cv.inpaint(m.data(), mask.data(), img.width, img.height) != 0)
            throw Error(std::string("OpenCV's inpainting failed: ") + cv.lastError());
        return m;
    };
    const std::vector<uint8_t> i0 = to8(a), i1 = to8(b);
    std::vector<float> flow(2 * a.size());
    if (cv.disFlow(i0.data(), i1.data(), a.width, a.height, flow.data()) != 0)
        throw Error(std::string("OpenCV's optical flow failed: ") + cv.lastError());
    Flow out;
    out.width = a.width;
    out.height = a.height;
    out.dense.resize(size_t(a.width) * size_t(a.height));
    for (size_t i = 0; i < out.dense.size(); ++i) out.dense[i] = {flow[2 * i], flow[2 * i + 1]};
    return out;
}

}  // namespace nephele
