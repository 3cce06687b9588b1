// vdb_export.h: the density field of Eq. 1 as an OpenVDB volume that Blender, Houdini and other
// tools open. (OpenVDB itself is called only by the OpenVDB module, io/vdb_api.h.)
#pragma once

#include "nephele/core/model.h"

#include <cstdint>
#include <optional>
#include <string>

namespace nephele {

struct VdbExportOptions {
    // Cubic voxels of this size (km, --voxel-size); default: the renderer's lattice spacing
    // (horizontally the pixel size, vertically from the thin metaballs: flat voxels).
    std::optional<float> voxelKm;
    // The grid's values are Eq. 1's density times this (per km per unit density), i.e. the
    // extinction coefficient in 1/km; default: the renderer's default extinction for the model
    // (defaultExtinction, core/volume.h). 1 writes the bare density.
    std::optional<float> extinction;
};

// Throws UsageError naming --voxel-size or --extinction when set and not a positive number; exportVdb
// runs it too.
void checkVdbExportOptions(const VdbExportOptions& options);

struct VdbExportStats {
    int64_t activeVoxels = 0;
    float voxelKm = 0, voxelZKm = 0;  // the grid's voxel size (vertical: from the thin metaballs)
    float extinction = 0;             // the factor applied (per km per unit density)
    float maxDensity = 0;             // Eq. 1's largest value at a voxel
    float maxExtinction = 0;          // the grid's largest value, 1/km
    // The voxels' sum times their volume (what a trilinear renderer integrates) over Eq. 1's exact
    // integral above the ground, before the detail factor: about 1 when the voxels resolve the
    // metaballs; off by more when coarse voxels step over thin ones or straddle the ground.
    float massKept = 1;
};

// Writes a FloatGrid named "density" (a fog volume, only voxels with a value > 0 active) holding
// the extinction coefficient in 1/km (Eq. 1's density times options.extinction), in world
// kilometres, right-handed and z up: x east, y north (the image's rows run south), z the height
// above the ground, vertical_scale applied. Voxel (i, j, k) is centred at (i hx, j hx, k hz).
// Metadata: units = km (lengths), values = "extinction", value_units = "1/km",
// extinction_per_density = the factor. Atomic. Throws Error naming path, or naming --voxel-size
// when the voxels are so coarse that none falls inside a metaball.
VdbExportStats exportVdb(const CloudModel& model, const std::string& path, const VdbExportOptions& options = {});

// The grid's value (1/km) at world point (x east, y north, z up; km) read back from a file written by
// exportVdb, by trilinear interpolation (for tests and checks). Throws Error naming path.
float sampleVdb(const std::string& path, double x, double y, double z);

}  // namespace nephele
