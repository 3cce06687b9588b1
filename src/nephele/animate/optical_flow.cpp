#include "nephele/animate/optical_flow.h"

#include "nephele/core/image.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/video/tracking.hpp>

namespace nephele {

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
    cv::setNumThreads(1);  // the same flow for any thread count
    auto to8 = [](const Image& img) {
        cv::Mat m(img.height, img.width, CV_8U), mask(img.height, img.width, CV_8U);
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) {
                size_t i = size_t(y) * size_t(img.width) + size_t(x);
                m.at<uint8_t>(y, x) = uint8_t(std::lround(std::clamp(img.pixels[i], 0.0f, 1.0f) * 255));
                mask.at<uint8_t>(y, x) = img.valid[i] ? 0 : 255;
            }
        // Fill masked pixels (overlays) from their surroundings, so they do not pin the flow.
        cv::Mat filled;
        if (cv::countNonZero(mask) > 0) cv::inpaint(m, mask, filled, 3, cv::INPAINT_TELEA);
        else filled = m;
        return filled;
    };
    cv::Mat i0 = to8(a), i1 = to8(b), flow;
    cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    dis->calc(i0, i1, flow);
    Flow out;
    out.width = a.width;
    out.height = a.height;
    out.dense.resize(size_t(a.width) * size_t(a.height));
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) {
            cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
            out.dense[size_t(y) * size_t(a.width) + size_t(x)] = {f[0], f[1]};
        }
    return out;
}

}  // namespace nephele
