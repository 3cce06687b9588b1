#include "nephele/fit/heights.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include <fmt/format.h>

namespace nephele {

Image brightnessTemperatureC(const PhysicalBand& band, const std::string& name, const InfraredOptions& options) {
    std::optional<TemperatureUnit> unit = options.units;
    std::string u = band.units;
    std::transform(u.begin(), u.end(), u.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (!unit) {
        if (u == "k" || u == "kelvin" || u == "degk" || u == "deg_k") unit = TemperatureUnit::kelvin;
        else if (u == "c" || u == "degc" || u == "deg_c" || u == "celsius" || u == "degrees_c" || u == "degree_celsius")
            unit = TemperatureUnit::celsius;
    }
    if (!unit)
        throw fileError(name,
                        band.units.empty()
                            ? "states no temperature units: give --bt-units C or --bt-units K"
                            : fmt::format("units '{}' are not a temperature: give --bt-units C or K", band.units));
    Image t = makeImage(band.width, band.height, 0.0f);
    size_t valid = 0;
    for (size_t i = 0; i < band.values.size(); ++i) {
        t.valid[i] = band.valid[i];
        if (!band.valid[i]) continue;
        double c = *unit == TemperatureUnit::kelvin ? band.values[i] - 273.15 : band.values[i];
        if (c < -150 || c > 100) t.valid[i] = 0;  // no brightness temperature of the Earth
        else t.pixels[i] = float(c), ++valid;
    }
    if (valid == 0)
        throw fileError(
            name, "has no valid brightness temperature (all NaN, NoData, or outside -150..100 C; check --bt-units)");
    t.conversion = fmt::format("brightness temperature in {}", *unit == TemperatureUnit::kelvin ? "K" : "deg C");
    return t;
}

Image intensityFromTemperature(const Image& celsius, const InfraredOptions& o) {
    Image out = celsius;
    const double span = o.warmC - o.coldC;
    for (size_t i = 0; i < out.size(); ++i)
        out.pixels[i] = out.valid[i] ? float(std::clamp((o.warmC - celsius.pixels[i]) / span, 0.0, 1.0)) : 0.0f;
    out.conversion =
        fmt::format("infrared rule: I = ({:g} C - T) / ({:g} C - ({:g} C)), cold = bright", o.warmC, o.warmC, o.coldC);
    return out;
}

double surfaceTemperatureC(const Image& celsius, const InfraredOptions& o) {
    if (o.surfaceC) return *o.surfaceC;
    std::vector<float> v;
    for (size_t i = 0; i < celsius.size(); ++i)
        if (celsius.valid[i]) v.push_back(celsius.pixels[i]);
    if (v.empty()) throw Error("no valid temperature to take the surface temperature from");
    auto at = v.begin() + ptrdiff_t(double(v.size() - 1) * 0.98);
    std::nth_element(v.begin(), at, v.end());
    return *at;
}

Image cloudTopHeightsKm(const Image& celsius, double surfaceC, const InfraredOptions& o,
                        std::span<const float> tropopauseKmByRow) {
    if (!(o.lapseRateKPerKm > 0)) throw Error("--lapse-rate must be > 0");
    const bool capped = !tropopauseKmByRow.empty();
    if (capped && tropopauseKmByRow.size() != size_t(celsius.height))
        throw Error(fmt::format("{} tropopause heights for {} rows", tropopauseKmByRow.size(), celsius.height));
    Image z = celsius;
    float lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < z.size(); ++i) {
        double top = std::max(0.0, (surfaceC - celsius.pixels[i]) / o.lapseRateKPerKm);
        if (capped) {
            const float cap = tropopauseKmByRow[i / size_t(z.width)];
            top = std::min(top, double(cap));
            lo = std::min(lo, cap), hi = std::max(hi, cap);
        }
        z.pixels[i] = z.valid[i] ? float(top) : 0.0f;
    }
    std::string cap = !capped    ? "not capped"
                      : lo == hi ? fmt::format("capped at {:.1f} km", lo)
                                 : fmt::format("capped at the tropopause ({:.1f}-{:.1f} km)", lo, hi);
    z.conversion = fmt::format("cloud top = ({:.1f} C - T) / {:g} K/km, {}", surfaceC, o.lapseRateKPerKm, cap);
    return z;
}

double zonalTropopauseKm(double latDeg) {
    // |latitude| (degrees) -> km, read from Seidel and Randel (2006), Fig. 1, rounded to 0.5 km.
    static constexpr std::pair<double, double> table[] = {{0, 16.5},  {20, 16.5}, {25, 16.0}, {30, 14.5}, {35, 13.0},
                                                          {40, 12.0}, {50, 11.0}, {60, 10.0}, {70, 9.5},  {90, 9.0}};
    const double a = std::min(90.0, std::abs(latDeg));
    for (size_t k = 1; k < std::size(table); ++k)
        if (a <= table[k].first) {
            auto [x0, y0] = table[k - 1];
            auto [x1, y1] = table[k];
            return y0 + (y1 - y0) * (a - x0) / (x1 - x0);
        }
    return table[std::size(table) - 1].second;
}

std::vector<float> tropopauseByRow(const TropopauseOptions& o, std::span<const double> rowLatDeg, int height,
                                   std::string& source) {
    if (!o.cap) {
        source = "none (--no-tropopause-cap: Sect. 3.2 stacking unbounded)";
        return {};
    }
    if (o.km) {
        if (!(std::isfinite(*o.km) && *o.km > 0))
            throw Error(fmt::format("--tropopause-km must be a positive number, got {}", *o.km));
        source = fmt::format("--tropopause-km {:g}", *o.km);
        return std::vector<float>(size_t(std::max(0, height)), float(*o.km));
    }
    if (rowLatDeg.size() == size_t(height) && height > 0) {
        std::vector<float> rows(rowLatDeg.size());
        for (size_t y = 0; y < rows.size(); ++y) rows[y] = float(zonalTropopauseKm(rowLatDeg[y]));
        source = fmt::format("zonal mean at latitudes {:.1f} to {:.1f} (Seidel and Randel 2006)", rowLatDeg.front(),
                             rowLatDeg.back());
        return rows;
    }
    source = fmt::format("default {:g} km (no latitude in the image: give --tropopause-km)", kDefaultTropopauseKm);
    return std::vector<float>(size_t(std::max(0, height)), float(kDefaultTropopauseKm));
}

void placeAtCloudTops(CloudModel& model, const Image& topsKm) {
    const double px = model.pixelSizeKm;
    for (Metaball& m : model.metaballs) {
        int x = std::clamp(int(std::floor(m.center[0])), 0, topsKm.width - 1);
        int y = std::clamp(int(std::floor(m.center[1])), 0, topsKm.height - 1);
        double topPx = topsKm.at(x, y) / px;
        m.center[2] = float(std::max(0.0, topPx - double(model.verticalScale) * m.radius));
    }
}

}  // namespace nephele
