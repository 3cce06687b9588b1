#include "nephele/fit/detail.h"

#include "nephele/util/check.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace nephele {

const char* toString(DetailMode mode) { return mode == DetailMode::none ? "none" : "residual"; }

DetailMode parseDetailMode(const std::string& name) {
    if (name == "none") return DetailMode::none;
    if (name == "residual") return DetailMode::residual;
    throw UsageError(fmt::format("--detail must be none or residual, got '{}'", name));
}

DetailField fitDetail(const Image& target, std::span<const float> base, std::span<const float> synthesized,
                      DetailStats* stats) {
    NEPHELE_CHECK(base.size() == target.size() && synthesized.size() == target.size());
    DetailField d;
    d.factor.assign(target.size(), 1.0f);
    DetailStats s;
    for (size_t i = 0; i < target.size(); ++i) {
        if (!target.valid[i]) continue;
        const float cover = synthesized[i] - base[i];
        const float wanted = target.pixels[i] - base[i];
        if (cover < kDetailMinCover) {
            if (wanted > 1.0f / 255.0f) ++s.uncovered;
            continue;
        }
        ++s.covered;
        const float raw = wanted / cover;
        if (raw <= 0.0f || raw >= kDetailMaxFactor) ++s.clamped;
        d.factor[i] = quantiseDetail(raw);
    }
    if (stats) *stats = s;
    return d;
}

}  // namespace nephele
