// viewer_globe.h: the globe in `nephele view` (docs/viewer.md, "The globe"): for a whole-Earth
// model the page ray-marches the globe renderer's shading (globe.cpp) in the browser, from what
// the library writes here: the globe's own density lattice in map space, the atmosphere's
// transmittance table, the sky light over the sun's elevation and the constants of the shading.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/core/volume.h"

#include <string>

namespace nephele {

// scene.js for a whole-Earth (equirectangular) model: the density lattice of renderGlobe
// (globeDensityLattice: 24 levels, at most options.volume.maxNodes nodes) to 8 bits of its
// maximum, the ground map in sRGB, earthTransmittance()'s table to 16 bits, the sky light
// (skyLight, with and without air) every 0.25 degrees of the sun's elevation, the atmosphere's
// coefficients, the globe's shading constants and render's globe defaults. Error for a model
// that does not wrap or has no metaballs.
struct GlobeSceneOptions {
    VolumeOptions volume;           // the density lattice (ViewerExportOptions')
    std::string title, groundName;  // shown by the page, the ground file for its render-flags line
};
struct GlobeLatticeStats {
    int nx = 0, ny = 0, nz = 0;  // density lattice nodes (8 bits each)
    Vec3 voxelKm;
};
std::string viewerGlobeScript(const CloudModel& model, const RgbImage& ground, const GlobeSceneOptions& options,
                              GlobeLatticeStats* stats = nullptr);

}  // namespace nephele
