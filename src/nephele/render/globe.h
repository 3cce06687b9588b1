// globe.h: the whole Earth from space (the paper's Fig. 8): a whole-Earth model's metaballs on
// the sphere at their heights, the ground map, the atmosphere (atmosphere.h), the sun anywhere
// and the night side dark. renderModel (render.h) calls it for View::globe. See docs/globe.md.
#pragma once

#include "nephele/core/geo.h"
#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/render/render_options.h"

namespace nephele {

// The lattice the globe samples: 24 levels (the cloud layer is a film seen from orbit) and
// up to 40 M nodes, unless options fix the spacing.
VolumeOptions globeVolumeOptions(const CloudModel& model, const VolumeOptions& options);

// Renders an equirectangular model (MapProjection::Kind::equirectangular) over ground, an
// equirectangular reflectance map (any size; empty: grey). Throws Error for a planar model.
RenderResult renderGlobe(const CloudModel& model, const RgbImage& ground, const RenderOptions& options,
                         RenderCache* cache = nullptr);

}  // namespace nephele
