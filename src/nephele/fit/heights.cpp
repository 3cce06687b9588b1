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

Image cloudTopHeightsKm(const Image& celsius, double surfaceC, const InfraredOptions& o) {
    if (!(o.lapseRateKPerKm > 0)) throw Error("--lapse-rate must be > 0");
    Image z = celsius;
    for (size_t i = 0; i < z.size(); ++i)
        z.pixels[i] = z.valid[i]
                          ? float(std::clamp((surfaceC - celsius.pixels[i]) / o.lapseRateKPerKm, 0.0, o.tropopauseKm))
                          : 0.0f;
    z.conversion = fmt::format("cloud top = ({:.1f} C - T) / {:g} K/km, capped at {:g} km", surfaceC, o.lapseRateKPerKm,
                               o.tropopauseKm);
    return z;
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
