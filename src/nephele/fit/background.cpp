#include "nephele/fit/background.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

Image compositeBackground(const std::vector<Image>& images, const std::vector<std::string>& names,
                          const BackgroundOptions& options) {
    if (images.empty()) throw Error("no image given to build a background from");
    if (!(options.percentile >= 0 && options.percentile <= 100))
        throw Error(fmt::format("percentile must be in [0, 100], got {}", options.percentile));
    const Image& first = images.front();
    for (size_t k = 1; k < images.size(); ++k)
        if (images[k].width != first.width || images[k].height != first.height)
            throw fileError(
                names[k], fmt::format("is {}x{} pixels but {} is {}x{}: a background needs one region", images[k].width,
                                      images[k].height, names[0], first.width, first.height));
    Image out = makeImage(first.width, first.height, 0.0f);
    out.geo = first.geo;
    out.conversion = first.conversion;
    tbb::parallel_for(0, first.height, [&](int y) {
        std::vector<float> values;
        for (int x = 0; x < first.width; ++x) {
            size_t i = size_t(y) * size_t(first.width) + size_t(x);
            values.clear();
            for (const Image& img : images)
                if (img.valid[i]) values.push_back(img.pixels[i]);
            if (values.empty()) {
                out.valid[i] = 0;
                continue;
            }
            size_t rank = size_t(std::floor(options.percentile / 100.0 * double(values.size() - 1)));
            std::nth_element(values.begin(), values.begin() + ptrdiff_t(rank), values.end());
            out.pixels[i] = values[rank];
        }
    });
    return out;
}

}  // namespace nephele
