#include "common_flags.h"
#include "huge_pages.h"

#include "commands.h"

#include "nephele/core/geo.h"
#include "nephele/core/synthesis.h"
#include "nephele/io/background_file.h"
#include "nephele/render/ground.h"
#include "nephele/util/progress.h"

#include <cstdio>
#include <map>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/global_control.h>

namespace nephele::cli {

namespace {

// A CLI11 transformer from the names of an enum's values to the values: the flag takes exactly
// these names (not the numbers behind them), and --help and the error list them.
template <class E>
CLI::Validator choices(const std::vector<std::pair<std::string, E>>& names) {
    std::string list;
    for (const auto& [name, value] : names) list += (list.empty() ? "" : "|") + name;
    CLI::Validator v(
        [names, list](std::string& input) -> std::string {
            for (const auto& [name, value] : names)
                if (input == name) {
                    input = std::to_string(static_cast<int>(value));
                    return {};
                }
            return "'" + input + "' is not one of " + list;
        },
        list);
    return v;
}

std::vector<std::pair<std::string, FitMethod>> fitMethodNames() {
    std::vector<std::pair<std::string, FitMethod>> names;
    for (FitMethod m : kFitMethods) names.emplace_back(toString(m), m);
    return names;
}

}  // namespace

void addFitFlags(CLI::App& app, FitFlags& f) {
    FitOptions& o = f.options;
    FitInputSpec& in = f.input;
    app.add_option("--method", o.method,
                   "Fitting method: refined (nephele's: exact densities, joint refit, Gauss-Newton), "
                   "paper (the Sect. 3.3 walk of Dobashi et al.), grid (the same greedy fit trying every density "
                   "and radius of the walk), or mp (matching pursuit + NNLS baseline)")
        ->transform(choices(fitMethodNames()))
        ->default_str(toString(o.method));
    app.add_option("--detail", o.detail,
                   "Detail field (model version 2, beyond the paper): residual (what the metaballs cannot hold, "
                   "a factor on the metaball density of each pixel's column, so Eq. 6 of the whole model "
                   "reproduces the image) or none (the paper's pure metaballs, version 1)")
        ->transform(choices<DetailMode>({{"residual", DetailMode::residual}, {"none", DetailMode::none}}))
        ->default_str(toString(o.detail));
    app.add_option("--detail-noise", o.noise.amount,
                   "Noise erosion below the pixel recorded in the model for close views, 0-1 (0: off; model "
                   "version 2; the renderer's --detail-noise overrides it)")
        ->capture_default_str();
    app.add_option("--detail-noise-scale", o.noise.scaleKm,
                   "Size of the noise's largest features, km (0: half the pixel size)")
        ->capture_default_str();
    app.add_option("--detail-noise-seed", o.noise.seed, "Seed of the noise")->capture_default_str();
    auto* bg =
        app.add_option("--background", in.background,
                       "Cloud-free image of the same scene (resampled if its size differs) used as Ib; local: the "
                       "image's own clear-sky surface around each pixel (warm land, cool sea); auto "
                       "(animate): the 10th percentile of the sequence's own images");
    app.add_option("--background-value", o.backgroundValue,
                   "Constant background intensity Ib in [0,1] (default: the image's floor, its 1st percentile: the "
                   "cloud-free ground)")
        ->excludes(bg);
    app.add_option("--surface-map", in.surfaceMap,
                   "With --background local on the sphere (--projection geostationary or equirectangular): an "
                   "equirectangular map of the Earth's surface colour, 2:1 from 180 W (the Blue Marble, "
                   "data/samples/background_nasa_bmng_august_2048x1024.png), whose dark pixels are water: water and "
                   "land find their clear-sky surface apart, so a sea cooler than the land around it is not cloud");
    app.add_option("--threshold", o.threshold,
                   "Cloud if intensity > T, on [0,1] intensities (default: the upper edge of the clear-sky peak, "
                   "docs/fitting.md)");
    app.add_option("--tolerance", o.tolerance, "Stop when the MSE (Eq. 2) falls below this")->capture_default_str();
    app.add_option("--max-metaballs", o.maxMetaballs, "Stop at this many metaballs")->capture_default_str();
    app.add_option("--max-radius", o.maxRadius, "Largest metaball radius R*, in pixels")->capture_default_str();
    app.add_option(
        "--density-step", o.densityStep,
        fmt::format("Density step w of the Sect. 3.3 search, paper and grid methods (default: each "
                    "metaball's initial density / 256; at least 1 / ({} F(0, 1)), at most {} steps a metaball)",
                    kMaxDensitySteps, kMaxDensitySteps));
    app.add_option("--base-height", o.baseHeight,
                   fmt::format("Height of the base plane of Sect. 3.2, in pixels above the ground (default: {} km)",
                               kDefaultBaseKm));
    app.add_option("--vertical-scale", o.verticalScale,
                   fmt::format("Vertical semi-axis of each metaball as a fraction of its radius (default: {} km "
                               "at radius R*, at most 1: clouds are far wider than tall)",
                               kDefaultMaxHalfThicknessKm));
    app.add_option("--pixel-size", in.pixelSizeKm,
                   fmt::format("Ground size of a pixel in km (default: from the file's georeferencing, else {} km)",
                               kDefaultPixelSizeKm));
    app.add_option("--mask", in.mask, "Image whose non-zero pixels are ignored (overlays such as coastlines)");
    app.add_option("--max-pixels", in.load.maxPixels, "Refuse images with more pixels than this")
        ->capture_default_str();
    app.add_option("--heights", in.heights,
                   "Metaball heights: base (the base plane, Sect. 3.2) or ir (tops at the cloud-top height of an "
                   "infrared brightness temperature)")
        ->transform(choices<HeightsMode>({{"base", HeightsMode::base}, {"ir", HeightsMode::ir}}))
        ->default_str("base");
    app.add_option("--ir", in.ir,
                   "With --heights ir: brightness temperatures from this file; the image's own values are fitted");
    app.add_option("--bt-units", in.infrared.units,
                   "Units of the brightness temperature when the file does not say: C or K")
        ->transform(choices<TemperatureUnit>({{"C", TemperatureUnit::celsius}, {"K", TemperatureUnit::kelvin}}));
    app.add_option("--surface-temperature", in.infrared.surfaceC,
                   "T_surface in deg C (default: the warmest clear pixels)");
    app.add_option("--lapse-rate", in.infrared.lapseRateKPerKm, "Temperature lapse rate in K per km")
        ->capture_default_str();
    auto* trop = app.add_option("--tropopause-km", in.tropopause.km,
                                fmt::format("Cap on metaball tops (Sect. 3.2 stacking and --heights ir), km "
                                            "(default: the zonal-mean tropopause at the image's latitude, else {} km)",
                                            kDefaultTropopauseKm));
    app.add_flag_callback(
           "--no-tropopause-cap", [&in] { in.tropopause.cap = false; },
           "No cap on metaball tops: the paper's unbounded stacking (Sect. 3.2), IR tops above the tropopause")
        ->excludes(trop);
    app.add_option("--colour-table", in.colourTable,
                   "The image is colour-enhanced (RGB): invert it through this colour table back to the values it "
                   "shows, nearest colour (geoips-infrared, the GeoIPS Infrared table of brightness temperature: cold "
                   "tops become the brightest cloud; or a CSV file of r,g,b,value lines, '# units: C' for "
                   "temperatures; docs/geostationary.md)");
    app.add_option("--colour-tolerance", in.colourTolerance,
                   fmt::format("With --colour-table: 8-bit RGB distance beyond which a pixel is no colour of the table "
                               "(masked; more than {} % of the pixels so is an error)",
                               100 * kMaxFarColourFraction))
        ->capture_default_str();
    app.add_option("--projection", in.projection.kind,
                   "planar (a regional image), equirectangular (a 2:1 whole-Earth map: longitude left to right "
                   "from --lon-west, latitude 90 to -90 top to bottom; wraps across its edges) or geostationary (a "
                   "satellite's own full disk, fitted along its lines of sight: --sub-lon, --disk; "
                   "docs/geostationary.md)")
        ->transform(choices<MapProjection::Kind>({{"planar", MapProjection::Kind::planar},
                                                  {"equirectangular", MapProjection::Kind::equirectangular},
                                                  {"geostationary", MapProjection::Kind::geostationary}}))
        ->default_str("planar");
    app.add_option("--sub-lon", in.subLonDeg,
                   "Geostationary: the sub-satellite longitude, degrees east (MTG-I1 0, GOES-East -75.2, Himawari "
                   "140.7, GK-2A 128.2)");
    app.add_option("--sat-height", in.projection.satHeightKm,
                   "Geostationary: the satellite's height above the sphere, km")
        ->capture_default_str();
    app.add_option("--sweep", in.sweep,
                   "Geostationary: the sweep angle axis of the fixed grid, y (Meteosat, Himawari, GK-2A) or x "
                   "(GOES-R ABI) (default: the file's +sweep, else y)");
    app.add_option("--disk", in.disk,
                   "Geostationary: the Earth's disk in the image, CX,CY,R in pixels (default: the edge of the "
                   "alpha/NoData mask, or of black space)")
        ->delimiter(',');
    app.add_option("--map-bounds", in.mapBounds,
                   "Geostationary: the image is an equidistant-cylindrical map of the disk (a GeoIPS static sector) "
                   "over WEST,SOUTH,EAST,NORTH degrees; it is resampled into the satellite's fixed grid (--sub-lon) "
                   "and fitted there")
        ->delimiter(',');
    app.add_option("--lon-west", in.projection.lonWestDeg,
                   "Equirectangular maps: longitude of the left edge, degrees (-180: centred on 0; 0: on 180)")
        ->capture_default_str();
}

const FitOptions& checkedFitOptions(const FitFlags& f) {
    checkFitOptions(f.options);
    return f.options;
}

FitInputSpec toFitInputSpec(const FitFlags& f, const std::string& image) {
    FitInputSpec s = f.input;
    s.image = image;
    checkFitInputSpec(s);
    return s;
}

void addRenderFlags(CLI::App& app, RenderFlags& f) {
    RenderOptions& o = f.options;
    // --view stays a name: the library's RenderRequest (shared with Python) takes it as one.
    app.add_option("--view", f.view,
                   "satellite (straight down, the source image's frame), oblique, or globe (a whole-Earth or "
                   "geostationary model on the sphere, seen from --eye-latlon at --altitude)")
        ->capture_default_str();
    app.add_option("--eye-latlon", f.eyeLatLon,
                   "Globe view: the point under the camera, LAT,LON in degrees (default 15,-60)");
    app.add_option("--altitude", o.globe.altitudeKm,
                   "Globe view: the camera's height above the ground, km (default: geostationary)")
        ->capture_default_str();
    app.add_option("--sun-latlon", f.sunLatLon,
                   "Globe view: the sub-solar point (sun overhead), LAT,LON in degrees (default 5,-40)");
    app.add_flag("--no-atmosphere", f.noAtmosphere,
                 "No air: no scattering in the globe view, white sunlight in the flat views");
    app.add_option("--eye", f.eye, "Camera position X,Y,Z in km (x east, y south, z up); overrides --view");
    app.add_option("--target", f.target, "Point the --eye camera looks at, X,Y,Z in km (default: the field's centre)");
    app.add_option("--fov", f.fov, "Vertical field of view in degrees (default 40; globe view: the whole disk)");
    app.add_option("--size", f.size, "Image size WxH (default 1280x720; satellite view: the model's size)");
    app.add_option("--elevation", o.obliqueElevationDeg, "Oblique view: camera elevation above the horizon, degrees")
        ->capture_default_str();
    app.add_option("--azimuth", o.obliqueAzimuthDeg, "Oblique view: compass direction the camera looks from, degrees")
        ->capture_default_str();
    app.add_option("--sun-azimuth", o.sunAzimuthDeg, "Sun azimuth, degrees clockwise from north")
        ->capture_default_str();
    app.add_option("--sun-elevation", o.sunElevationDeg, "Sun elevation above the horizon, degrees (<= 0: night)")
        ->capture_default_str();
    app.add_option("--ground", f.ground,
                   "Ground image (sRGB reflectance) over the model's extent (default: its background); none: a black "
                   "ground (the clouds alone, as in the path-traced light check)");
    app.add_option("--extinction", o.extinction,
                   "c of Eq. 5, per km per unit density (default: densest column at optical depth 8)");
    app.add_option("--phase", f.phase, "Phase function of cloud droplets: hg:G (Henyey-Greenstein)")
        ->capture_default_str();
    app.add_option("--albedo", o.albedo, "Single-scattering albedo of the cloud")->capture_default_str();
    app.add_option("--octaves", o.octaves,
                   "1 = single scattering of sunlight only (sky light and the air's tint still apply: Eq. 3-5 alone is "
                   "--octaves 1 --ambient 0 --no-atmosphere); more: multiple scattering (the number of octaves with "
                   "--multiple-scattering octaves)")
        ->capture_default_str();
    app.add_option("--multiple-scattering", f.multipleScattering,
                   "How light scattered more than once is approximated: faces (independent columns, delta-Eddington, "
                   "each slab facing the side the sunlight comes in by, made exact for one slab by a Monte Carlo "
                   "table; checked against path tracing, docs/light-check.md), column (the same with every slab lit "
                   "through its top: faster, darker sunlit sides under a low sun; what the browser viewer draws) or "
                   "octaves (Wrenninge et al. 2013, with --octaves N of them), in every view (the globe's columns are "
                   "radial)")
        ->capture_default_str();
    app.add_option("--ambient", o.ambient, "Sky light as a fraction of the sun's irradiance")->capture_default_str();
    app.add_option("--step", o.stepVoxels,
                   "Longest step of the view rays' march in the flat views, in lattice spacings along the ray's "
                   "dominant axis, 0.05-2; the march also stops at every lattice cell it crosses and steps finer in "
                   "dense cloud (docs/rendering.md)")
        ->capture_default_str();
    app.add_option("--exposure", o.exposureEv, "Exposure in stops for PNG output")->capture_default_str();
    app.add_option("--vertical-exaggeration", o.verticalExaggeration,
                   "Multiply heights and thicknesses by this (clouds are a thin layer: 3-5 shows their relief)")
        ->capture_default_str();
    app.add_option(
        "--voxel-size", f.voxelKm,
        "Horizontal spacing of the density lattice in km (default: the pixel size, or coarser for an image whose "
        "pixels span 8 or more of it, docs/rendering.md)");
}

std::future<RgbImage> startGroundRead(const RenderFlags& f) {
    if (f.ground.empty() || f.ground == "none") return {};
    return std::async(std::launch::async, [path = f.ground] { return loadGround(path); });
}

RgbImage loadRenderGround(const RenderFlags& f, const CloudModel& model, const std::string& modelPath) {
    if (f.ground == "none") return {};  // black everywhere (GroundSampler's mean of nothing)
    if (!f.ground.empty()) return loadGround(f.ground);
    return modelGround(model, [&] { return loadBackground(model, modelPath); });
}

void addRunFlags(CLI::App& app, RunFlags& f) {
    app.add_option("--threads", f.threads, "Worker threads (0 = all cores); outputs are byte-identical for any N")
        ->capture_default_str();
    auto* quiet = app.add_flag("--quiet,-q", f.quiet, "Print only warnings and errors; no progress line");
    app.add_flag("--verbose,-v", f.verbose, "Also print details: memory estimates, lattice sizes, timings")
        ->excludes(quiet);
    app.add_option("--memory-budget", f.memoryBudgetGiB,
                   "Refuse work whose estimated memory need is over this many GiB")
        ->capture_default_str();
}

std::shared_ptr<void> applyRunFlags(const RunFlags& f) {
    checkRunOptions(f.threads, f.memoryBudgetGiB);
    spdlog::set_level(f.quiet ? spdlog::level::warn : f.verbose ? spdlog::level::debug : spdlog::level::info);
    setMemoryBudget(uint64_t(f.memoryBudgetGiB * double(kGiB)));
    spdlog::debug("memory: {}", hugePageMallocStatus());
    if (f.threads > 0)
        return std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(f.threads));
    return nullptr;
}

std::function<void(const FitProgress&)> makeFitProgress(bool quiet, int maxMetaballs) {
    auto line = std::make_shared<ProgressLine>(!quiet);
    return [line, maxMetaballs](const FitProgress& p) {
        if (!line->due()) return;
        double rate = p.seconds > 0 ? p.metaballs / p.seconds : 0.0;
        line->show(fmt::format("fit: {}/{} metaballs  MSE {:.3e}  PSNR {:.2f} dB  {:.0f} metaballs/s", p.metaballs,
                               maxMetaballs, p.mse, p.mse > 0 ? 10 * std::log10(1 / p.mse) : 99.0, rate));
    };
}

}  // namespace nephele::cli
