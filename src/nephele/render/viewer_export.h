// viewer_export.h: the files of `nephele view`: a static folder that a browser opens from disk
// (no server, no network) to turn the clouds by hand. The library builds what the page draws:
// the density lattice of the renderer (Eq. 1 times the detail field, buildDensityLattice), the
// ground in sRGB, the sunlight's colour over the sun's elevation and the render's defaults; the
// page (web/, bundled by the build) ray-marches them with the physics of render.cpp. An
// animation is one such lattice per frame, of the frames' models as the animation interpolated
// them (nephele animate --models), with one spacing and one extinction for all, as its frames
// are rendered. See docs/viewer.md.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/core/volume.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace nephele {

struct ViewerExportOptions {
    // The density lattice (of each frame); fewer nodes than the renderer's default (24 M) keep
    // the folder small and the page fast. maxNodes 0: the viewer's default for the scene
    // (viewerMaxNodes).
    VolumeOptions volume{0, 0, 0};
    std::string pageDir;     // the built page: index.html and viewer.js (the build's web/ folder)
    std::string title;       // shown by the page, and the model's file in its `nephele render` line
    std::string groundName;  // the ground file as given (--ground), for the page's render-flags line
    // An animation (more than one model): each frame's model file (named in messages; the
    // page's `nephele render` line gives it as TITLE/frame_NNNN.json, title the folder's name),
    // and the number of the first frame.
    std::vector<std::string> frameFiles;
    int firstFrame = 0;
};

struct ViewerExportStats {
    int nx = 0, ny = 0, nz = 0;  // density lattice nodes (8 bits each; the largest frame's)
    Vec3 voxelKm;
    int frames = 0;
    uint64_t bytes = 0;  // the folder's three files together
};

// The viewer's default node budgets. A flat model: 8 M (about 540 x 370 x 45 for the demo's Irma
// model); above about 10 M the page's software GL (SwiftShader) falls off a cliff: the demo's
// Irma model at 11.8 M nodes drew a 640 x 360 frame in 9.5 s, at 8.8 M in 0.94 s (docs/viewer.md).
// One frame of an animation: 4 M, so that a dozen frames stay a few MB each and the page rebuilds
// a frame's sunlight fast. The globe: 12 M (it has no cliff there: 3.2 s a 1024 x 1024 frame at 8
// and at 12 M).
constexpr int64_t kViewerMaxNodes = 8'000'000, kViewerFrameMaxNodes = 4'000'000, kViewerGlobeMaxNodes = 12'000'000;

// The page's data as the JavaScript file scene.js (a JSON object and base64 zlib streams, the
// density of each frame and the ground, since a page opened from disk may not fetch files
// beside it). frames: one model, or an animation's frame models in order (options.frameFiles
// names them): one lattice spacing for all (the coarsest any frame needs to fit
// options.volume.maxNodes) and the extinction of the first, as renderAnimation's frames.
// A whole-Earth model gives the globe's scene (viewerGlobeScript, viewer_globe.h; one model, no
// animation). Error for a geostationary disk (its columns are lines of sight), an animation of
// whole-Earth models, or an empty model.
std::string viewerSceneScript(std::span<const CloudModel> frames, const RgbImage& ground,
                              const ViewerExportOptions& options, ViewerExportStats* stats = nullptr);
std::string viewerSceneScript(const CloudModel& model, const RgbImage& ground, const ViewerExportOptions& options,
                              ViewerExportStats* stats = nullptr);

// Writes outDir/index.html and outDir/viewer.js (copied from options.pageDir) and
// outDir/scene.js; creates outDir. Error when pageDir lacks the page or a file cannot be written;
// nothing is written before the scene is complete.
ViewerExportStats exportViewer(std::span<const CloudModel> frames, const RgbImage& ground, const std::string& outDir,
                               const ViewerExportOptions& options);
ViewerExportStats exportViewer(const CloudModel& model, const RgbImage& ground, const std::string& outDir,
                               const ViewerExportOptions& options);

}  // namespace nephele
