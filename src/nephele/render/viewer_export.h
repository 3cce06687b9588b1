// viewer_export.h: the files of `nephele view`: a static folder that a browser opens from disk
// (no server, no network) to turn the clouds by hand. The library builds what the page draws:
// the density lattice of the renderer (Eq. 1 times the detail field, buildDensityLattice), the
// ground in sRGB, the sunlight's colour over the sun's elevation and the render's defaults; the
// page (web/, bundled by the build) ray-marches them with the physics of render.cpp. See
// docs/viewer.md.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/core/volume.h"

#include <cstdint>
#include <string>

namespace nephele {

struct ViewerExportOptions {
    // The density lattice; fewer nodes than the renderer's default (24 M) keep the folder small
    // and the page fast: about 512 x 340 x 64 for the demo's Irma model.
    VolumeOptions volume{0, 0, 12'000'000};
    std::string pageDir;     // the built page: index.html and viewer.js (the build's web/ folder)
    std::string title;       // shown by the page (default: none)
    std::string groundName;  // the ground file as given (--ground), for the page's render-flags line
};

struct ViewerExportStats {
    int nx = 0, ny = 0, nz = 0;  // density lattice nodes (8 bits each)
    Vec3 voxelKm;
    uint64_t bytes = 0;  // the folder's three files together
};

// The page's data as the JavaScript file scene.js (a JSON object and two base64 zlib streams,
// since a page opened from disk may not fetch files beside it). A whole-Earth model gives the
// globe's scene (viewerGlobeScript, viewer_globe.h). Error for a geostationary disk (its columns
// are lines of sight) or an empty model.
std::string viewerSceneScript(const CloudModel& model, const RgbImage& ground, const ViewerExportOptions& options,
                              ViewerExportStats* stats = nullptr);

// Writes outDir/index.html and outDir/viewer.js (copied from options.pageDir) and
// outDir/scene.js; creates outDir. Error when pageDir lacks the page or a file cannot be written.
ViewerExportStats exportViewer(const CloudModel& model, const RgbImage& ground, const std::string& outDir,
                               const ViewerExportOptions& options);

}  // namespace nephele
