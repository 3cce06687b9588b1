// The OpenCV module (libnephele_cv.so): nephele's calls into OpenCV behind animate/cv_api.h. It
// links OpenCV, not nephele_lib, and lets no exception out.
#include "nephele/animate/cv_api.h"

#include <cstring>
#include <exception>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/video/tracking.hpp>

namespace {

thread_local std::string lastMessage;

const char* lastError() { return lastMessage.c_str(); }

template <typename F>
int guarded(F&& f) {
    try {
        f();
        return 0;
    } catch (const std::exception& e) {
        lastMessage = e.what();
    } catch (...) {
        lastMessage = "unknown OpenCV error";
    }
    return 1;
}

int inpaint(uint8_t* image, const uint8_t* mask, int width, int height) {
    return guarded([&] {
        cv::setNumThreads(1);  // the same result for any thread count
        cv::Mat m(height, width, CV_8U, image), k(height, width, CV_8U, const_cast<uint8_t*>(mask)), filled;
        cv::inpaint(m, k, filled, 3, cv::INPAINT_TELEA);
        for (int y = 0; y < height; ++y) std::memcpy(image + size_t(y) * size_t(width), filled.ptr(y), size_t(width));
    });
}

int disFlow(const uint8_t* a, const uint8_t* b, int width, int height, float* flow) {
    return guarded([&] {
        cv::setNumThreads(1);  // the same flow for any thread count
        cv::Mat i0(height, width, CV_8U, const_cast<uint8_t*>(a)), i1(height, width, CV_8U, const_cast<uint8_t*>(b)),
            out;
        cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
        dis->calc(i0, i1, out);
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x) {
                cv::Vec2f f = out.at<cv::Vec2f>(y, x);
                flow[2 * (size_t(y) * size_t(width) + size_t(x))] = f[0];
                flow[2 * (size_t(y) * size_t(width) + size_t(x)) + 1] = f[1];
            }
    });
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const void* nephele_cv_api(uint32_t version) {
    static const NepheleCvApi api{NEPHELE_CV_API_VERSION, lastError, inpaint, disFlow};
    return version == NEPHELE_CV_API_VERSION ? &api : nullptr;
}
