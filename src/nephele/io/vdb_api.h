// vdb_api.h: the interface of the OpenVDB module (src/modules/vdb_module.cpp,
// libnephele_vdb.so), which alone links OpenVDB and is opened on first use (util/module.h).
// Plain data only: an opaque grid handle, voxel coordinates and values, C strings and statuses
// instead of exceptions. What goes into the grid (Eq. 1, the detail factor) is vdb_export.cpp's.
#pragma once

#include <cstdint>

extern "C" {

// Change it with any change of the struct below.
#define NEPHELE_VDB_API_VERSION 1u
#define NEPHELE_VDB_API_ENTRY "nephele_vdb_api"

// A status is 0 on success; on failure, lastError() says why (OpenVDB's message) until the
// thread's next call.
struct NepheleVdbApi {
    uint32_t version;  // NEPHELE_VDB_API_VERSION
    const char* (*lastError)();
    // An empty FloatGrid (background 0) named name, a fog volume, whose voxel (i, j, k) is
    // centred at (i hx, j hx, k hz); null on failure.
    void* (*createGrid)(const char* name, double hx, double hz);
    void (*destroyGrid)(void* grid);
    void (*stringMeta)(void* grid, const char* key, const char* value);
    void (*floatMeta)(void* grid, const char* key, float value);
    // Adds v to voxel (i, j, k) and makes it active; returns its new value.
    float (*add)(void* grid, int i, int j, int k, float v);
    // Replaces the value of each active voxel, in the grid's order, by f(context, ijk, value).
    void (*mapActive)(void* grid, float (*f)(void* context, const int32_t ijk[3], float value), void* context);
    int64_t (*activeVoxels)(void* grid);
    // Writes the grid to path (status 1), then reads it back and compares its active voxel
    // count (status 2: a short file, since OpenVDB's writer does not report failed writes).
    int (*write)(void* grid, const char* path);
    // The value at world point (x, y, z) of the float grid named name in the file at path, by
    // trilinear interpolation. Status 1: OpenVDB cannot read it; 2: that grid is not a float
    // grid; 3: another failure.
    int (*sample)(const char* path, const char* name, double x, double y, double z, float* value);
};

// The entry point: the module's table, or null when version is not its own. Initialises
// OpenVDB first.
// Declared as returning const void*: the type util/module.cpp calls every entry point through.
const void* nephele_vdb_api(uint32_t version);
}
