// nephele demo [-o DIR]: the whole pipeline on the bundled real Irma infrared frames.
#include "commands.h"
#include "common_flags.h"

#include "nephele/animate/animate.h"
#include "nephele/animate/coherent.h"
#include "nephele/core/mosaic.h"
#include "nephele/core/synthesis.h"
#include "nephele/fit/fit.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/io/background_file.h"
#include "nephele/io/png.h"
#include "nephele/render/ground.h"
#include "nephele/render/render.h"
#include "nephele/render/tonemap.h"
#include "nephele/render/viewer_export.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <array>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace nephele::cli {

namespace fs = std::filesystem;

namespace {

struct DemoArgs {
    std::string outDir = "nephele-demo";
    std::string dataDir;
    int metaballs = 6000;
    RunFlags run;
};

// The bundled samples: --data, then $NEPHELE_DATA, then the source tree's data/samples.
// The first of them that is given is the one used; it must hold every sample.
fs::path findSamples(const std::string& given) {
    fs::path dir = fs::path(NEPHELE_SOURCE_DIR) / "data" / "samples";
    if (!given.empty()) dir = given;
    else if (const char* env = std::getenv("NEPHELE_DATA")) dir = env;
    for (const char* name : {"irma_goes13_ir_20170907_1215Z.png", "global_clouds_xplanetclouds_2048x1024.png",
                             "background_nasa_bmng_august_2048x1024.png"})
        if (!fs::exists(dir / name))
            throw fileError(dir.string(), fmt::format("has no {}: give the bundled samples' folder with --data DIR "
                                                      "(or $NEPHELE_DATA)",
                                                      name));
    return dir;
}

// What the demo's page shows: the fits, renders, animation and globes with their numbers.
struct GlobeShot {
    const char* file;
    GlobeOptions view;
    const char* caption;
};
// A bundled full disk and how it is fitted: its satellite, file, time, the stem of its outputs
// (STEM_model.json, ...), the sub-satellite longitude, and --map-bounds or --disk when given.
struct DemoDisk {
    const char* satellite;
    const char* file;
    const char* date;
    const char* stem;
    double subLonDeg;
    std::optional<std::array<double, 4>> mapBounds;
    std::optional<std::array<double, 3>> disk;
};
struct FittedDisk {
    const DemoDisk* disk;
    FitResult fit;
    Image background;  // its local background Ib (empty: none)
};
struct DemoResults {
    const FitResult& refined;
    const FitResult& paper;
    double obliqueSeconds, satelliteSeconds, closeSeconds;
    bool video;
    const AnimationReport& animation;
    int moved, faded, appeared;
    const FitResult& earth;
    std::span<const GlobeShot> shots;
    std::span<const double> globeSeconds;
    std::string viewerNote;  // empty: viewer/ and animation_viewer/ were written
    bool earthViewer;        // earth_viewer/ was written
    const FitResult* disk;   // the MTG-I1 full disk (null when the sample is missing)
    std::span<const GlobeShot> diskShots;
    std::span<const double> diskSeconds;
    std::span<const FittedDisk> fitted;  // every disk fitted, in the mosaic's order
    const MosaicResult* world;           // null: fewer than two disks
    double mosaicSeconds;
    std::span<const GlobeShot> worldShots;
    std::span<const double> worldSeconds;
};

// index.html: the whole pipeline at a glance.
std::string demoPage(const DemoResults& d) {
    auto figure = [](const std::string& src, const std::string& caption) {
        return fmt::format("<figure><img src=\"{}\"><figcaption>{}</figcaption></figure>\n", src, caption);
    };
    std::string html =
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>nephele demo</title><style>"
        "body{font-family:sans-serif;max-width:1400px;margin:2em auto;background:#111;color:#ddd}"
        "figure{display:inline-block;margin:0.5em;vertical-align:top}img,video{max-width:660px}"
        "figcaption{max-width:660px;font-size:0.9em}</style></head><body>\n"
        "<h1>nephele: metaball clouds from a satellite image</h1>\n<p>Hurricane Irma, GOES-East infrared, "
        "2017-09-07 12:15Z (NOAA). Metaballs fitted after Dobashi et al. 1999, rendered and animated.</p>\n";
    html += figure("irma_source.png",
                   fmt::format("The fitted intensities (overlays masked: {} pixels counted).", d.refined.error.pixels));
    html += figure("irma_synth.png",
                   fmt::format("Synthesized image (Eq. 6) of {} metaballs, refined fit: PSNR {:.2f} dB, {:.2f} s.",
                               d.refined.model.metaballs.size(), d.refined.error.psnrDb, d.refined.seconds));
    html += figure("irma_residual.png",
                   "Residual: red where the image is brighter than the fit, blue where darker, grey masked.");
    html += figure("irma_paper_synth.png",
                   fmt::format("The paper's walk (Sect. 3.3), same count: PSNR {:.2f} dB, {:.2f} s.",
                               d.paper.error.psnrDb, d.paper.seconds));
    html += figure("irma_oblique.png",
                   fmt::format("Oblique view, sun 20 degrees above the horizon, heights exaggerated 3x, over a "
                               "Blue Marble ground (1280x720, {:.2f} s).",
                               d.obliqueSeconds));
    html += figure("irma_close.png",
                   fmt::format("Close over the eyewall, sun 10 degrees above the horizon, with the noise erosion "
                               "below the pixel (--detail-noise 1 --detail-noise-scale 8; 800x450, {:.2f} s).",
                               d.closeSeconds));
    html += figure("irma_close_plain.png", "The same view without the noise: the metaballs and the detail field.");
    html += figure("irma_satellite.png",
                   fmt::format("The satellite's view with the sun overhead ({:.2f} s).", d.satelliteSeconds));
    if (d.video)
        html += fmt::format(
            "<figure><video src=\"irma_animation.mp4\" controls loop autoplay muted></video><figcaption>"
            "Five frames 10:15Z-14:15Z, an hour apart, fitted coherently and animated along the optical flow (Sect. "
            "4): {} metaballs "
            "moved, {} faded out, {} appeared; {:.2f} s per frame.</figcaption></figure>\n",
            d.moved, d.faded, d.appeared, d.animation.secondsPerFrame);
    if (d.viewerNote.empty())
        html +=
            "<p><a href=\"viewer/index.html#view=oblique&amp;sun-azimuth=110&amp;sun-elevation=20&amp;exposure=1&amp;"
            "vertical-exaggeration=3\">Turn the clouds by hand</a> in the browser viewer (nephele view: drag to "
            "orbit, move the sun; opened from disk, no server), and <a href=\"animation_viewer/index.html#frame=0&amp;"
            "view=oblique&amp;size=640x360&amp;sun-azimuth=110&amp;sun-elevation=20&amp;exposure=1&amp;"
            "vertical-exaggeration=3\">play the animation</a> there (nephele view animation: a time slider, a "
            "frame's volume each).</p>\n";
    else html += fmt::format("<p>No browser viewer: {}.</p>\n", d.viewerNote);
    html += "<h2>The Earth from space (after Fig. 8)</h2>\n";
    html += figure("earth_synth.png",
                   fmt::format("A global cloud map (xplanetclouds, 2048x1024) fitted on the sphere: {} metaballs, "
                               "PSNR {:.2f} dB, {:.2f} s.",
                               d.earth.model.metaballs.size(), d.earth.error.psnrDb, d.earth.seconds));
    for (size_t i = 0; i < d.shots.size(); ++i)
        html += figure(d.shots[i].file, fmt::format("{} (1024x1024, Rayleigh and Mie scattering, {:.2f} s).",
                                                    d.shots[i].caption, d.globeSeconds[i]));
    if (d.earthViewer)
        html +=
            "<p><a "
            "href=\"earth_viewer/index.html#view=globe&amp;eye-latlon=20,-30&amp;altitude=20000&amp;size=768x768&amp;"
            "sun-latlon=15,50\">Turn the globe by hand</a> in the browser viewer (nephele view of earth_model.json: "
            "drag to turn it, the wheel to zoom, move the sun; the same shading as these pictures).</p>\n";
    if (d.disk) {
        html += "<h2>A full disk from a geostationary satellite (docs/geostationary.md)</h2>\n";
        html += figure("disk_source.png",
                       "MTG-I1 FCI infrared, 2025-06-23 12:00Z (EUMETSAT, via GeoIPS): its Infrared colour table "
                       "inverted to brightness temperature, cold tops bright; off the Earth masked.");
        html += figure("disk_synth.png",
                       fmt::format("Fitted in the satellite's own view, along its lines of sight, tops from the "
                                   "temperatures: {} metaballs, PSNR {:.2f} dB, {:.2f} s.",
                                   d.disk->model.metaballs.size(), d.disk->error.psnrDb, d.disk->seconds));
        for (size_t i = 0; i < d.diskShots.size(); ++i)
            html += figure(d.diskShots[i].file,
                           fmt::format("{} (768x768, {:.2f} s).", d.diskShots[i].caption, d.diskSeconds[i]));
    }
    if (d.world) {
        html += "<h2>Three satellites made one Earth (docs/geostationary.md, \"Several disks\")</h2>\n";
        std::string disks;
        for (size_t k = 0; k < d.fitted.size(); ++k) {
            const MosaicPart& p = d.world->parts[k];
            disks += fmt::format("{}{} over {:g} E, {} ({} of {} metaballs kept, leads on {:.1f} % of the Earth)",
                                 k == 0                     ? ""
                                 : k + 1 == d.fitted.size() ? " and "
                                                            : ", ",
                                 d.fitted[k].disk->satellite, d.fitted[k].disk->subLonDeg, d.fitted[k].disk->date,
                                 p.metaballsKept, p.metaballsIn, 100.0 * p.leadArea);
        }
        html += fmt::format(
            "<p>The disks of {}, each fitted in its own satellite's view with 8000 metaballs, made one whole-Earth "
            "model (world_model.json, {} metaballs, {}x{}, {:.1f} % of the surface seen by none; the mosaic took "
            "{:.2f} s): each point from the satellite that sees it most directly, blended over {:g} degrees "
            "of zenith angle at the seams, each metaball moved to where its satellite's line of sight puts it "
            "(its footprint, longer toward the limb along the line of sight, made a row of round metaballs: "
            "hence more metaballs than the disks kept). "
            "The images are of different days and hours, so the seams join clouds that were never there "
            "together.</p>\n",
            disks, d.world->model.metaballs.size(), d.world->model.width, d.world->model.height,
            100.0 * d.world->unseenArea, d.mosaicSeconds, MosaicOptions{}.seamDeg);
        for (size_t i = 0; i < d.worldShots.size(); ++i)
            html += figure(d.worldShots[i].file, fmt::format("{}, sun near the eye (768x768, {:.2f} s).",
                                                             d.worldShots[i].caption, d.worldSeconds[i]));
    }
    html += "</body></html>\n";
    return html;
}

int runDemo(const DemoArgs& a) {
    auto scope = applyRunFlags(a.run);
    fs::path samples = findSamples(a.dataDir);
    fs::path out(a.outDir);
    // The demo writes fixed names (irma_model.json, animation/overlay_mask.png, ...) into its
    // folder: never into the folder it reads the samples from.
    for (const fs::path& dir : {out, out / "animation"})
        if (sameFile(dir.string(), samples.string()))
            throw UsageError(fmt::format("output folder {} is the samples folder {} it reads: choose another -o",
                                         dir.string(), samples.string()));
    createOutputFolder(out.string());

    // 1. Mask the burnt-in overlays of the NOAA sector: palette entries 0-9 (coastlines, grid,
    //    logo) and the label bar in the bottom 13 rows.
    const std::string frame = (samples / "irma_goes13_ir_20170907_1215Z.png").string();
    const OverlayMaskOptions maskOptions = noaaSectorOverlays();
    const std::string maskPath = (out / "irma_overlay_mask.png").string();
    writePng(maskPath, makeOverlayMask({frame}, maskOptions));

    // 2. Fit with nephele's refined method, and with the paper's for comparison.
    FitInputSpec spec;
    spec.image = frame;
    spec.mask = maskPath;
    spec.pixelSizeKm = 8.0;  // the NOAA "HU" sector's nominal 8 km pixels (label bar)
    FitOptions options;
    options.maxMetaballs = a.metaballs;
    options.maxRadius = 32;
    options.tolerance = 1e-6;
    FitInputs inputs = loadFitInputs(spec);
    options.progress = makeFitProgress(a.run.quiet, options.maxMetaballs);
    FitOutputPaths paths{(out / "irma_model.json").string(), (out / "irma_report.json").string(),
                         (out / "irma_synth.png").string(), (out / "irma_residual.png").string()};
    checkFitOutputs(paths, spec);
    spdlog::info("demo: fitting {} ({}x{}, {} pixels masked as overlays)", frame, inputs.target.width,
                 inputs.target.height, inputs.target.size() - inputs.target.validCount());
    FitResult result = fitMetaballs(inputs, options);
    options.progress = nullptr;
    writeFitOutputs(result, inputs, paths);
    writePng((out / "irma_source.png").string(), inputs.target);

    options.method = FitMethod::paper;
    FitOutputPaths paperPaths{(out / "irma_paper_model.json").string(), (out / "irma_paper_report.json").string(),
                              (out / "irma_paper_synth.png").string(), (out / "irma_paper_residual.png").string()};
    FitResult paper = fitMetaballs(inputs, options);
    writeFitOutputs(paper, inputs, paperPaths);

    // 3. Render the refined model: an oblique view with a low sun over a Blue Marble ground, and
    //    the satellite's view over the model's own background.
    RgbImage ground = modelGround(result.model, [&] { return loadBackground(result.model, paths.model); });
    RenderOptions oblique;
    oblique.sunAzimuthDeg = 110;
    oblique.sunElevationDeg = 20;
    oblique.exposureEv = 1.0f;
    oblique.verticalExaggeration = 3.0f;  // a 16 km layer over 5800 km: shown 3x taller
    std::string sea = (samples / "irma_sector_bmng_august.png").string();
    // The renders of one model share its lattices (RenderCache).
    RenderCache irmaCache;
    RenderResult obliqueRender =
        renderModel(result.model, fs::exists(sea) ? loadGround(sea) : ground, oblique, &irmaCache);
    writeRender((out / "irma_oblique.png").string(), obliqueRender.radiance, oblique.exposureEv);
    // A close view of the eyewall's cloud deck at a low sun, with the noise erosion below the
    // pixel (issue 15 item 3) at the scale of a pixel, and the same view without it.
    RenderOptions close = oblique;
    close.view = View::lookAt;
    close.eye = {3100, 2950, 250};
    close.target = {3500, 2350, 0};
    close.width = 800;
    close.height = 450;
    close.sunAzimuthDeg = 100;
    close.sunElevationDeg = 10;
    close.noise.amount = 1.0f;
    close.noise.scaleKm = float(result.model.pixelSizeKm);
    RenderResult closeRender = renderModel(result.model, fs::exists(sea) ? loadGround(sea) : ground, close, &irmaCache);
    writeRender((out / "irma_close.png").string(), closeRender.radiance, close.exposureEv);
    close.noise.amount = 0.0f;
    RenderResult closePlain = renderModel(result.model, fs::exists(sea) ? loadGround(sea) : ground, close, &irmaCache);
    writeRender((out / "irma_close_plain.png").string(), closePlain.radiance, close.exposureEv);
    RenderOptions satellite;
    satellite.view = View::satellite;
    satellite.width = satellite.height = 0;
    satellite.sunElevationDeg = 90;
    RenderResult satelliteRender = renderModel(result.model, ground, satellite, &irmaCache);
    writeRender((out / "irma_satellite.png").string(), satelliteRender.radiance, satellite.exposureEv);

    // The browser viewer of the same model over its background (nephele view), when the page was
    // built (node and npm at build time).
    std::string viewerNote;
    ViewerExportOptions vo;
    const char* viewerPage = std::getenv("NEPHELE_VIEWER_PAGE");
    const std::string viewerPageDir = viewerPage && *viewerPage ? viewerPage : NEPHELE_VIEWER_PAGE_DIR;
    {
        vo.title = "irma_model.json";
        vo.pageDir = viewerPageDir;
        if (fs::is_regular_file(fs::path(vo.pageDir) / "viewer.js"))
            exportViewer(result.model, ground, (out / "viewer").string(), vo);
        else
            viewerNote =
                fmt::format("the page was not built ({} has no viewer.js: node and npm at build time)", vo.pageDir);
    }

    // 4. Animate the five bundled frames, an hour apart (Sect. 4), with optical flow.
    std::vector<std::string> frames;
    for (const char* t : {"1015", "1115", "1215", "1315", "1415"})
        frames.push_back((samples / fmt::format("irma_goes13_ir_20170907_{}Z.png", t)).string());
    fs::path animDir = out / "animation";
    createOutputFolder(animDir.string());
    const std::string seqMask = (animDir / "overlay_mask.png").string();
    writePng(seqMask, makeOverlayMask(frames, maskOptions));
    FitInputSpec seqSpec = spec;
    seqSpec.mask = seqMask;
    options.method = FitMethod::refined;
    // Coherent fits (docs/animation.md): each frame's fit starts from the one before, moved along the flow.
    SequenceModels seq = fitCoherentSequence(frames, seqSpec, options, animDir.string(), {}, true);
    AnimationOptions ao;
    ao.outDir = animDir.string();
    ao.framesPerInterval = 4;
    // The demo's own folder: a second run renders its frames again, as it rewrites everything
    // else (resuming would keep an earlier demo's frames, which may lack the models the viewer reads).
    ao.force = true;
    ao.render = oblique;
    ao.render.width = 640;
    ao.render.height = 360;
    ao.sources = std::move(seq.targets);
    ao.fits = "coherent";
    ao.models = viewerNote.empty();  // the frames' models, for the animation's viewer
    const bool haveFfmpeg = std::system("command -v ffmpeg >/dev/null 2>&1") == 0;
    if (haveFfmpeg) ao.video = (out / "irma_animation.mp4").string();
    const RgbImage animationGround = fs::exists(sea) ? loadGround(sea) : ground;
    AnimationReport anim = renderAnimation(seq.models, frames, seq.paths, animationGround, ao);
    // Its browser viewer, as nephele view animation writes it: a lattice a frame.
    if (viewerNote.empty()) {
        vo.title = "animation";
        exportAnimationViewer(readAnimationFolder(animDir.string()), animationGround,
                              (out / "animation_viewer").string(), vo);
    }

    // 5. The Earth from space (Fig. 8): the global cloud map fitted on the sphere, seen at noon,
    //    at the terminator with a low, reddened sun, and from the night side.
    const std::string globalMap = (samples / "global_clouds_xplanetclouds_2048x1024.png").string();
    FitInputSpec globeSpec;
    globeSpec.image = globalMap;
    globeSpec.projection.kind = MapProjection::Kind::equirectangular;
    FitInputs globeInputs = loadFitInputs(globeSpec);
    FitOptions globeFit;
    globeFit.maxMetaballs = 8000;
    FitResult earth = fitMetaballs(globeInputs, globeFit);
    writeFitOutputs(earth, globeInputs,
                    {(out / "earth_model.json").string(), "", (out / "earth_synth.png").string(), ""});
    const std::string bmng = (samples / "background_nasa_bmng_august_2048x1024.png").string();
    const RgbImage earthGround = loadGround(bmng);
    const GlobeShot shots[] = {
        {"earth_noon.png",
         {10, -40, 35786, 10, -40, true},
         "Noon over the Atlantic: the sun overhead, seen from geostationary orbit"},
        {"earth_terminator.png",
         {20, -30, 20000, 15, 50, true},
         "The terminator: clouds reddened by the low sun, the night side dark"},
        {"earth_night.png",
         {0, 150, 35786, -5, -40, true},
         "From over the night side: the sun behind the Earth lights the limb"},
    };
    // The globe views of one model, size x size, sharing its volume (RenderCache); their seconds.
    auto renderShots = [&](const CloudModel& model, std::span<const GlobeShot> views, int size) {
        std::vector<double> seconds;
        RenderCache cache;
        for (const GlobeShot& shot : views) {
            RenderOptions go;
            go.view = View::globe;
            go.width = go.height = size;
            go.fovDeg = 0;
            go.globe = shot.view;
            RenderResult g = renderModel(model, earthGround, go, &cache);
            writeRender((out / shot.file).string(), g.radiance, 0.0f);
            seconds.push_back(g.stats.seconds);
        }
        return seconds;
    };
    const std::vector<double> globeSeconds = renderShots(earth.model, shots, 1024);
    // The browser viewer of the Earth model over the same ground, on the globe (nephele view).
    if (viewerNote.empty()) {
        ViewerExportOptions eo;
        eo.title = "earth_model.json";
        eo.groundName = bmng;
        eo.pageDir = viewerPageDir;
        exportViewer(earth.model, earthGround, (out / "earth_viewer").string(), eo);
    }

    // 5b. Real full disks fitted in their satellites' own views, each cloud on the sphere at its
    //     height along the line of sight: MTG-I1 over 0 E (its native fixed grid) and two GeoIPS
    //     static sectors, GK-2A over 128.2 E and EWS-G1 over 61.5 E (equidistant-cylindrical maps
    //     of the disk, resampled back into the satellite's fixed grid by --map-bounds).
    const DemoDisk demoDisks[] = {
        // The MTG file is FCI's whole fixed grid resampled to 1000 px: the limb is 488 px from
        // the centre. Its alpha edge at 479 px is a zenith mask of GeoIPS's (about 79 degrees),
        // not the limb, so the disk is given rather than found from alpha (docs/geostationary.md,
        // "Landmarks": with 479 px the ground misses the coasts by up to 6 px).
        {"MTG-I1", "mtg_i1_fci_ir_enhanced_fulldisk_20250623_1200Z.png", "2025-06-23 12:00Z", "disk", 0.0, std::nullopt,
         std::array<double, 3>{500, 500, 488}},
        // GeoIPS sectors geokompsat and ewsg (geoips/plugins/yaml/sectors/static/): eqc on a
        // sphere of 6371228 m, 10 km pixels, 2000x2000 over +-10,000 km about the sub-satellite
        // point (data/samples/SOURCES.md).
        {"EWS-G1", "ewsg1_gvar_ir_enhanced_disk_20201211_2309Z.png", "2020-12-11 23:09Z", "ewsg1", 61.5,
         std::array<double, 4>{-28.4289, -89.9289, 151.4289, 89.9289}, std::nullopt},
        {"GK-2A", "gk2a_ami_ir_enhanced_disk_20231208_0300Z.png", "2023-12-08 03:00Z", "gk2a", 128.2,
         std::array<double, 4>{38.2711, -89.9289, 218.1289, 89.9289}, std::nullopt},
    };
    std::vector<FittedDisk> fitted;
    for (const DemoDisk& d : demoDisks) {
        const std::string image = (samples / d.file).string();
        if (!fs::exists(image)) continue;
        FitInputSpec diskSpec;
        diskSpec.image = image;
        diskSpec.colourTable = "geoips-infrared";
        diskSpec.projection.kind = MapProjection::Kind::geostationary;
        diskSpec.subLonDeg = d.subLonDeg;
        diskSpec.disk = d.disk;
        diskSpec.mapBounds = d.mapBounds;
        diskSpec.heights = HeightsMode::ir;
        diskSpec.background = kBackgroundLocal;
        diskSpec.surfaceMap = bmng;  // water and land find their clear-sky surface apart
        FitInputs diskInputs = loadFitInputs(diskSpec);
        FitOptions diskFit;
        diskFit.maxMetaballs = 8000;
        FittedDisk f{&d, fitMetaballs(diskInputs, diskFit), {}};
        writeFitOutputs(f.fit, diskInputs,
                        {(out / fmt::format("{}_model.json", d.stem)).string(), "",
                         (out / fmt::format("{}_synth.png", d.stem)).string(), ""});
        writePng((out / fmt::format("{}_source.png", d.stem)).string(), diskInputs.target);
        f.background = std::move(diskInputs.background).value_or(Image{});
        fitted.push_back(std::move(f));
    }
    const FittedDisk* mtg = !fitted.empty() && fitted[0].disk == &demoDisks[0] ? &fitted[0] : nullptr;
    const GlobeShot diskShots[] = {
        {"disk_from_west.png",
         {20, -45, 35786, 15, -10, true},
         "The MTG-I1 disk on the globe seen from 20 N 45 W, 50 degrees west of the satellite: clouds beyond "
         "its limb were not seen"},
        {"disk_limb.png",
         {42, 12, 2500, 30, 25, true},
         "Low over the Mediterranean, 2500 km up: the limb of the Earth around Europe and North Africa"},
    };
    std::vector<double> diskSeconds;
    if (mtg) diskSeconds = renderShots(mtg->fit.model, diskShots, 768);

    // 5c. The disks made one whole-Earth model (core/mosaic.h): each point from the satellite
    //     that sees it most directly, the seams blended, each metaball moved to where its
    //     satellite's line of sight puts it; seen from above each satellite in turn.
    std::optional<MosaicResult> world;
    double mosaicSeconds = 0;
    const GlobeShot worldShots[] = {
        {"world_africa.png",
         {0, 20, 35786, 5, 25, true},
         "Over Africa (0 N 20 E): MTG-I1's clouds, EWS-G1's east of the seam near 31 E"},
        {"world_indian_ocean.png",
         {5, 90, 35786, 0, 85, true},
         "Over the Indian Ocean (5 N 90 E): EWS-G1's clouds, taken at night (23:09Z), between MTG-I1's "
         "west of about 31 E and GK-2A's east of about 95 E"},
        // At 140 E rather than further east: beyond about 170 E only GK-2A sees, near its limb,
        // and its metaballs there are streaks along its lines of sight.
        {"world_west_pacific.png",
         {-15, 140, 35786, -10, 135, true},
         "Over Australia and the West Pacific (15 S 140 E): GK-2A's clouds, TC Jasper in the Coral Sea; at the "
         "lower right, beyond about 170 E, near GK-2A's limb with no satellite further east, its clouds are "
         "streaks along its lines of sight"},
    };
    std::vector<double> worldSeconds;
    if (fitted.size() >= 2) {
        std::vector<MosaicDisk> disks;
        for (const FittedDisk& f : fitted)
            disks.push_back({&f.fit.model, f.background.pixels.empty() ? nullptr : &f.background,
                             fmt::format("{}_model.json", f.disk->stem)});
        const auto start = std::chrono::steady_clock::now();
        world = mosaicDisks(disks, MosaicOptions{});
        mosaicSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        writeModelFiles((out / "world_model.json").string(), world->model, world->background);
        worldSeconds = renderShots(world->model, worldShots, 768);
    }

    // 6. A page that shows the whole pipeline at a glance.
    int moved = 0, faded = 0, appeared = 0;
    for (const IntervalReport& r : anim.intervals)
        moved += r.match.moved, faded += r.match.faded, appeared += r.match.appeared;
    const std::string html = demoPage({result,
                                       paper,
                                       obliqueRender.stats.seconds,
                                       satelliteRender.stats.seconds,
                                       closeRender.stats.seconds,
                                       !ao.video.empty(),
                                       anim,
                                       moved,
                                       faded,
                                       appeared,
                                       earth,
                                       shots,
                                       globeSeconds,
                                       viewerNote,
                                       viewerNote.empty(),
                                       mtg ? &mtg->fit : nullptr,
                                       std::span<const GlobeShot>(diskShots, mtg ? 2 : 0),
                                       diskSeconds,
                                       fitted,
                                       world ? &*world : nullptr,
                                       mosaicSeconds,
                                       std::span<const GlobeShot>(worldShots, world ? 3 : 0),
                                       worldSeconds});
    writeFileAtomic((out / "index.html").string(), html);

    fmt::print("nephele demo: {} ({}x{}, {} unmasked pixels; threshold {:.3f}, background {:.3f})\n",
               fs::path(frame).filename().string(), inputs.target.width, inputs.target.height, result.error.pixels,
               result.threshold, result.backgroundValue.value_or(0.0f));
    for (const auto& [name, r] : {std::pair<const char*, const FitResult&>{"refined", result}, {"paper", paper}})
        fmt::print("  {:8} {} metaballs  MSE {:.4e}  PSNR {:.2f} dB  {:.2f} s\n", name, r.model.metaballs.size(),
                   r.error.mse, r.error.psnrDb, r.seconds);
    fmt::print(
        "  renders: oblique 1280x720, sun 20 deg, {:.2f} s; satellite view 720x480, sun overhead, {:.2f} s;\n"
        "    close view 800x450, sun 10 deg, noise erosion, {:.2f} s\n",
        obliqueRender.stats.seconds, satelliteRender.stats.seconds, closeRender.stats.seconds);
    fmt::print(
        "  animation: 5 frames 1015Z-1415Z, {} frames 640x360, {:.2f} s per frame; metaballs moved {}, faded {}, "
        "appeared {};\n"
        "    largest frame-to-frame change {:.2f}x the median{}\n",
        anim.lastFrame - anim.firstFrame + 1, anim.secondsPerFrame, moved, faded, appeared,
        anim.medianChange > 0 ? anim.maxChange / anim.medianChange : 0.0,
        haveFfmpeg ? "" : " (ffmpeg not installed: no MP4)");
    fmt::print(
        "  globe: {} metaballs on the sphere (PSNR {:.2f} dB, {:.2f} s); noon, terminator and night views 1024x1024 "
        "in {:.2f}, {:.2f}, {:.2f} s\n",
        earth.model.metaballs.size(), earth.error.psnrDb, earth.seconds, globeSeconds[0], globeSeconds[1],
        globeSeconds[2]);
    if (mtg)
        fmt::print(
            "  full disk: MTG-I1 fitted along its lines of sight, {} metaballs (PSNR {:.2f} dB, {:.2f} s); "
            "on the globe from 20 N 45 W and low over the limb, 768x768, in {:.2f}, {:.2f} s\n",
            mtg->fit.model.metaballs.size(), mtg->fit.error.psnrDb, mtg->fit.seconds, diskSeconds[0], diskSeconds[1]);
    else fmt::print("  full disk: none ({} not found)\n", (samples / demoDisks[0].file).string());
    if (world) {
        std::string parts;
        for (size_t k = 0; k < fitted.size(); ++k)
            parts += fmt::format("{}{} {} of {} metaballs, leads {:.1f} %", k ? "; " : "", fitted[k].disk->satellite,
                                 world->parts[k].metaballsKept, world->parts[k].metaballsIn,
                                 100.0 * world->parts[k].leadArea);
        fmt::print(
            "  whole Earth: {} disks made one model ({}; {} metaballs, {:.2f} s); over Africa, the Indian Ocean\n"
            "    and the West Pacific, 768x768, in {:.2f}, {:.2f}, {:.2f} s\n",
            fitted.size(), parts, world->model.metaballs.size(), mosaicSeconds, worldSeconds[0], worldSeconds[1],
            worldSeconds[2]);
    } else fmt::print("  whole Earth: none (fewer than two disks found)\n");
    if (viewerNote.empty())
        fmt::print(
            "  viewers: {} (nephele view of irma_model.json), {} (of animation/), {} (earth_model.json on the "
            "globe)\n",
            (out / "viewer" / "index.html").string(), (out / "animation_viewer" / "index.html").string(),
            (out / "earth_viewer" / "index.html").string());
    else fmt::print("  viewer: none, {}\n", viewerNote);
    fmt::print("  open {} for the whole pipeline at a glance\n", (out / "index.html").string());
    fmt::print(
        "  wrote {}: irma_model.json, irma_report.json, irma_source.png, irma_synth.png, irma_residual.png,\n"
        "    irma_oblique.png, irma_close.png, irma_close_plain.png, irma_satellite.png, irma_animation.mp4,\n"
        "    animation/frame_*.png, animation/frame_*.json,\n"
        "    irma_paper_*.json/png (the paper's method), irma_overlay_mask.png,\n"
        "    earth_model.json, earth_synth.png, earth_noon.png, earth_terminator.png, earth_night.png,\n"
        "    disk_model.json, disk_source.png, disk_synth.png, disk_from_west.png, disk_limb.png,\n"
        "    ewsg1_model.json, ewsg1_source.png, ewsg1_synth.png, gk2a_model.json, gk2a_source.png, gk2a_synth.png,\n"
        "    world_model.json, world_africa.png, world_indian_ocean.png, world_west_pacific.png,\n"
        "    viewer/, animation_viewer/ and earth_viewer/ (index.html, viewer.js, scene.js)\n",
        out.string());
    return 0;
}

}  // namespace

Command makeDemoCommand(CLI::App& root) {
    auto args = std::make_shared<DemoArgs>();
    CLI::App* app = root.add_subcommand("demo", "Run the whole pipeline on the bundled real Irma infrared frames");
    app->add_option("-o,--output", args->outDir, "Folder for the demo's outputs")->capture_default_str();
    app->add_option("--data", args->dataDir,
                    "Folder of the bundled samples (default: $NEPHELE_DATA, then data/samples)");
    app->add_option("--metaballs", args->metaballs, "Metaballs to fit")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    addRunFlags(*app, args->run);
    return {app, [args] { return runDemo(*args); }};
}

}  // namespace nephele::cli
