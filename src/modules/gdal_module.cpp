// The GDAL module (libnephele_gdal.so): nephele's calls into GDAL behind io/gdal_api.h. It
// links GDAL, not nephele_lib, and throws nothing: GDAL reports by status and messages.
#include "nephele/io/gdal_api.h"

#include <memory>
#include <string>
#include <vector>

#include <gdal_priv.h>
#include <ogr_spatialref.h>

namespace {

GDALDataType toGdal(int type) {
    switch (type) {
        case NG_U8:
            return GDT_Byte;
        case NG_U16:
            return GDT_UInt16;
        case NG_I16:
            return GDT_Int16;
        case NG_U32:
            return GDT_UInt32;
        case NG_I32:
            return GDT_Int32;
        case NG_F32:
            return GDT_Float32;
        default:
            return GDT_Float64;
    }
}

int fromGdal(GDALDataType type) {
    switch (type) {
        case GDT_Byte:
            return NG_U8;
        case GDT_UInt16:
            return NG_U16;
        case GDT_Int16:
            return NG_I16;
        case GDT_UInt32:
            return NG_U32;
        case GDT_Int32:
            return NG_I32;
        case GDT_Float32:
            return NG_F32;
        case GDT_Float64:
            return NG_F64;
        default:
            return NG_OTHER;
    }
}

GDALDataset* dataset(void* handle) { return static_cast<GDALDataset*>(handle); }

// The captures pushed on this thread, innermost last.
thread_local std::vector<std::unique_ptr<std::string>> captures;

void CPL_STDCALL captureHandler(CPLErr level, CPLErrorNum, const char* msg) {
    auto* message = static_cast<std::string*>(CPLGetErrorHandlerUserData());
    if (message && level >= CE_Failure && message->empty() && msg) *message = msg;
}

void pushCapture() {
    captures.push_back(std::make_unique<std::string>());
    CPLPushErrorHandlerEx(&captureHandler, captures.back().get());
}

void popCapture() {
    CPLPopErrorHandler();
    if (!captures.empty()) captures.pop_back();
}

const char* captured() { return captures.empty() ? "" : captures.back()->c_str(); }

void* open(const char* name) { return GDALDataset::Open(name, GDAL_OF_RASTER | GDAL_OF_READONLY); }

int createMem(int width, int height, int bands, int type, void** out) {
    *out = nullptr;
    GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
    if (!mem) return 1;
    *out = mem->Create("", width, height, bands, toGdal(type), nullptr);
    return *out ? 0 : 2;
}

void close(void* ds) {
    if (ds) GDALClose(GDALDataset::ToHandle(dataset(ds)));
}

void size(void* ds, int* width, int* height, int* bands) {
    *width = dataset(ds)->GetRasterXSize();
    *height = dataset(ds)->GetRasterYSize();
    *bands = dataset(ds)->GetRasterCount();
}

GDALMajorObject* object(void* ds, int band) {
    return band == 0 ? static_cast<GDALMajorObject*>(dataset(ds)) : dataset(ds)->GetRasterBand(band);
}

const char* metadataEntry(void* ds, int band, const char* domain, int index) {
    char** md = object(ds, band)->GetMetadata(domain ? domain : "");
    for (int i = 0; md && md[i]; ++i)
        if (i == index) return md[i];
    return nullptr;
}

const char* metadataItem(void* ds, int band, const char* key) { return object(ds, band)->GetMetadataItem(key); }

int colour(void* ds, int band) {
    switch (dataset(ds)->GetRasterBand(band)->GetColorInterpretation()) {
        case GCI_Undefined:
            return NG_COLOUR_UNDEFINED;
        case GCI_RedBand:
            return NG_COLOUR_RED;
        case GCI_GreenBand:
            return NG_COLOUR_GREEN;
        case GCI_BlueBand:
            return NG_COLOUR_BLUE;
        case GCI_AlphaBand:
            return NG_COLOUR_ALPHA;
        default:
            return NG_COLOUR_OTHER;
    }
}

void bandInfo(void* ds, int index, NepheleGdalBand* out) {
    GDALRasterBand* band = dataset(ds)->GetRasterBand(index);
    const GDALDataType type = band->GetRasterDataType();
    out->type = fromGdal(type);
    out->typeName = GDALGetDataTypeName(type);
    out->allValid = (band->GetMaskFlags() & GMF_ALL_VALID) ? 1 : 0;
    out->scale = band->GetScale(&out->hasScale);
    out->offset = band->GetOffset(&out->hasOffset);
    out->noData = band->GetNoDataValue(&out->hasNoData);
    GDALColorTable* palette = band->GetColorTable();
    out->paletteEntries = palette ? palette->GetColorEntryCount() : -1;
    out->unitType = band->GetUnitType() ? band->GetUnitType() : "";
}

int paletteEntry(void* ds, int band, int entry, short rgba[4]) {
    GDALColorTable* palette = dataset(ds)->GetRasterBand(band)->GetColorTable();
    const GDALColorEntry* c = palette ? palette->GetColorEntry(entry) : nullptr;
    if (!c) return 1;
    rgba[0] = c->c1, rgba[1] = c->c2, rgba[2] = c->c3, rgba[3] = c->c4;
    return 0;
}

int read(void* ds, int index, int mask, int type, void* out, int outWidth, int outHeight, int bilinear) {
    GDALRasterBand* band = dataset(ds)->GetRasterBand(index);
    if (mask) band = band->GetMaskBand();
    GDALRasterIOExtraArg extra;
    INIT_RASTERIO_EXTRA_ARG(extra);
    if (bilinear) extra.eResampleAlg = GRIORA_Bilinear;
    return band->RasterIO(GF_Read, 0, 0, band->GetXSize(), band->GetYSize(), out, outWidth, outHeight, toGdal(type), 0,
                          0, bilinear ? &extra : nullptr) == CE_None
               ? 0
               : 1;
}

int write(void* ds, int index, int type, const void* data) {
    GDALRasterBand* band = dataset(ds)->GetRasterBand(index);
    const int w = band->GetXSize(), h = band->GetYSize();
    return band->RasterIO(GF_Write, 0, 0, w, h, const_cast<void*>(data), w, h, toGdal(type), 0, 0, nullptr) == CE_None
               ? 0
               : 1;
}

void geo(void* ds, NepheleGdalGeo* out) {
    *out = NepheleGdalGeo{};
    out->hasTransform = dataset(ds)->GetGeoTransform(out->transform) == CE_None ? 1 : 0;
    const OGRSpatialReference* srs = dataset(ds)->GetSpatialRef();
    if (!srs) return;
    out->hasSrs = 1;
    out->geographic = srs->IsGeographic() ? 1 : 0;
    out->projected = srs->IsProjected() ? 1 : 0;
    out->linearUnits = out->projected ? srs->GetLinearUnits() : 1.0;
    out->authority = srs->GetAuthorityName(nullptr);
    out->code = srs->GetAuthorityCode(nullptr);
    out->name = srs->GetName();
    thread_local std::string proj4;  // valid until this thread's next geo()
    char* text = nullptr;
    proj4 = srs->exportToProj4(&text) == OGRERR_NONE && text ? text : "";
    CPLFree(text);
    out->proj4 = proj4.c_str();
}

void* fileOpen(const char* file, uint64_t* size) {
    VSIStatBufL stat;
    if (VSIStatL(file, &stat) != 0 || !VSI_ISREG(stat.st_mode)) return nullptr;
    *size = uint64_t(stat.st_size);
    return VSIFOpenL(file, "rb");
}

size_t fileRead(void* file, uint64_t offset, void* out, size_t n) {
    auto* f = static_cast<VSILFILE*>(file);
    if (VSIFSeekL(f, vsi_l_offset(offset), SEEK_SET) != 0) return 0;
    return VSIFReadL(out, 1, n, f);
}

void fileClose(void* file) { VSIFCloseL(static_cast<VSILFILE*>(file)); }

int memFile(const char* name, const void* bytes, uint64_t size) {
    VSILFILE* f = VSIFileFromMemBuffer(name, static_cast<GByte*>(const_cast<void*>(bytes)), vsi_l_offset(size), FALSE);
    if (!f) return 1;
    VSIFCloseL(f);
    return 0;
}

void unlink(const char* name) { VSIUnlink(name); }

}  // namespace

extern "C" __attribute__((visibility("default"))) const void* nephele_gdal_api(uint32_t version) {
    static const NepheleGdalApi api = [] {
        GDALAllRegister();
        return NepheleGdalApi{NEPHELE_GDAL_API_VERSION,
                              pushCapture,
                              popCapture,
                              captured,
                              open,
                              createMem,
                              close,
                              size,
                              metadataEntry,
                              metadataItem,
                              colour,
                              bandInfo,
                              paletteEntry,
                              read,
                              write,
                              geo,
                              fileOpen,
                              fileRead,
                              fileClose,
                              memFile,
                              unlink};
    }();
    return version == NEPHELE_GDAL_API_VERSION ? &api : nullptr;
}
