// Fuzz target: the image loader (GDAL through /vsimem/, then nephele's band, palette, mask and
// scaling rules). A small pixel limit keeps each input fast; larger declared sizes are refused.
#include "nephele/core/image.h"
#include "nephele/io/image_io.h"
#include "nephele/util/error.h"

#include <cstddef>
#include <cstdint>
#include <span>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    nephele::LoadOptions options;
    options.maxPixels = 1 << 20;
    try {
        (void)nephele::loadImageFromMemory(std::span<const uint8_t>(data, size), "fuzz.img", options);
    } catch (const nephele::Error&) {
    }
    return 0;
}
