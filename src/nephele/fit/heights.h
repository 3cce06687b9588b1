// heights.h: cloud-top heights from infrared brightness temperature (beyond the paper, its
// future work 2): colder tops are higher, about 6.5 K per km in the standard atmosphere.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/io/image_io.h"

#include <optional>
#include <span>
#include <string>
#include <vector>

namespace nephele {

enum class TemperatureUnit { celsius, kelvin };

struct InfraredOptions {
    std::optional<TemperatureUnit> units;  // --bt-units; default: from the file's metadata
    std::optional<double> surfaceC;        // --surface-temperature (deg C); default: warmest clear pixels
    double lapseRateKPerKm = 6.5;          // --lapse-rate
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

// Cloud-top height per pixel, km: z = (T_surface - T) / lapse rate, in [0, the tropopause of the
// pixel's row] (tropopauseKmByRow, one a row; empty: no cap).
Image cloudTopHeightsKm(const Image& celsius, double surfaceC, const InfraredOptions& options,
                        std::span<const float> tropopauseKmByRow);

// The cap on cloud tops (beyond the paper: Sect. 3.2 stacks without bound). Convection stops at
// the tropopause, where the air stops cooling with height; anvils spread there.
struct TropopauseOptions {
    std::optional<double> km;  // --tropopause-km: one height everywhere; default: by latitude
    bool cap = true;           // false (--no-tropopause-cap): the paper's unbounded stacking, IR tops uncapped
};

// Where the image says nothing of its latitude: the tropical tropopause, the highest one, so the
// cap never cuts a real cloud top (give --tropopause-km for mid-latitude or polar scenes).
inline constexpr double kDefaultTropopauseKm = 16.5;

// Annual zonal-mean height (km) of the lapse-rate tropopause at a latitude (degrees), linear
// between values read from the radiosonde climatology of Seidel and Randel (2006, J. Geophys.
// Res. 111, D21101, Fig. 1): 16.5 km from the equator to 20 degrees, the break of the
// subtropical jet between 25 and 40 degrees, 10 km at 60 and 9 km at the poles (docs/infrared.md).
// Within about 1 km of the zonal mean; the season and the weather move it by 1-2 km.
double zonalTropopauseKm(double latDeg);

// The cap of each row, km: options.km everywhere, else zonalTropopauseKm of rowLatDeg (one per
// row), else kDefaultTropopauseKm; empty when !options.cap. source says which, for the report.
std::vector<float> tropopauseByRow(const TropopauseOptions& options, std::span<const double> rowLatDeg, int height,
                                   std::string& source);

// Moves each metaball so that its top (centre + vertical_scale R) is at the cloud top of the
// pixel under its centre (never below the ground).
void placeAtCloudTops(CloudModel& model, const Image& topsKm);

}  // namespace nephele
