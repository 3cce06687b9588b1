#include "nephele/fit/map_sector.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The map's pixels around (fx, fy) (pixel-centre coordinates, centres at i + 0.5) and how to
// take a value from them: four valid pixels bilinear, else the nearest if it is valid.
struct Taps {
    size_t i[4];
    float w[4];
    int n = 0;  // 4: bilinear; 1: nearest; 0: invalid
};
Taps taps(int w, int h, float fx, float fy, const std::vector<uint8_t>& valid, bool nearestOnly) {
    Taps t;
    const int nx = std::clamp(int(std::floor(fx)), 0, w - 1), ny = std::clamp(int(std::floor(fy)), 0, h - 1);
    const size_t nearest = size_t(ny) * size_t(w) + size_t(nx);
    if (!nearestOnly) {
        const float gx = std::clamp(fx - 0.5f, 0.0f, float(w - 1)), gy = std::clamp(fy - 0.5f, 0.0f, float(h - 1));
        const int x0 = std::min(int(gx), std::max(0, w - 2)), y0 = std::min(int(gy), std::max(0, h - 2));
        const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
        const float tx = gx - float(x0), ty = gy - float(y0);
        const size_t idx[4] = {size_t(y0) * size_t(w) + size_t(x0), size_t(y0) * size_t(w) + size_t(x1),
                               size_t(y1) * size_t(w) + size_t(x0), size_t(y1) * size_t(w) + size_t(x1)};
        const float wt[4] = {(1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty};
        if (valid[idx[0]] && valid[idx[1]] && valid[idx[2]] && valid[idx[3]]) {
            for (int k = 0; k < 4; ++k) t.i[k] = idx[k], t.w[k] = wt[k];
            t.n = 4;
            return t;
        }
    }
    if (valid[nearest]) {
        t.i[0] = nearest, t.w[0] = 1;
        t.n = 1;
    }
    return t;
}

template <typename Value, typename Out>
void resampleInto(int mapW, int mapH, const std::vector<Value>& values, const std::vector<uint8_t>& valid,
                  const SectorLookup& L, bool nearestOnly, std::vector<Out>& out, std::vector<uint8_t>& outValid) {
    out.assign(size_t(L.width) * size_t(L.height), Out(0));
    outValid.assign(out.size(), 0);
    tbb::parallel_for(0, L.height, [&](int y) {
        for (int x = 0; x < L.width; ++x) {
            const size_t o = size_t(y) * size_t(L.width) + size_t(x);
            if (std::isnan(L.mapX[o])) continue;
            const Taps t = taps(mapW, mapH, L.mapX[o], L.mapY[o], valid, nearestOnly);
            if (t.n == 0) continue;
            double v = 0;
            for (int k = 0; k < t.n; ++k) v += double(t.w[k]) * double(values[t.i[k]]);
            out[o] = Out(v);
            outValid[o] = 1;
        }
    });
}

}  // namespace

void checkMapBounds(const std::array<double, 4>& b, const char* what) {
    const auto [w, s, e, n] = b;
    if (!(std::isfinite(w) && std::isfinite(s) && std::isfinite(e) && std::isfinite(n) && w < e && e <= w + 360 &&
          s >= -90 && s < n && n <= 90 && std::abs(w) <= 720 && std::abs(e) <= 720))
        throw UsageError(
            fmt::format("{} must be WEST,SOUTH,EAST,NORTH in degrees (west < east <= west + 360, -90 <= "
                        "south < north <= 90), got {},{},{},{}",
                        what, w, s, e, n));
}

MapProjection fixedGridForMap(const MapProjection& base, int mapWidth, const std::array<double, 4>& bounds) {
    MapProjection g = base;
    g.kind = MapProjection::Kind::geostationary;
    const double pixelKm = (bounds[2] - bounds[0]) * kDeg * kEarthRadiusKm / double(mapWidth);
    g.diskRadiusPx = geoLimbScanAngle(g.satHeightKm) * g.satHeightKm / pixelKm;
    const int size = 2 * int(std::ceil(g.diskRadiusPx)) + 2;
    g.diskCx = g.diskCy = 0.5 * size;
    return g;
}

int fixedGridSize(const MapProjection& grid) { return int(std::lround(2.0 * grid.diskCx)); }

SectorLookup sectorLookup(const MapProjection& grid, int mapW, int mapH, const std::array<double, 4>& b) {
    SectorLookup L;
    L.width = L.height = fixedGridSize(grid);
    L.mapX.assign(size_t(L.width) * size_t(L.height), kNaN);
    L.mapY.assign(L.mapX.size(), kNaN);
    const double spanLon = b[2] - b[0], spanLat = b[3] - b[1];
    tbb::parallel_for(0, L.height, [&](int y) {
        for (int x = 0; x < L.width; ++x) {
            const std::optional<LatLon> at = latLonOfPixel(grid, L.width, L.height, x + 0.5, y + 0.5);
            if (!at) continue;  // off the Earth
            const LatLon ll = *at;
            double u = (ll.lonDeg - b[0]) / 360.0;
            u -= std::floor(u);  // the map's longitudes from its west edge, east
            const double mx = u * 360.0 / spanLon * mapW, my = (b[3] - ll.latDeg) / spanLat * mapH;
            if (!(mx >= 0 && mx < mapW && my >= 0 && my < mapH)) continue;
            const size_t o = size_t(y) * size_t(L.width) + size_t(x);
            L.mapX[o] = float(mx), L.mapY[o] = float(my);
        }
    });
    return L;
}

Image resampleSector(const Image& map, const SectorLookup& L, bool nearest) {
    Image out;
    out.width = L.width, out.height = L.height;
    resampleInto(map.width, map.height, map.pixels, map.valid, L, nearest, out.pixels, out.valid);
    out.conversion = map.conversion;
    return out;
}

PhysicalBand resampleSector(const PhysicalBand& map, const SectorLookup& L) {
    PhysicalBand out;
    out.width = L.width, out.height = L.height;
    out.units = map.units;
    resampleInto(map.width, map.height, map.values, map.valid, L, false, out.values, out.valid);
    return out;
}

}  // namespace nephele
