// gdal_api.h: the interface of the GDAL module (src/modules/gdal_module.cpp, libnephele_gdal.so),
// which alone links GDAL and is opened on first use (util/module.h). Plain data only: opaque
// handles, buffers, sizes and C strings; statuses instead of exceptions. The module calls GDAL
// and nothing else: every rule of docs/input.md stays in image_io.cpp and georef.cpp.
#pragma once

#include <cstddef>
#include <cstdint>

extern "C" {

// Change it with any change of the structs below.
#define NEPHELE_GDAL_API_VERSION 2u
#define NEPHELE_GDAL_API_ENTRY "nephele_gdal_api"

// Sample types (GDAL's GDT_*): the buffers' types, and a band's (other: none of these).
enum NepheleGdalType { NG_OTHER = 0, NG_U8, NG_U16, NG_I16, NG_U32, NG_I32, NG_F32, NG_F64 };
// Colour interpretations (GDAL's GCI_*) that nephele tells apart.
enum NepheleGdalColour {
    NG_COLOUR_OTHER = 0,
    NG_COLOUR_UNDEFINED,
    NG_COLOUR_RED,
    NG_COLOUR_GREEN,
    NG_COLOUR_BLUE,
    NG_COLOUR_ALPHA
};

// What nephele reads of a band. Strings stay valid while the dataset is open.
struct NepheleGdalBand {
    int type;              // NepheleGdalType
    const char* typeName;  // GDAL's name of the band's type ("Float32")
    int allValid;          // the mask flags hold GMF_ALL_VALID
    int hasScale, hasOffset, hasNoData;
    double scale, offset, noData;
    int paletteEntries;    // -1: no colour table
    const char* unitType;  // "" when none
};

// A dataset's geotransform and spatial reference. Strings stay valid while it is open (null
// when absent).
struct NepheleGdalGeo {
    int hasTransform;  // GetGeoTransform succeeded
    double transform[6];
    int hasSrs, geographic, projected;
    double linearUnits;  // metres per unit (projected)
    const char* authority;
    const char* code;
    const char* name;
    const char* proj4;  // the SRS as PROJ.4 text ("" when it has none); valid until the next geo() on this thread
};

// Datasets and files are opaque handles; bands are numbered from 1. A status is 0 on success.
struct NepheleGdalApi {
    uint32_t version;  // NEPHELE_GDAL_API_VERSION
    // GDAL's messages on this thread go, while a capture is pushed, to it instead of stderr:
    // captured() is the first message of failure level since the innermost push ("" if none).
    void (*pushCapture)();
    void (*popCapture)();
    const char* (*captured)();
    // Opens any raster read-only (GDAL_OF_RASTER); null on failure.
    void* (*open)(const char* name);
    // An in-memory (MEM) dataset: 0, 1 when GDAL has no MEM driver, 2 when Create failed.
    int (*createMem)(int width, int height, int bands, int type, void** out);
    void (*close)(void* dataset);
    void (*size)(void* dataset, int* width, int* height, int* bands);
    // The index-th "KEY=VALUE" entry of a metadata domain (null: the default one) of band
    // (0: the dataset); null past the last.
    const char* (*metadataEntry)(void* dataset, int band, const char* domain, int index);
    // One metadata item of band (0: the dataset) in the default domain; null when absent.
    const char* (*metadataItem)(void* dataset, int band, const char* key);
    int (*colour)(void* dataset, int band);  // NepheleGdalColour
    void (*bandInfo)(void* dataset, int band, NepheleGdalBand* out);
    // Palette entry's c1..c4; status 1 when there is no such entry.
    int (*paletteEntry)(void* dataset, int band, int entry, short rgba[4]);
    // The whole band (mask != 0: its mask band) into out, outWidth x outHeight samples of type,
    // packed; resampled bilinearly when bilinear != 0 (else GDAL's default, nearest).
    int (*read)(void* dataset, int band, int mask, int type, void* out, int outWidth, int outHeight, int bilinear);
    // The whole band from data, width x height samples of type, packed.
    int (*write)(void* dataset, int band, int type, const void* data);
    void (*geo)(void* dataset, NepheleGdalGeo* out);
    // A regular file through GDAL's virtual file system (VSI): null when it is not one or does
    // not open; size is its size in bytes.
    void* (*fileOpen)(const char* file, uint64_t* size);
    // Up to n bytes at offset; the count read (0 when the seek fails).
    size_t (*fileRead)(void* file, uint64_t offset, void* out, size_t n);
    void (*fileClose)(void* file);
    // A /vsimem/ file over bytes (not copied, not freed); status 1 when it cannot be made.
    int (*memFile)(const char* name, const void* bytes, uint64_t size);
    void (*unlink)(const char* name);
};

// The entry point: the module's table, or null when version is not its own. Registers GDAL's
// drivers first.
// Declared as returning const void*: the type util/module.cpp calls every entry point through.
const void* nephele_gdal_api(uint32_t version);
}
