#include "nephele/fit/fit.h"

#include "nephele/io/background_file.h"
#include "nephele/io/png.h"

#include "nephele/core/geo.h"
#include "nephele/fit/background.h"
#include "nephele/fit/classify.h"
#include "nephele/fit/map_sector.h"
#include "nephele/fit/paper_fit.h"
#include "nephele/fit/refined_fit.h"
#include "nephele/fit/surface_grid.h"
#include "nephele/io/colour_table.h"
#include "nephele/io/georef.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "nephele/util/flag_check.h"
#include "nephele/util/limits.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <tuple>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

namespace nephele {

namespace fs = std::filesystem;

const char* toString(FitMethod method) {
    switch (method) {
        case FitMethod::paper:
            return "paper";
        case FitMethod::grid:
            return "grid";
        case FitMethod::refined:
            return "refined";
        case FitMethod::mp:
            return "mp";
    }
    return "?";
}

FitMethod parseFitMethod(const std::string& name) {
    for (FitMethod m : kFitMethods)
        if (name == toString(m)) return m;
    throw Error(fmt::format("unknown fit method '{}': expected paper, grid, refined or mp", name));
}

double minDensityStep(const FitOptions& options) {
    const double largestQ0 = 1.0 / (double(Synthesis{}.gain) * chordIntegral(0.0f, options.initialRadius));
    return largestQ0 / kMaxDensitySteps;
}

void checkDensityStep(const FitOptions& options) {
    if (!options.densityStep || (options.method != FitMethod::paper && options.method != FitMethod::grid)) return;
    const double w = *options.densityStep;
    if (!(std::isfinite(w) && w > 0)) throw Error(fmt::format("--density-step must be a positive number, got {}", w));
    const double least = minDensityStep(options);
    if (w < least)
        throw Error(fmt::format(
            "--density-step {:g} is too small: the search of Sect. 3.3 would take up to {:.3g} "
            "density steps a metaball (initial densities reach {:.4g}), over the limit of {}; "
            "give --density-step >= {:g}",
            w, least * kMaxDensitySteps / w, least * kMaxDensitySteps, kMaxDensitySteps, std::ceil(least * 1e7) / 1e7));
}

namespace {

// Only the refined and mp fits can start from given metaballs (--init, coherent sequences).
void checkStartMethod(const FitOptions& o) {
    if (o.start && o.method != FitMethod::refined && o.method != FitMethod::mp)
        throw UsageError(
            fmt::format("--init (a coherent fit) goes with --method refined or mp, not {}", toString(o.method)));
}

}  // namespace

void checkFitOptions(const FitOptions& o) {
    if (o.backgroundValue) checkFlagRange(*o.backgroundValue, 0, 1, "--background-value");
    if (o.threshold) checkFlagRange(*o.threshold, 0, 1, "--threshold");
    checkFlagPositive(o.tolerance, "--tolerance");
    checkFlagNonNegative(o.maxMetaballs, "--max-metaballs");
    checkFlagRange(o.maxRadius, 1, 4096, "--max-radius");
    if (o.densityStep) checkFlagPositive(*o.densityStep, "--density-step");
    if (o.baseHeight) checkFlagNonNegative(*o.baseHeight, "--base-height");
    if (o.verticalScale) checkFlagPositive(*o.verticalScale, "--vertical-scale");
    checkFlagRange(o.noise.amount, 0, 1, "--detail-noise");
    checkFlagRange(o.noise.scaleKm, 0, 1000, "--detail-noise-scale");
    checkStartMethod(o);
    try {
        checkDensityStep(o);
    } catch (const Error& e) {
        throw UsageError(e.what());
    }
}

void checkFitInputSpec(const FitInputSpec& s) {
    if (!s.ir.empty() && s.heights != HeightsMode::ir) throw UsageError("--ir goes with --heights ir");
    if (!s.projection.wraps() && s.projection.lonWestDeg != MapProjection{}.lonWestDeg)
        throw UsageError("--lon-west goes with --projection equirectangular");
    if (s.projection.wraps() && s.pixelSizeKm)
        throw UsageError("--pixel-size does not go with --projection equirectangular (the scale is 2 pi R / width)");
    if (s.pixelSizeKm) checkFlagPositive(*s.pixelSizeKm, "--pixel-size");
    checkFlagPositive(double(s.load.maxPixels), "--max-pixels");
    checkFlagRange(s.infrared.lapseRateKPerKm, 1, 20, "--lapse-rate");
    if (s.tropopause.km) checkFlagRange(*s.tropopause.km, 1, 30, "--tropopause-km");
    if (s.tropopause.km && !s.tropopause.cap)
        throw UsageError("--tropopause-km and --no-tropopause-cap exclude each other");
    checkFlagRange(s.projection.lonWestDeg, -360, 360, "--lon-west");
    checkFlagRange(s.colourTolerance, 0, 442, "--colour-tolerance");
    const bool geos = s.projection.isGeostationary();
    if (!geos && s.subLonDeg) throw UsageError("--sub-lon goes with --projection geostationary");
    if (!geos && s.disk) throw UsageError("--disk goes with --projection geostationary");
    if (!geos && s.sweep) throw UsageError("--sweep goes with --projection geostationary");
    if (!geos && s.mapBounds) throw UsageError("--map-bounds goes with --projection geostationary");
    if (s.mapBounds) {
        checkMapBounds(*s.mapBounds, "--map-bounds");
        if (s.disk) throw UsageError("--map-bounds and --disk exclude each other (the map's disk is the fixed grid's)");
        if (!s.subLonDeg)
            throw UsageError("--map-bounds needs --sub-lon (a map of the disk does not say where the satellite is)");
        if (!s.background.empty() && s.background != kBackgroundLocal)
            throw UsageError("--map-bounds takes --background local, not a file (it would be in the map's pixels)");
    }
    if (!s.surfaceMap.empty() && s.background != kBackgroundLocal)
        throw UsageError(
            "--surface-map goes with --background local (water and land find their clear-sky surface apart)");
    if (!s.surfaceMap.empty() && !s.projection.onSphere())
        throw UsageError(
            "--surface-map needs each pixel's latitude and longitude: fit a full disk with --projection geostationary "
            "or a whole-Earth map with --projection equirectangular");
    if (s.sweep && *s.sweep != "x" && *s.sweep != "y")
        throw UsageError(fmt::format("--sweep must be x or y, got '{}'", *s.sweep));
    if (!geos && s.projection.satHeightKm != kGeostationaryHeightKm)
        throw UsageError("--sat-height goes with --projection geostationary");
    if (geos && s.pixelSizeKm)
        throw UsageError(
            "--pixel-size does not go with --projection geostationary (the scale is the satellite's: its height x the "
            "scan angle of a pixel)");
    if (s.subLonDeg) checkFlagRange(*s.subLonDeg, -360, 360, "--sub-lon");
    checkFlagRange(s.projection.satHeightKm, 100, 1e6, "--sat-height");
    if (s.disk &&
        !((*s.disk)[2] >= 1 && (*s.disk)[2] < 1e6 && std::isfinite((*s.disk)[0]) && std::isfinite((*s.disk)[1])))
        throw UsageError(fmt::format("--disk must be CX,CY,R in pixels with R >= 1, got {},{},{}", (*s.disk)[0],
                                     (*s.disk)[1], (*s.disk)[2]));
}

namespace {

void refuseAutoBackground(const FitInputSpec& spec) {
    if (spec.background == kBackgroundAuto)
        throw UsageError(
            "--background auto composites the images of a sequence (nephele animate IMAGE... --background auto); "
            "one image needs --background FILE, --background-value V or the default");
}

}  // namespace

namespace {

// A colour-enhanced image through its table: the values as a calibrated band (an infrared
// table: brightness temperatures) or, for any other quantity, intensities over the table's range.
struct ColourValues {
    std::optional<PhysicalBand> band;
    Image intensity;
    ColourInversion inversion;
    std::string table;
};

ColourValues invertColourImage(const FitInputSpec& spec) {
    const ColourTable table = loadColourTable(spec.colourTable);
    ColourValues out;
    out.table = table.name;
    out.inversion = invertColourTable(loadImageChannels(spec.image, spec.load), table, spec.colourTolerance);
    const ColourInversion& inv = out.inversion;
    if (double(inv.farPixels) > kMaxFarColourFraction * double(inv.validPixels))
        throw fileError(
            spec.image,
            fmt::format("{} of its {} pixels ({:.1f} %) are farther than {} (8-bit RGB distance) from "
                        "every colour of the colour table {} (mean distance {:.1f}, at most {} % may be): "
                        "is it the image's table? (--colour-tolerance)",
                        inv.farPixels, inv.validPixels, 100.0 * double(inv.farPixels) / double(inv.validPixels),
                        spec.colourTolerance, table.name, inv.meanDistance, 100 * kMaxFarColourFraction));
    if (inv.farPixels > 0)
        spdlog::warn("{}: {} pixels are farther than {} from every colour of {} (overlays?): masked", spec.image,
                     inv.farPixels, spec.colourTolerance, table.name);
    const Image& v = inv.values;
    if (!table.units.empty()) {
        PhysicalBand band;
        band.width = v.width;
        band.height = v.height;
        band.values.assign(v.pixels.begin(), v.pixels.end());
        band.valid = v.valid;
        band.units = table.units;
        band.geo = v.geo;
        out.band = std::move(band);
        return out;
    }
    const auto [lo, hi] = std::minmax_element(table.values.begin(), table.values.end());
    out.intensity = v;
    for (float& p : out.intensity.pixels) p = *hi > *lo ? std::clamp((p - *lo) / (*hi - *lo), 0.0f, 1.0f) : 0.0f;
    out.intensity.conversion = fmt::format("{}, mapped linearly from {} .. {} to 0 .. 1", v.conversion, *lo, *hi);
    return out;
}

// The disk of a geostationary image from its valid pixels (alpha, NoData), or, where every
// pixel is valid, from those brighter than black space: centre and radius of their bounding box.
std::array<double, 3> findDisk(const Image& target, const std::string& name) {
    const bool allValid = target.validCount() == target.size();
    int x0 = target.width, x1 = -1, y0 = target.height, y1 = -1;
    for (int y = 0; y < target.height; ++y)
        for (int x = 0; x < target.width; ++x) {
            const size_t i = size_t(y) * size_t(target.width) + size_t(x);
            if (!target.valid[i] || (allValid && !(target.pixels[i] > 1.5f / 255.0f))) continue;
            x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
        }
    if (x1 < 0) throw fileError(name, "has no pixel on the Earth's disk (all masked or black): give --disk CX,CY,R");
    const std::array<double, 3> disk{0.5 * (x0 + x1 + 1), 0.5 * (y0 + y1 + 1),
                                     0.5 * std::max(x1 - x0 + 1, y1 - y0 + 1)};
    if (allValid && x0 == 0 && y0 == 0 && x1 == target.width - 1 && y1 == target.height - 1)
        throw fileError(
            name, "has no alpha, NoData or black space around the Earth's disk to find it by: give --disk CX,CY,R");
    return disk;
}

MapProjection geostationaryFrame(const FitInputSpec& spec, Image& target) {
    MapProjection g = spec.projection;
    if (!spec.subLonDeg)
        throw UsageError(
            fmt::format("{}: the file does not say where the satellite is: give --sub-lon DEG (the "
                        "sub-satellite longitude; MTG-I1 0, GOES-East -75.2, Himawari 140.7)",
                        spec.image));
    g.subLonDeg = *spec.subLonDeg;
    g.sweepX = spec.sweep == "x";
    const std::array<double, 3> disk = spec.disk ? *spec.disk : findDisk(target, spec.image);
    g.diskCx = disk[0], g.diskCy = disk[1], g.diskRadiusPx = disk[2];
    // A satellite's own view is a disk: valid pixels well beyond the circle are another
    // projection (GeoIPS's "static" sectors are equidistant-cylindrical maps of the disk).
    size_t outside = 0, valid = 0;
    for (int y = 0; y < target.height; ++y)
        for (int x = 0; x < target.width; ++x) {
            const size_t i = size_t(y) * size_t(target.width) + size_t(x);
            if (!target.valid[i]) continue;
            ++valid;
            if (std::hypot(x + 0.5 - g.diskCx, y + 0.5 - g.diskCy) > g.diskRadiusPx + 1) {
                ++outside;
                target.valid[i] = 0;  // off the Earth
            }
        }
    if (!spec.disk && double(outside) > 0.02 * double(valid))
        throw fileError(
            spec.image,
            fmt::format("is not a satellite's own full disk: {} of its {} valid pixels ({:.1f} %) lie "
                        "outside the circle of their extent (centre {:.1f},{:.1f}, radius {:.1f} px); a "
                        "map of the disk (such as an equidistant-cylindrical sector) is another projection",
                        outside, valid, 100.0 * double(outside) / double(valid), g.diskCx, g.diskCy, g.diskRadiusPx));
    return g;
}

}  // namespace

FitInputs loadFitInputs(const FitInputSpec& given) {
    refuseAutoBackground(given);
    // A full disk: the satellite and the disk from the file where it says (the flags win).
    FitInputSpec spec = given;
    if (spec.projection.isGeostationary())
        if (const auto v = geostationaryFromFile(spec.image)) {
            // What the file does not state (GDAL would default it) must come from a flag.
            const bool heightGiven = spec.projection.satHeightKm != kGeostationaryHeightKm;
            for (const auto& [missing, stated, flag] : {std::tuple{&v->noSubLon, bool(spec.subLonDeg), "--sub-lon DEG"},
                                                        std::tuple{&v->noHeight, heightGiven, "--sat-height KM"},
                                                        std::tuple{&v->noSweep, bool(spec.sweep), "--sweep x|y"}})
                if (!missing->empty() && !stated)
                    throw UsageError(fmt::format("{}: {}: give {}", spec.image, *missing, flag));
            if (!spec.subLonDeg) spec.subLonDeg = v->subLonDeg;
            if (!heightGiven) spec.projection.satHeightKm = v->satHeightKm;
            // The limb's scan angle at the satellite's height (the flag's, where given).
            const double limb = geoLimbScanAngle(spec.projection.satHeightKm);
            if (!spec.disk) spec.disk = std::array<double, 3>{v->diskCx, v->diskCy, limb / v->scanAnglePerPixel};
            if (!spec.sweep) spec.sweep = v->sweepX ? "x" : "y";
            spdlog::info("{}: {}", spec.image, v->source);
        }
    std::optional<PhysicalBand> band;
    Image target;
    std::optional<ColourValues> colours;
    if (!spec.colourTable.empty()) {
        colours = invertColourImage(spec);
        if (colours->band && spec.heights == HeightsMode::ir && spec.ir.empty()) {
            band = colours->band;  // fitted by the infrared rule below, as a calibrated IR file
        } else if (colours->band) {
            InfraredOptions o = spec.infrared;
            target = intensityFromTemperature(brightnessTemperatureC(*colours->band, spec.image, o), o);
            target.geo = colours->band->geo;
            target.conversion = fmt::format("colour table {} inverted to brightness temperature; {}", colours->table,
                                            target.conversion);
        } else {
            target = colours->intensity;
        }
        if (spec.heights == HeightsMode::ir && !spec.ir.empty()) band = loadPhysicalBand(spec.ir, spec.load);
        if (spec.heights == HeightsMode::ir && !band)
            throw UsageError(
                fmt::format("--heights ir with --colour-table {} needs a table of brightness "
                            "temperatures (# units: C or K) or --ir FILE",
                            spec.colourTable));
    } else {
        if (spec.heights == HeightsMode::ir) band = loadPhysicalBand(spec.ir.empty() ? spec.image : spec.ir, spec.load);
        if (!(spec.heights == HeightsMode::ir && spec.ir.empty())) target = loadImage(spec.image, spec.load);
    }
    std::optional<Image> mask;
    if (!spec.mask.empty()) mask = loadImage(spec.mask, spec.load);
    // The rows' latitudes (for the tropopause): the image's georeferencing, else the IR file's.
    const int H = band && spec.ir.empty() ? band->height : target.height;
    std::vector<double> rowLat;
    for (const std::string* name : {&spec.image, &spec.ir})
        if (rowLat.size() != size_t(H) && !name->empty() && !spec.projection.wraps()) rowLat = imageRowLatitudes(*name);
    FitInputs in = fitInputsFromImages(std::move(target), std::move(band), std::move(mask), spec, rowLat);
    if (colours) {
        in.colourTable = colours->table;
        in.colourFarPixels = colours->inversion.farPixels;
        in.colourMeanDistance = colours->inversion.meanDistance;
        in.colourMaxDistance = colours->inversion.maxDistance;
    }
    return in;
}

FitInputs fitInputsFromImages(Image target, std::optional<PhysicalBand> temperatureBand, std::optional<Image> mask,
                              const FitInputSpec& given, std::span<const double> rowLatDeg) {
    refuseAutoBackground(given);
    FitInputSpec spec = given;
    std::string sectorNote;
    if (spec.mapBounds) {
        // A map of the disk: back into the satellite's fixed grid, where it is fitted as a disk.
        checkFitInputSpec(spec);
        const bool useBand = temperatureBand && spec.heights == HeightsMode::ir && spec.ir.empty();
        const int mapW = useBand ? temperatureBand->width : target.width;
        const int mapH = useBand ? temperatureBand->height : target.height;
        if (mapW < 2 || mapH < 2) throw fileError(spec.image, "is too small to be a map of a disk");
        MapProjection base = spec.projection;
        base.subLonDeg = *spec.subLonDeg;
        base.sweepX = spec.sweep == "x";
        const MapProjection grid = fixedGridForMap(base, mapW, *spec.mapBounds);
        const SectorLookup lookup = sectorLookup(grid, mapW, mapH, *spec.mapBounds);
        auto sameSize = [&](int w, int h, const std::string& name) {
            if (w != mapW || h != mapH)
                throw fileError(name, fmt::format("is {}x{} pixels but {} is {}x{}", w, h, spec.image, mapW, mapH));
        };
        if (target.width > 0) {
            sameSize(target.width, target.height, spec.image);
            target = resampleSector(target, lookup);
        }
        if (temperatureBand) {
            sameSize(temperatureBand->width, temperatureBand->height, spec.ir.empty() ? spec.image : spec.ir);
            temperatureBand = resampleSector(*temperatureBand, lookup);
        }
        if (mask) {
            sameSize(mask->width, mask->height, spec.mask);
            mask = resampleSector(*mask, lookup, true);
        }
        spec.disk = std::array<double, 3>{grid.diskCx, grid.diskCy, grid.diskRadiusPx};
        sectorNote = fmt::format("; resampled from the map of {},{},{},{} ({}x{} px) into the fixed grid ({}x{} px)",
                                 (*spec.mapBounds)[0], (*spec.mapBounds)[1], (*spec.mapBounds)[2], (*spec.mapBounds)[3],
                                 mapW, mapH, lookup.width, lookup.height);
    }
    FitInputs in;
    in.imageName = spec.image;
    std::optional<Image> temperatures;
    GeoInfo irGeo;
    const std::string& irName = spec.ir.empty() ? spec.image : spec.ir;
    if (spec.heights == HeightsMode::ir) {
        if (!temperatureBand) throw Error(fmt::format("{}: no brightness temperatures given", irName));
        irGeo = temperatureBand->geo;
        temperatures = brightnessTemperatureC(*temperatureBand, irName, spec.infrared);
    }
    if (spec.heights == HeightsMode::ir && spec.ir.empty()) {
        in.target = intensityFromTemperature(*temperatures, spec.infrared);
        in.target.geo = irGeo;  // the image is the IR band itself
    } else {
        in.target = std::move(target);
    }
    // A full disk: the satellite and its disk, the pixels off the Earth masked.
    const int H = in.target.height;
    std::vector<double> rowLat;
    if (spec.projection.isGeostationary()) {
        in.projection = geostationaryFrame(spec, in.target);
        for (int y = 0; y < H; ++y) {
            const double yc = std::clamp(y + 0.5, in.projection.diskCy - 0.999 * in.projection.diskRadiusPx,
                                         in.projection.diskCy + 0.999 * in.projection.diskRadiusPx);
            const std::optional<LatLon> at = latLonOfPixel(in.projection, in.target.width, H, in.projection.diskCx, yc);
            rowLat.push_back(at ? at->latDeg : 0.0);
        }
    }
    // The tropopause by row: a whole-Earth map's latitudes, else the rows' (the file's or the
    // caller's), else a constant.
    if (spec.projection.isGeostationary()) {
    } else if (spec.projection.wraps()) {
        for (int y = 0; y < H; ++y) rowLat.push_back(90.0 - 180.0 * (y + 0.5) / H);
    } else if (rowLatDeg.size() == size_t(H)) {
        rowLat.assign(rowLatDeg.begin(), rowLatDeg.end());
    }
    in.tropopauseKm = tropopauseByRow(spec.tropopause, rowLat, H, in.tropopauseSource);
    if (temperatures) {
        if (temperatures->width != in.target.width || temperatures->height != in.target.height)
            throw fileError(spec.ir, fmt::format("is {}x{} pixels but {} is {}x{}", temperatures->width,
                                                 temperatures->height, spec.image, in.target.width, in.target.height));
        in.surfaceTemperatureC = surfaceTemperatureC(*temperatures, spec.infrared);
        in.cloudTopsKm = cloudTopHeightsKm(*temperatures, in.surfaceTemperatureC, spec.infrared, in.tropopauseKm);
    }
    if (mask) {
        in.maskName = spec.mask;
        applyMask(in.target, *mask, spec.mask);
    }
    if (spec.background == kBackgroundLocal) {
        LocalBackgroundOptions local;
        std::vector<uint8_t> water;
        if (!spec.surfaceMap.empty()) {
            const std::array<Image, 3> map = loadImageChannels(spec.surfaceMap, spec.load);
            const bool geos = spec.projection.isGeostationary();  // in.projection holds the disk's frame
            try {
                water =
                    waterFromSurfaceMap(map, geos ? in.projection : spec.projection, in.target.width, in.target.height);
            } catch (const Error& e) {
                throw fileError(spec.surfaceMap, e.what());
            }
            local.water = &water;
            // The map's coasts are uncertain by its pixel: that many of the image's pixels, at least 2.
            const double imageKm = geos ? geoPixelSizeKm(in.projection) : mapPixelSizeKm(in.target.width);
            local.coastPixels = std::max(kCoastPixels, int(std::ceil(mapPixelSizeKm(map[0].width) / imageKm)));
        }
        in.background = localBackground(in.target, local);
        in.backgroundName = spec.surfaceMap.empty()
                                ? "local (the image's clear-sky surface around each pixel)"
                                : fmt::format(
                                      "local (the image's clear-sky surface around each pixel, water and land "
                                      "apart by {})",
                                      spec.surfaceMap);
    } else if (!spec.background.empty()) {
        in.backgroundName = spec.background;
        LoadOptions bgLoad = spec.load;
        bgLoad.resampleTo = std::pair{in.target.width, in.target.height};
        Image bg = loadImage(spec.background, bgLoad);
        // The model stores Ib as a 16-bit PNG: fit against exactly the values a reader gets.
        for (float& v : bg.pixels) v = quantize16(v);
        in.background = std::move(bg);
    }
    if (spec.pixelSizeKm) {
        if (!(*spec.pixelSizeKm > 0)) throw Error(fmt::format("--pixel-size must be > 0, got {}", *spec.pixelSizeKm));
        in.pixelSizeKm = *spec.pixelSizeKm;
        in.pixelSizeSource = "--pixel-size";
    } else if (in.target.geo.pixelSizeKm) {
        in.pixelSizeKm = *in.target.geo.pixelSizeKm;
        in.pixelSizeSource = in.target.geo.source;
    } else {
        in.pixelSizeKm = kDefaultPixelSizeKm;
        in.pixelSizeSource =
            fmt::format("default ({} km; the file has no georeferencing: give --pixel-size)", kDefaultPixelSizeKm);
    }
    if (!spec.projection.isGeostationary()) in.projection = spec.projection;
    if (spec.projection.isGeostationary()) {
        in.pixelSizeKm = geoPixelSizeKm(in.projection);
        in.pixelSizeSource = fmt::format(
            "geostationary disk (satellite {} km above {} E, disk radius {:.1f} px): the pixel at the sub-satellite "
            "point{}",
            in.projection.satHeightKm, in.projection.subLonDeg, in.projection.diskRadiusPx, sectorNote);
    }
    if (spec.projection.wraps()) {
        if (std::abs(in.target.width - 2 * in.target.height) > 1)
            throw fileError(
                spec.image,
                fmt::format("is {}x{} pixels; an equirectangular whole-Earth map is 2:1 (360 x 180 degrees)",
                            in.target.width, in.target.height));
        if (spec.pixelSizeKm)
            throw Error("--pixel-size does not go with --projection equirectangular (the scale is 2 pi R / width)");
        in.pixelSizeKm = mapPixelSizeKm(in.target.width);
        in.pixelSizeSource = "equirectangular whole-Earth map (2 pi x 6371 km / width)";
    }
    return in;
}

namespace {

// The detail field of the final model (options.detail), and the error of the whole model.
void addDetail(FitResult& r, const Image& target, std::span<const float> background, DetailMode mode) {
    r.model.detail = {};
    r.detailStats = {};
    r.detailError = r.error;
    if (mode == DetailMode::none) return;
    std::vector<float> base(background.size());
    for (size_t i = 0; i < base.size(); ++i) base[i] = r.model.synthesis.kappa1 * background[i];
    DetailField d = fitDetail(target, base, r.synthesized, &r.detailStats);
    // A field of ones changes nothing: the model stays version 1.
    if (std::all_of(d.factor.begin(), d.factor.end(), [](float v) { return v == 1.0f; })) return;
    r.model.detail = std::move(d);
    r.detailError = measureError(target, synthesizeWithDetail(r.model, background));
}

FitResult fitWrapped(const FitInputs& inputs, const FitOptions& options) {
    const int W = inputs.target.width;
    // Wide enough for the largest footprint and a Gauss-Newton move of the centre.
    const int pad = std::min(W, int(std::ceil(options.maxRadius)) + 6);
    FitInputs padded;
    padded.target = wrapColumns(inputs.target, pad);
    if (inputs.background) padded.background = wrapColumns(*inputs.background, pad);
    if (inputs.cloudTopsKm) padded.cloudTopsKm = wrapColumns(*inputs.cloudTopsKm, pad);
    padded.imageName = inputs.imageName;
    padded.pixelSizeKm = inputs.pixelSizeKm;
    padded.tropopauseKm = inputs.tropopauseKm;  // rows are not padded
    FitOptions o = options;
    o.maxMetaballs = int(std::lround(double(options.maxMetaballs) * double(W + 2 * pad) / double(W)));
    o.detail = DetailMode::none;  // fitted below, on the map itself
    if (o.start)
        for (Metaball& b : o.start->metaballs) b.center[0] += float(pad);
    FitResult r = fitMetaballs(padded, o);  // the same pixel size and R*: the same default heights

    // Back to the map: the metaballs centred on it, in their order.
    CloudModel& m = r.model;
    std::vector<Metaball> kept;
    for (Metaball b : m.metaballs) {
        b.center[0] -= float(pad);
        if (b.center[0] >= 0 && b.center[0] < float(W)) kept.push_back(b);
    }
    r.deletedMetaballs += int(m.metaballs.size() - kept.size());
    m.metaballs = std::move(kept);
    if (options.start) {
        const uint32_t next = options.start->nextId;
        r.carriedMetaballs = int(std::count_if(m.metaballs.begin(), m.metaballs.end(),
                                               [&](const Metaball& b) { return b.id != 0 && b.id < next; }));
    }
    m.width = W;
    m.projection = inputs.projection;
    std::vector<float> background =
        inputs.background ? inputs.background->pixels
                          : std::vector<float>(inputs.target.size(), m.synthesis.backgroundValue.value_or(0.0f));
    r.synthesized = synthesize(m, background);
    r.error = measureError(inputs.target, r.synthesized);
    addDetail(r, inputs.target, background, options.detail);
    r.model.noise = options.noise;
    r.validPixels = inputs.target.validCount();
    const std::vector<uint8_t> cloud = classifyClouds(inputs.target, r.threshold);
    r.cloudPixels = size_t(std::count(cloud.begin(), cloud.end(), uint8_t(1)));
    return r;
}

}  // namespace

FitResult fitMetaballs(const FitInputs& inputs, const FitOptions& requested) {
    const auto start = std::chrono::steady_clock::now();
    if (inputs.projection.wraps()) {
        FitResult r = fitWrapped(inputs, requested);
        r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return r;
    }
    checkDensityStep(requested);
    checkStartMethod(requested);
    FitOptions options = requested;
    if (!options.baseHeight) options.baseHeight = float(kDefaultBaseKm / inputs.pixelSizeKm);
    if (!options.verticalScale)
        options.verticalScale =
            float(std::min(1.0, kDefaultMaxHalfThicknessKm / (options.maxRadius * inputs.pixelSizeKm)));
    const Image& target = inputs.target;
    // Measured peak: 29 bytes a pixel at 5500 x 5500 with 402,850 metaballs (README); with margin.
    requireMemory(fmt::format("fitting {} ({} x {} pixels, up to {} metaballs)", inputs.imageName, target.width,
                              target.height, options.maxMetaballs),
                  uint64_t(target.size()) * 36 + uint64_t(std::max(0, options.maxMetaballs)) * 256);
    FitResult result;
    result.validPixels = target.validCount();

    // Step 1: classify cloud and background.
    result.thresholdEstimated = !options.threshold;
    const ClearSky clear = estimateClearSky(target);
    result.threshold = options.threshold ? *options.threshold : clear.threshold;
    std::vector<uint8_t> cloud = classifyClouds(target, result.threshold);
    result.cloudPixels = size_t(std::count(cloud.begin(), cloud.end(), uint8_t(1)));

    // The background Ib: the given image, the given constant, or the clear-sky peak (ClearSky).
    CloudModel& model = result.model;
    model.width = target.width;
    model.height = target.height;
    model.pixelSizeKm = inputs.pixelSizeKm;
    model.projection = inputs.projection;  // planar, or a geostationary disk (fitted in its pixels)
    model.baseHeight = *options.baseHeight;
    model.verticalScale = *options.verticalScale;
    model.source = {inputs.imageName, toString(options.method), result.threshold};
    std::vector<float> background;
    if (inputs.background) {
        background = inputs.background->pixels;
    } else {
        result.backgroundEstimated = !options.backgroundValue;
        float value = options.backgroundValue ? *options.backgroundValue : clear.mode;
        result.backgroundValue = value;
        model.synthesis.backgroundValue = value;
        background.assign(target.size(), value);
    }
    std::vector<float> base(background.size());
    for (size_t i = 0; i < base.size(); ++i) base[i] = model.synthesis.kappa1 * background[i];

    if (result.cloudPixels == 0)
        spdlog::warn("{}: no pixel is brighter than the threshold {:.4f}; the model has no metaballs", inputs.imageName,
                     result.threshold);
    // A fill of one value (a frame, no-data, space of one colour) that the defaults take for the
    // clear sky, with much of the image darker than it: clouds only add to the clear sky, so that
    // part cannot be fitted and the model is garbage (a disk whose corners are white: 8 dB). All
    // three together: a fill of one value at the clear sky, 20% of the valid pixels or more, and
    // 10% or more below the clear sky's floor. (Fills at the dark end, such as black space or a
    // calm sea, are a right clear sky; real cloud images hold at most 15% in one value.)
    if (result.thresholdEstimated || result.backgroundEstimated) {
        std::vector<uint32_t> counts(65536, 0);
        size_t darker = 0;
        for (size_t i = 0; i < target.size(); ++i) {
            if (!target.valid[i]) continue;
            const float x = target.pixels[i], v = std::isfinite(x) ? std::clamp(x, 0.0f, 1.0f) : 0.0f;
            ++counts[size_t(std::lround(v * 65535.0f))];
            darker += v < clear.floor;
        }
        const auto top = std::max_element(counts.begin(), counts.end());
        const float fill = float(top - counts.begin()) / 65535.0f;
        const double valid = double(result.validPixels);
        if (valid > 0 && double(*top) >= 0.2 * valid && double(darker) >= 0.1 * valid &&
            std::abs(fill - clear.mode) <= 2.0f / 255.0f)
            spdlog::warn(
                "{}: {:.0f}% of the valid pixels have one value, {:.3f}, which the defaults take for the clear "
                "sky, and {:.0f}% are darker than it; clouds only add to the clear sky, so those cannot be "
                "fitted. A frame, no-data fill or space of one colour? Mask it (--mask, or transparent pixels), "
                "or give --threshold and --background-value",
                inputs.imageName, 100.0 * double(*top) / valid, fill, 100.0 * double(darker) / valid);
    }
    // Sect. 3.2 stacking, bounded: tops at most at the tropopause of their row.
    std::vector<float> capPx(inputs.tropopauseKm.size());
    if (!capPx.empty() && capPx.size() != size_t(target.height))
        throw Error(fmt::format("{} tropopause heights for {} rows", capPx.size(), target.height));
    for (size_t y = 0; y < capPx.size(); ++y) capPx[y] = float(inputs.tropopauseKm[y] / inputs.pixelSizeKm);
    GreedyOutcome fitted;
    switch (options.method) {
        case FitMethod::paper:
        case FitMethod::grid:
            fitted = fitPaper(target, base, cloud, model.synthesis.gain, options, capPx);
            break;
        case FitMethod::refined:
            fitted = fitRefined(target, base, cloud, model.synthesis.gain, options, {}, capPx);
            break;
        case FitMethod::mp:
            fitted = fitRefined(target, base, cloud, model.synthesis.gain, options, {false, false, 1}, capPx);
            break;
    }
    model.metaballs = std::move(fitted.metaballs);
    result.deletedMetaballs = fitted.deleted;
    // A coherent fit: the metaballs carried over keep their ids; new ones get the next ids.
    if (options.start) {
        result.startMetaballs = int(options.start->metaballs.size());
        uint32_t next = options.start->nextId;
        for (Metaball& m : model.metaballs) {
            if (m.id != 0) ++result.carriedMetaballs;
            else m.id = next++;
        }
    }
    // Gauss-Newton moved centres and grew radii after placement: bound the final tops again.
    for (Metaball& m : model.metaballs)
        m.center[2] = cappedCentreHeight(m.center[2], m.center[0], m.center[1], m.radius, model.verticalScale, capPx);
    // IR: every final metaball (moved, refilled) at the cloud top of the pixel under its centre.
    if (inputs.cloudTopsKm) placeAtCloudTops(model, *inputs.cloudTopsKm);
    // No metaball alone brighter than intensity 1 at its centre: one hanging over masked pixels
    // (a label bar, the image's edge) is constrained only by the rim of its footprint, and the
    // refit can give it any density there (the demo had one 22 times too bright, a glowing blob in
    // every render). Eq. 6 below is measured with the bounded densities.
    for (Metaball& m : model.metaballs)
        m.density = std::min(m.density, 1.0f / (model.synthesis.gain * chordIntegral(0.0f, m.radius)));

    // Measure on Eq. 6 rebuilt from the model, as any reader of the model file would.
    result.synthesized = synthesize(model, background);
    result.error = measureError(target, result.synthesized);
    addDetail(result, target, background, options.detail);
    result.model.noise = options.noise;
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

std::vector<double> topHeightPercentilesKm(const CloudModel& model, std::span<const double> ps) {
    std::vector<double> tops;
    for (const Metaball& m : model.metaballs)
        tops.push_back((double(m.center[2]) + double(model.verticalScale) * m.radius) * model.pixelSizeKm);
    std::sort(tops.begin(), tops.end());
    std::vector<double> out;
    for (double p : ps) {
        if (tops.empty()) {
            out.push_back(0);
            continue;
        }
        // Nearest rank: the smallest top with at least p% of the tops at or below it.
        size_t rank = size_t(std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * double(tops.size())));
        out.push_back(tops[std::clamp(rank, size_t(1), tops.size()) - 1]);
    }
    return out;
}

nlohmann::json fitReport(const FitResult& r, const FitInputs& in) {
    nlohmann::json background;
    if (r.backgroundValue) background = {{"value", *r.backgroundValue}, {"estimated", r.backgroundEstimated}};
    else background = {{"image", r.model.synthesis.backgroundImage}, {"source", in.backgroundName}};
    nlohmann::json heights = in.cloudTopsKm ? nlohmann::json{{"mode", "ir"},
                                                             {"surface_temperature_c", in.surfaceTemperatureC},
                                                             {"rule", in.cloudTopsKm->conversion}}
                                            : nlohmann::json{{"mode", "base"}, {"base_height_px", r.model.baseHeight}};
    heights["tropopause"] = in.tropopauseSource;
    if (!in.tropopauseKm.empty())
        heights["tropopause_km"] = {
            {"min", *std::min_element(in.tropopauseKm.begin(), in.tropopauseKm.end())},
            {"max", *std::max_element(in.tropopauseKm.begin(), in.tropopauseKm.end())},
        };
    static constexpr double ps[] = {50, 90, 99, 100};
    const std::vector<double> tops = topHeightPercentilesKm(r.model, ps);
    heights["tops_km"] = {{"p50", tops[0]}, {"p90", tops[1]}, {"p99", tops[2]}, {"max", tops[3]}};
    nlohmann::json report = {
        {"image", in.imageName},
        {"mask", in.maskName},
        {"width", r.model.width},
        {"height", r.model.height},
        {"metaballs", r.model.metaballs.size()},
        {"mse", r.error.mse},
        {"psnr_db", r.error.psnrDb},
        {"seconds", r.seconds},
        {"method", r.model.source.method},
        {"threshold", r.threshold},
        {"threshold_estimated", r.thresholdEstimated},
        {"background", background},
        {"pixels_counted", r.error.pixels},
        {"pixels_masked", r.model.width * size_t(r.model.height) - r.validPixels},
        {"cloud_pixels", r.cloudPixels},
        {"deleted_metaballs", r.deletedMetaballs},
        {"pixel_size_km", r.model.pixelSizeKm},
        {"pixel_size_source", in.pixelSizeSource},
        {"conversion", in.target.conversion},
        {"heights", heights},
        {"colour_table", in.colourTable.empty() ? nlohmann::json()
                                                : nlohmann::json{{"table", in.colourTable},
                                                                 {"far_pixels", in.colourFarPixels},
                                                                 {"mean_distance_rgb", in.colourMeanDistance},
                                                                 {"max_distance_rgb", in.colourMaxDistance}}},
        {"detail",
         {
             {"mode", r.model.detail.empty() ? "none" : "residual"},
             {"mse", r.detailError.mse},
             {"psnr_db", r.detailError.psnrDb},
             {"covered_pixels", r.detailStats.covered},
             {"clamped_pixels", r.detailStats.clamped},
             {"uncovered_pixels", r.detailStats.uncovered},
             {"max_factor", kDetailMaxFactor},
         }},
        {"model_version", modelVersion(r.model)},
    };
    if (r.startMetaballs >= 0)
        report["start"] = {{"metaballs", r.startMetaballs},
                           {"carried", r.carriedMetaballs},
                           {"new", int(r.model.metaballs.size()) - r.carriedMetaballs}};
    return report;
}

std::vector<uint8_t> residualRgb(const Image& target, std::span<const float> synthesized, float scale) {
    std::vector<uint8_t> rgb(target.size() * 3);
    for (size_t i = 0; i < target.size(); ++i) {
        uint8_t* p = &rgb[3 * i];
        if (!target.valid[i]) {
            p[0] = p[1] = p[2] = 40;
            continue;
        }
        float t = std::clamp((target.pixels[i] - synthesized[i]) / scale, -1.0f, 1.0f);
        // White at zero, red for positive (under-fit), blue for negative (over-fit).
        uint8_t fade = uint8_t(std::lround(255.0f * (1.0f - std::abs(t))));
        p[0] = t >= 0 ? 255 : fade;
        p[1] = fade;
        p[2] = t <= 0 ? 255 : fade;
    }
    return rgb;
}

std::string sequenceModelPath(const std::string& outDir, const std::string& image) {
    return (fs::path(outDir) / (fs::path(fileOfImageName(image)).stem().string() + ".model.json")).string();
}

bool isModelFile(const std::string& input) { return hasExtension(input, ".json"); }

std::string sequenceCompositeName(const std::vector<std::string>& inputs) {
    const size_t images =
        size_t(std::count_if(inputs.begin(), inputs.end(), [](const std::string& in) { return !isModelFile(in); }));
    return fmt::format("auto (the 10th percentile of {} images)", images);
}

Image sequenceComposite(const std::vector<std::string>& inputs, const FitInputSpec& spec,
                        std::vector<std::optional<FitInputs>>* loaded) {
    FitInputSpec each = spec;
    each.background.clear();
    std::vector<Image> images;
    std::vector<std::string> names;
    if (loaded) loaded->assign(inputs.size(), std::nullopt);
    for (size_t k = 0; k < inputs.size(); ++k) {
        if (isModelFile(inputs[k])) continue;
        FitInputSpec s = each;
        s.image = inputs[k];
        FitInputs in = loadFitInputs(s);
        images.push_back(in.target);
        names.push_back(inputs[k]);
        if (loaded) (*loaded)[k] = std::move(in);
    }
    if (images.size() < 2)
        throw UsageError(
            fmt::format("--background auto composites the sequence's images; it needs at least two "
                        "images to fit, got {}",
                        images.size()));
    Image composite = compositeBackground(images, names);
    const float threshold = estimateClearSky(images[0]).threshold;
    size_t cloudy = 0, valid = 0;
    for (size_t i = 0; i < composite.size(); ++i) {
        if (!composite.valid[i]) composite.pixels[i] = 0;  // masked in every frame: never counted
        composite.pixels[i] = quantize16(composite.pixels[i]);
        if (!composite.valid[i]) continue;
        ++valid;
        cloudy += composite.pixels[i] > threshold;
    }
    if (valid && cloudy * 10 > valid)
        spdlog::warn(
            "--background auto: {:.0f}% of the composite of {} images is cloud (cloudy in every frame); "
            "its clouds are not fitted there: give more frames or --background FILE",
            100.0 * double(cloudy) / double(valid), images.size());
    return composite;
}

SequenceModels fitSequence(const std::vector<std::string>& inputs, const FitInputSpec& spec, const FitOptions& options,
                           const std::string& outDir,
                           const std::function<void(const std::string& input, const FitResult& result)>& fitted,
                           const SequenceStart& startFrom, bool keepTargets) {
    SequenceModels out;
    FitInputSpec each = spec;
    // --background auto: the images are read once, composited, then fitted against the composite.
    std::vector<std::optional<FitInputs>> loaded(inputs.size());
    if (spec.background == kBackgroundAuto) {
        each.background.clear();
        const Image composite = sequenceComposite(inputs, spec, &loaded);
        for (std::optional<FitInputs>& in : loaded)
            if (in) {
                in->background = composite;
                in->backgroundName = sequenceCompositeName(inputs);
            }
    }
    // The model before the current input and its Ib, for startFrom.
    Image previousBackground;
    for (size_t k = 0; k < inputs.size(); ++k) {
        const std::string& input = inputs[k];
        if (isModelFile(input)) {
            out.models.push_back(readModel(input));
            out.paths.push_back(input);
            if (keepTargets) out.targets.emplace_back();
            if (startFrom) previousBackground = loadBackground(out.models.back(), input);
            continue;
        }
        FitInputs in;
        if (loaded[k]) {
            in = std::move(*loaded[k]);
        } else {
            FitInputSpec s = each;
            s.image = input;
            in = loadFitInputs(s);
        }
        FitOptions o = options;
        if (startFrom) o.start = startFrom(out.models.empty() ? nullptr : &out.models.back(), previousBackground, in);
        FitResult r = fitMetaballs(in, o);
        if (fitted) fitted(input, r);
        const std::string path = sequenceModelPath(outDir, input);
        if (startFrom) {
            previousBackground = in.background ? *in.background
                                               : makeImage(in.target.width, in.target.height,
                                                           r.model.synthesis.backgroundValue.value_or(0.0f));
        }
        writeFitOutputs(r, in, {path, "", "", ""});
        if (keepTargets) out.targets.push_back(std::move(in.target));
        out.models.push_back(std::move(r.model));
        out.paths.push_back(path);
    }
    return out;
}

std::vector<FileRole> fitInputFiles(const FitInputSpec& spec) {
    return {
        {fileOfImageName(spec.image), "image"},
        {fileOfImageName(spec.ir), "infrared image (--ir)"},
        {fileOfImageName(spec.mask), "mask"},
        {spec.background == kBackgroundAuto || spec.background == kBackgroundLocal ? ""
                                                                                   : fileOfImageName(spec.background),
         "background"},
        {fileOfImageName(spec.surfaceMap), "surface map (--surface-map)"}};
}

std::vector<FileRole> fitOutputFiles(const FitOutputPaths& paths, const FitInputSpec& spec) {
    std::vector<FileRole> out{{paths.model, "model"}};
    if (!spec.background.empty()) out.push_back({backgroundFileFor(paths.model), "model's background image"});
    out.push_back({paths.report, "report"});
    out.push_back({paths.synth, "synthesized image"});
    out.push_back({paths.residual, "residual image"});
    return out;
}

void checkFitOutputs(const FitOutputPaths& paths, const FitInputSpec& spec, std::vector<FileRole> extraOutputs,
                     std::vector<FileRole> extraInputs) {
    if (paths.model.empty()) throw Error("no model path given (-o MODEL.json)");
    std::vector<FileRole> outputs = fitOutputFiles(paths, spec);
    outputs.insert(outputs.end(), extraOutputs.begin(), extraOutputs.end());
    std::vector<FileRole> inputs = fitInputFiles(spec);
    inputs.insert(inputs.end(), extraInputs.begin(), extraInputs.end());
    refuseOverwrite(inputs, outputs);
    for (const std::string* p : {&paths.model, &paths.report, &paths.synth, &paths.residual})
        if (!p->empty()) checkOutputPath(*p);
}

void writeFitOutputs(FitResult& result, const FitInputs& inputs, const FitOutputPaths& paths) {
    writeModelFiles(paths.model, result.model, inputs.background);
    if (!paths.report.empty()) writeFileAtomic(paths.report, fitReport(result, inputs).dump(2) + "\n");
    if (!paths.synth.empty()) {
        Image synth = makeImage(inputs.target.width, inputs.target.height);
        synth.pixels = result.synthesized;
        writePng(paths.synth, synth);
    }
    if (!paths.residual.empty())
        writePngRgb(paths.residual, inputs.target.width, inputs.target.height,
                    residualRgb(inputs.target, result.synthesized));
}

}  // namespace nephele
