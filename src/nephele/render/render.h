// render.h: images of a cloud model from any viewpoint with the sun anywhere (Eq. 3-5 of
// [Dobashi 1999]): single scattering of sunlight attenuated toward the sun and the eye, sky
// light, and a ground lit by the sun and shadowed by the clouds. See docs/rendering.md.
#pragma once

#include "nephele/core/image.h"
#include "nephele/core/model.h"
#include "nephele/render/render_options.h"

namespace nephele {

// Renders model over ground (its size sets only the texture resolution); View::globe goes to
// renderGlobe (globe.h). With a cache, the lattices of a model rendered before are reused.
RenderResult renderModel(const CloudModel& model, const RgbImage& ground, const RenderOptions& options,
                         RenderCache* cache = nullptr);

}  // namespace nephele
