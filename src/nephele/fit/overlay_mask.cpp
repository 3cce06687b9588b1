#include "nephele/fit/overlay_mask.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <charconv>

#include <fmt/format.h>

namespace nephele {

OverlayMaskOptions noaaSectorOverlays() {
    OverlayMaskOptions o;
    o.paletteIndices = parseIndexList("0-9");
    o.bottomRows = 13;
    return o;
}

std::vector<int> parseIndexList(const std::string& text) {
    std::vector<int> out;
    size_t pos = 0;
    auto number = [&](size_t& p) {
        int v = 0;
        auto [ptr, ec] = std::from_chars(text.data() + p, text.data() + text.size(), v);
        if (ec != std::errc() || v < 0 || v > 65535)
            throw Error(fmt::format("bad index list '{}': expected e.g. 0-9,12", text));
        p = size_t(ptr - text.data());
        return v;
    };
    while (pos < text.size()) {
        int a = number(pos), b = a;
        if (pos < text.size() && text[pos] == '-') b = number(++pos);
        if (b < a) throw Error(fmt::format("bad index list '{}': range {}-{} is reversed", text, a, b));
        for (int v = a; v <= b; ++v) out.push_back(v);
        if (pos < text.size()) {
            if (text[pos] != ',') throw Error(fmt::format("bad index list '{}': expected e.g. 0-9,12", text));
            ++pos;
        }
    }
    if (out.empty()) throw Error("empty palette index list");
    return out;
}

Image makeOverlayMask(const std::vector<std::string>& paths, const OverlayMaskOptions& options) {
    if (paths.empty()) throw Error("no image given to build the overlay mask from");
    Image mask;
    std::vector<uint8_t> isOverlay(65536, 0);
    for (int i : options.paletteIndices) isOverlay[size_t(i)] = 1;
    for (const std::string& path : paths) {
        PaletteImage p = loadPaletteIndices(path);
        if (mask.width == 0) {
            mask = makeImage(p.width, p.height, 0.0f);
        } else if (p.width != mask.width || p.height != mask.height) {
            throw fileError(path, fmt::format("is {}x{} pixels but {} is {}x{}", p.width, p.height, paths.front(),
                                              mask.width, mask.height));
        }
        for (size_t i = 0; i < p.indices.size(); ++i)
            if (isOverlay[p.indices[i]]) mask.pixels[i] = 1.0f;
    }
    const int w = mask.width, h = mask.height;
    for (int y = 0; y < h; ++y)
        if (y < options.topRows || y >= h - options.bottomRows)
            std::fill(mask.pixels.begin() + size_t(y) * w, mask.pixels.begin() + size_t(y + 1) * w, 1.0f);
    // Grow by a square structuring element, options.grow pixels each way.
    if (options.grow > 0) {
        std::vector<uint8_t> set(mask.pixels.size());
        for (size_t i = 0; i < set.size(); ++i) set[i] = mask.pixels[i] != 0.0f;
        set = dilatedSquare(set, w, h, options.grow);
        for (size_t i = 0; i < set.size(); ++i) mask.pixels[i] = set[i] ? 1.0f : 0.0f;
    }
    return mask;
}

}  // namespace nephele
