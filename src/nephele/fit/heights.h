// heights.h: cloud-top heights from infrared brightness temperature (beyond the paper, its
// future work 2): colder tops are higher, about 6.5 K per km in the standard atmosphere.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/io/image_io.h"

#include <optional>
#include <string>

namespace nephele {

enum class TemperatureUnit { celsius, kelvin };

struct InfraredOptions {
    std::optional<TemperatureUnit> units;  // --bt-units; default: from the file's metadata
    std::optional<double> surfaceC;        // --surface-temperature (deg C); default: warmest clear pixels
    double lapseRateKPerKm = 6.5;          // --lapse-rate
    double tropopauseKm = 16;              // --tropopause-km: the cap
    // The intensity to fit: I = (warmC - T) / (warmC - coldC), clamped to [0, 1]: cold = bright.
    double warmC = 40, coldC = -90;
};

// Brightness temperatures in deg C (valid mask kept) from a calibrated band. Units come from
// the metadata (K, kelvin, C, degC, celsius) or options.units; with neither it throws Error
// naming the file: no silent guess.
Image brightnessTemperatureC(const PhysicalBand& band, const std::string& name, const InfraredOptions& options);

// The fitted intensity of the infrared rule above.
Image intensityFromTemperature(const Image& celsius, const InfraredOptions& options);

// The surface temperature: options.surfaceC, else the 98th percentile of the valid pixels
// (the warmest clear ground or sea).
double surfaceTemperatureC(const Image& celsius, const InfraredOptions& options);

// Cloud-top height per pixel, km: z = (T_surface - T) / lapse rate, in [0, tropopause].
Image cloudTopHeightsKm(const Image& celsius, double surfaceC, const InfraredOptions& options);

// Moves each metaball so that its top (centre + vertical_scale R) is at the cloud top of the
// pixel under its centre (never below the ground).
void placeAtCloudTops(CloudModel& model, const Image& topsKm);

}  // namespace nephele
