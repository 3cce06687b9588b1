// globe.h: the whole Earth from space (the paper's Fig. 8): a whole-Earth model's metaballs on
// the sphere at their heights, the ground map, the atmosphere (atmosphere.h), the sun anywhere
// and the night side dark. renderModel (render.h) calls it for View::globe. See docs/globe.md.
#pragma once

#include "nephele/core/geo.h"
#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/core/volume.h"
#include "nephele/render/render_options.h"

namespace nephele {

// The lattice the globe samples: 24 levels (the cloud layer is a film seen from orbit) and
// up to 40 M nodes, unless options fix the spacing.
VolumeOptions globeVolumeOptions(const CloudModel& model, const VolumeOptions& options);

// The clouds in the globe's map space, the density lattice renderGlobe samples: x and y are map
// pixels times the model's pixel size (km; x from the map's west edge, y from its top row), z the
// height (km); footprints across the map's edges on both sides (wrappedMetaballs), the detail
// field periodic in x. A geostationary model's lattice is in its disk's pixels, each column times
// the cosine of the satellite's zenith angle there. options as given (globeVolumeOptions gives
// the renderer's); the browser viewer draws it too (viewer_globe.h).
Lattice globeDensityLattice(const CloudModel& model, const VolumeOptions& options);

// What the globe's shading takes beyond the model (docs/globe.md), public so that the browser
// viewer's port reads the same numbers: toward a pole the density is blended into its zonal mean
// from kPoleBlendFromDeg to kPoleBlendToDeg of latitude, reading the ring at kPoleRingDeg nearer
// the pole; the column above a cloud sample is read at most kSunShiftMaxKm toward the sun, and
// divided by the sun's cosine of zenith angle, at least kMinSunCosine.
inline constexpr float kPoleBlendFromDeg = 80.0f, kPoleBlendToDeg = 88.0f, kPoleRingDeg = 84.0f;
inline constexpr float kSunShiftMaxKm = 150.0f, kMinSunCosine = 0.02f;

// Renders an equirectangular model (MapProjection::Kind::equirectangular) over ground, an
// equirectangular reflectance map (any size; empty: grey). Throws Error for a planar model.
RenderResult renderGlobe(const CloudModel& model, const RgbImage& ground, const RenderOptions& options,
                         RenderCache* cache = nullptr);

}  // namespace nephele
