// Fuzz target: the image loader (GDAL through /vsimem/, then nephele's band, palette, mask and
// scaling rules), and the 8-bit RGB reader of ground textures (loadImageRgb8, from a file: the
// input is written to one temporary file per process). A small pixel limit keeps each input
// fast; larger declared sizes are refused.
#include "nephele/core/image.h"
#include "nephele/io/image_io.h"
#include "nephele/util/error.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    nephele::LoadOptions options;
    options.maxPixels = 1 << 20;
    try {
        (void)nephele::loadImageFromMemory(std::span<const uint8_t>(data, size), "fuzz.img", options);
    } catch (const nephele::Error&) {
    }
    // One file a process, removed at its exit.
    static const struct Scratch {
        std::string path =
            (std::filesystem::temp_directory_path() / ("nephele_fuzz_" + std::to_string(getpid()) + ".png")).string();
        ~Scratch() { std::remove(path.c_str()); }
    } scratch;
    const std::string& path = scratch.path;
    if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
        const bool written = size == 0 || std::fwrite(data, 1, size, f) == size;  // data may be null when empty
        std::fclose(f);
        if (written) {
            try {
                int w = 0, h = 0;
                std::array<std::vector<uint8_t>, 3> rgb;
                (void)nephele::loadImageRgb8(path, options, w, h, rgb);
            } catch (const nephele::Error&) {
            }
        }
    }
    return 0;
}
