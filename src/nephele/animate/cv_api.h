// cv_api.h: the interface of the OpenCV module (src/modules/cv_module.cpp, libnephele_cv.so),
// which alone links OpenCV and is opened on first use (util/module.h). Plain data only: 8-bit
// images as packed buffers, statuses and C strings instead of exceptions.
#pragma once

#include <cstdint>

extern "C" {

// Change it with any change of the struct below.
#define NEPHELE_CV_API_VERSION 1u
#define NEPHELE_CV_API_ENTRY "nephele_cv_api"

// Images are width x height, row-major and packed. A status is 0 on success; on failure,
// lastError() says why (OpenCV's message) until the thread's next call.
struct NepheleCvApi {
    uint32_t version;  // NEPHELE_CV_API_VERSION
    const char* (*lastError)();
    // Fills the pixels where mask is non-zero from their surroundings (cv::inpaint, Telea,
    // radius 3), in place.
    int (*inpaint)(uint8_t* image, const uint8_t* mask, int width, int height);
    // Dense optical flow from a to b (cv::DISOpticalFlow, medium preset, one thread): flow holds
    // 2 x width x height floats, (dx, dy) per pixel.
    int (*disFlow)(const uint8_t* a, const uint8_t* b, int width, int height, float* flow);
};

// The entry point: the module's table, or null when version is not its own.
// Declared as returning const void*: the type util/module.cpp calls every entry point through.
const void* nephele_cv_api(uint32_t version);
}
