// vdb_export.h: the density field of Eq. 1 as an OpenVDB volume that Blender, Houdini and other
// tools open. (OpenVDB's headers are slow to compile: they stay inside vdb_export.cpp.)
#pragma once

#include "nephele/core/model.h"

#include <cstdint>
#include <optional>
#include <string>

namespace nephele {

struct VdbExportOptions {
    std::optional<float> voxelKm;  // horizontal voxel size (--voxel-size); default: the renderer's (the pixel size)
};

// Throws UsageError naming --voxel-size when it is set and not a positive number; exportVdb
// runs it too.
void checkVdbExportOptions(const VdbExportOptions& options);

struct VdbExportStats {
    int64_t activeVoxels = 0;
    float voxelKm = 0, voxelZKm = 0;  // the grid's voxel size (vertical: from the thin metaballs)
    float maxDensity = 0;
};

// Writes a FloatGrid named "density" (a fog volume, only voxels with density > 0 active) in
// world kilometres, right-handed and z up: x east, y north (the image's rows run south), z the
// height above the ground, vertical_scale applied. Voxel (i, j, k) is centred at
// (i hx, j hx, k hz). Atomic. Throws Error naming path.
VdbExportStats exportVdb(const CloudModel& model, const std::string& path, const VdbExportOptions& options = {});

// Density at world point (x east, y north, z up; km) read back from a file written by
// exportVdb, by trilinear interpolation (for tests and checks). Throws Error naming path.
float sampleVdb(const std::string& path, double x, double y, double z);

}  // namespace nephele
