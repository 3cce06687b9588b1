#include "nephele/io/exr.h"

#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <exception>
#include <vector>

#include <ImfRgbaFile.h>

namespace nephele {

void writeExr(const std::string& path, const RgbImage& radiance) {
    std::vector<Imf::Rgba> pixels(size_t(radiance.width) * size_t(radiance.height));
    for (size_t i = 0; i < pixels.size(); ++i)
        pixels[i] = Imf::Rgba(radiance.rgb[3 * i], radiance.rgb[3 * i + 1], radiance.rgb[3 * i + 2], 1.0f);
    writeFileAtomicWith(path, ".exr", [&](const std::string& tmp) {
        try {
            Imf::RgbaOutputFile file(tmp.c_str(), radiance.width, radiance.height, Imf::WRITE_RGBA);
            file.setFrameBuffer(pixels.data(), 1, size_t(radiance.width));
            file.writePixels(radiance.height);
        } catch (const std::exception& e) {
            throw fileError(path, std::string("cannot write EXR: ") + e.what());
        }
    });
}

}  // namespace nephele
