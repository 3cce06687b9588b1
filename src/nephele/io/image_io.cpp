#include "nephele/io/image_io.h"

#include "nephele/io/gdal_session.h"
#include "nephele/io/georef.h"
#include "nephele/io/netcdf_header.h"
#include "nephele/util/error.h"
#include "nephele/util/limits.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <gdal_priv.h>

namespace nephele {

using gdal::DatasetPtr;
using gdal::ErrorCapture;
using gdal::registerGdal;

namespace {

float luma(double r, double g, double b) { return float(0.2126 * r + 0.7152 * g + 0.0722 * b); }

struct BandSet {
    GDALRasterBand* grey = nullptr;
    GDALRasterBand* red = nullptr;
    GDALRasterBand* green = nullptr;
    GDALRasterBand* blue = nullptr;
};

BandSet pickBands(GDALDataset& ds, const std::string& name) {
    BandSet bands;
    int count = ds.GetRasterCount();
    for (int b = 1; b <= count; ++b) {
        GDALRasterBand* band = ds.GetRasterBand(b);
        switch (band->GetColorInterpretation()) {
            case GCI_RedBand:
                bands.red = band;
                break;
            case GCI_GreenBand:
                bands.green = band;
                break;
            case GCI_BlueBand:
                bands.blue = band;
                break;
            default:
                break;
        }
    }
    if (bands.red && bands.green && bands.blue) return bands;
    bands = {};
    if (count == 3 || count == 4) {
        GDALColorInterp c4 = count == 4 ? ds.GetRasterBand(4)->GetColorInterpretation() : GCI_AlphaBand;
        if (c4 == GCI_AlphaBand || c4 == GCI_Undefined) {
            bands.red = ds.GetRasterBand(1);
            bands.green = ds.GetRasterBand(2);
            bands.blue = ds.GetRasterBand(3);
            return bands;
        }
    }
    bands.grey = ds.GetRasterBand(1);
    if (count > 2 && ds.GetRasterBand(2)->GetColorInterpretation() != GCI_AlphaBand)
        throw fileError(name, fmt::format("has {} bands that are not RGB(A); nephele reads one grey band, "
                                          "an RGB(A) image or one NetCDF variable (NETCDF:\"file.nc\":var)",
                                          count));
    return bands;
}

Image resampleImage(const Image& src, int w, int h);

// Reverses the order of the rows of a row-major raster of width w (and of its mask).
template <typename T>
void flipRows(std::vector<T>& values, std::vector<uint8_t>& valid, int w) {
    const size_t width = size_t(w), rows = values.size() / width;
    for (size_t y = 0; y < rows / 2; ++y) {
        std::swap_ranges(values.begin() + ptrdiff_t(y * width), values.begin() + ptrdiff_t((y + 1) * width),
                         values.begin() + ptrdiff_t((rows - 1 - y) * width));
        std::swap_ranges(valid.begin() + ptrdiff_t(y * width), valid.begin() + ptrdiff_t((y + 1) * width),
                         valid.begin() + ptrdiff_t((rows - 1 - y) * width));
    }
}

// georef: look for the file's georeferencing (none for rasters made in memory).
Image loadDataset(GDALDataset& ds, const std::string& name, const LoadOptions& options, bool georef = true) {
    const int srcW = ds.GetRasterXSize(), srcH = ds.GetRasterYSize();
    if (ds.GetRasterCount() == 0) {
        char** sub = ds.GetMetadata("SUBDATASETS");
        std::string hint;
        for (int i = 0; sub && sub[i]; ++i) {
            std::string entry = sub[i];
            if (entry.find("_NAME=") != std::string::npos) hint += "\n  " + entry.substr(entry.find('=') + 1);
        }
        if (!hint.empty()) throw fileError(name, "holds several variables; name one, for example:" + hint);
        throw fileError(name, "has no raster band");
    }
    if (srcW <= 0 || srcH <= 0) throw fileError(name, fmt::format("image is {}x{} pixels", srcW, srcH));
    int64_t srcPixels = int64_t(srcW) * srcH;
    if (srcPixels > options.maxPixels)
        throw fileError(name, fmt::format("image is {}x{} pixels ({:.1f} Mpx), over the limit of {:.1f} Mpx; "
                                          "raise it with --max-pixels",
                                          srcW, srcH, srcPixels / 1e6, options.maxPixels / 1e6));
    // The decoded bands (up to 4 read as float) plus the intensities and the valid mask.
    requireMemory(fmt::format("reading {} ({} x {} pixels)", name, srcW, srcH), uint64_t(srcPixels) * 21);
    const int w = srcW, h = srcH;
    auto read = [&](GDALRasterBand* band, GDALDataType type, void* out) {
        ErrorCapture errors;
        if (band->RasterIO(GF_Read, 0, 0, srcW, srcH, out, w, h, type, 0, 0, nullptr) != CE_None)
            throw fileError(name, "cannot read pixels: " + errors.message());
    };

    Image img = makeImage(w, h, 0.0f);
    const size_t n = img.size();
    BandSet bands = pickBands(ds, name);
    GDALRasterBand* first = bands.grey ? bands.grey : bands.red;

    // Validity from GDAL's mask (alpha band, NoData, per-dataset masks).
    int maskFlags = first->GetMaskFlags();
    if (!(maskFlags & GMF_ALL_VALID)) {
        std::vector<uint8_t> mask(n);
        read(first->GetMaskBand(), GDT_Byte, mask.data());
        for (size_t i = 0; i < n; ++i) img.valid[i] = mask[i] > 127 ? 1 : 0;
    }

    GDALColorTable* palette = bands.grey ? bands.grey->GetColorTable() : nullptr;
    GDALDataType type = first->GetRasterDataType();
    int hasScale = 0, hasOffset = 0;
    double scale = first->GetScale(&hasScale), offset = first->GetOffset(&hasOffset);
    bool scaled = (hasScale && scale != 1.0) || (hasOffset && offset != 0.0);
    bool isInteger8or16 = type == GDT_Byte || type == GDT_UInt16 || type == GDT_Int16;

    if (palette && (type == GDT_Byte || type == GDT_UInt16)) {
        // Palette: each entry's colour to luma; entries with alpha 0 are masked.
        std::vector<uint16_t> idx(n);
        read(bands.grey, GDT_UInt16, idx.data());
        int entries = palette->GetColorEntryCount();
        std::vector<float> value(std::max(entries, 1), 0.0f);
        std::vector<uint8_t> opaque(std::max(entries, 1), 1);
        for (int e = 0; e < entries; ++e) {
            const GDALColorEntry* c = palette->GetColorEntry(e);
            value[e] = luma(c->c1, c->c2, c->c3) / 255.0f;
            opaque[e] = c->c4 != 0;
        }
        for (size_t i = 0; i < n; ++i) {
            if (idx[i] >= entries) {
                img.valid[i] = 0;
                continue;
            }
            img.pixels[i] = value[idx[i]];
            if (!opaque[idx[i]]) img.valid[i] = 0;
        }
        img.conversion = "palette expanded, Rec. 709 luma of the entries' RGB / 255";
    } else if (isInteger8or16 && !scaled) {
        // Integer data: a fixed linear rule per type.
        double lo = type == GDT_Int16 ? -32768.0 : 0.0;
        double range = type == GDT_Byte ? 255.0 : 65535.0;
        const char* rule = type == GDT_Byte ? "v / 255" : type == GDT_UInt16 ? "v / 65535" : "(v + 32768) / 65535";
        std::vector<float> buf(n);
        auto toUnit = [&](float v) { return float((v - lo) / range); };
        if (bands.grey) {
            read(bands.grey, GDT_Float32, img.pixels.data());
            for (auto& v : img.pixels) v = toUnit(v);
            img.conversion = fmt::format("grey {}", rule);
        } else {
            read(bands.red, GDT_Float32, buf.data());
            for (size_t i = 0; i < n; ++i) img.pixels[i] = 0.2126f * toUnit(buf[i]);
            read(bands.green, GDT_Float32, buf.data());
            for (size_t i = 0; i < n; ++i) img.pixels[i] += 0.7152f * toUnit(buf[i]);
            read(bands.blue, GDT_Float32, buf.data());
            for (size_t i = 0; i < n; ++i) img.pixels[i] += 0.0722f * toUnit(buf[i]);
            img.conversion = fmt::format("Rec. 709 luma 0.2126 R + 0.7152 G + 0.0722 B of {}", rule);
        }
    } else {
        // Float or calibrated data: physical values, mapped linearly from their range.
        if (!bands.grey) throw fileError(name, "colour bands of float data are not supported; give one band");
        std::vector<double> v(n);
        read(bands.grey, GDT_Float64, v.data());
        int hasNoData = 0;
        double noData = bands.grey->GetNoDataValue(&hasNoData);
        double lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < n; ++i) {
            double x = v[i];
            if (!std::isfinite(x) || (hasNoData && x == noData)) {
                img.valid[i] = 0;
                continue;
            }
            if (scaled) x = x * (hasScale ? scale : 1.0) + (hasOffset ? offset : 0.0);
            v[i] = x;
            if (img.valid[i]) {
                lo = std::min(lo, x);
                hi = std::max(hi, x);
            }
        }
        if (!(lo <= hi)) throw fileError(name, "has no valid pixel: every value is NaN, Inf or NoData");
        if (options.valueRange) std::tie(lo, hi) = *options.valueRange;
        double span = hi - lo;
        for (size_t i = 0; i < n; ++i) {
            if (!img.valid[i]) continue;
            img.pixels[i] = span != 0 ? float(std::clamp((v[i] - lo) / span, 0.0, 1.0)) : 0.5f;
        }
        img.conversion =
            fmt::format("{} values mapped linearly: {:.6g} -> 0, {:.6g} -> 1", GDALGetDataTypeName(type), lo, hi);
    }
    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(img.pixels[i])) img.valid[i] = 0, img.pixels[i] = 0;

    if (georef) {
        if (netcdfRowsSouthUp(name, srcW, srcH)) flipRows(img.pixels, img.valid, w);  // north at row 0
        img.geo = geoFromTransform(ds);
        if (!img.geo.pixelSizeKm) img.geo = geoFromLatLonVariables(name, srcW, srcH);
    }
    if (options.resampleTo) {
        auto [rw, rh] = *options.resampleTo;
        if (rw <= 0 || rh <= 0 || int64_t(rw) * rh > options.maxPixels)
            throw fileError(name, fmt::format("cannot resample to {}x{} pixels", rw, rh));
        if (rw != w || rh != h) img = resampleImage(img, rw, rh);
    }
    return img;
}

// Bilinear resampling (antialiased when shrinking) of intensities and mask through a GDAL
// in-memory dataset; a pixel stays valid when at least half of what it draws from was valid.
Image resampleImage(const Image& src, int w, int h) {
    GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
    if (!mem) throw Error("GDAL has no MEM driver");
    DatasetPtr ds(mem->Create("", src.width, src.height, 2, GDT_Float32, nullptr));
    if (!ds) throw Error("cannot create a GDAL in-memory dataset");
    std::vector<float> valid(src.size());
    for (size_t i = 0; i < src.size(); ++i) valid[i] = src.valid[i] ? 1.0f : 0.0f;
    std::vector<float> weighted(src.size());
    for (size_t i = 0; i < src.size(); ++i) weighted[i] = src.valid[i] ? src.pixels[i] : 0.0f;
    ErrorCapture errors;
    auto io = [&](int band, GDALRWFlag flag, float* data, int bw, int bh, GDALRasterIOExtraArg* extra) {
        if (ds->GetRasterBand(band)->RasterIO(flag, 0, 0, src.width, src.height, data, bw, bh, GDT_Float32, 0, 0,
                                              extra) != CE_None)
            throw Error("resampling failed: " + errors.message());
    };
    io(1, GF_Write, weighted.data(), src.width, src.height, nullptr);
    io(2, GF_Write, valid.data(), src.width, src.height, nullptr);
    GDALRasterIOExtraArg extra;
    INIT_RASTERIO_EXTRA_ARG(extra);
    extra.eResampleAlg = GRIORA_Bilinear;
    Image out = makeImage(w, h);
    std::vector<float> outValid(out.size());
    io(1, GF_Read, out.pixels.data(), w, h, &extra);
    io(2, GF_Read, outValid.data(), w, h, &extra);
    for (size_t i = 0; i < out.size(); ++i) {
        // Normalised by the valid weight, so masked pixels do not darken their neighbours.
        out.valid[i] = outValid[i] >= 0.5f ? 1 : 0;
        out.pixels[i] = outValid[i] > 0 ? std::clamp(out.pixels[i] / outValid[i], 0.0f, 1.0f) : 0.0f;
    }
    out.geo = src.geo;
    if (out.geo.pixelSizeKm) *out.geo.pixelSizeKm *= std::sqrt(double(src.width) * src.height / (double(w) * h));
    out.conversion = src.conversion + fmt::format(", resampled bilinearly to {}x{}", w, h);
    return out;
}

// Refuses a classic NetCDF header whose counts its file cannot hold before libnetcdf allocates
// from them (netcdf_header.h says why).
void checkNetcdfHeader(const std::string& gdalName, const std::string& shownName) {
    std::string file = fileOfImageName(gdalName);
    VSIStatBufL stat;
    if (VSIStatL(file.c_str(), &stat) != 0 || !VSI_ISREG(stat.st_mode)) return;
    VSILFILE* f = VSIFOpenL(file.c_str(), "rb");
    if (!f) return;
    ReadAt read = [f](uint64_t offset, std::span<uint8_t> out) -> size_t {
        if (VSIFSeekL(f, vsi_l_offset(offset), SEEK_SET) != 0) return 0;
        return VSIFReadL(out.data(), 1, out.size(), f);
    };
    std::string problem = classicNetcdfHeaderProblem(read, uint64_t(stat.st_size));
    VSIFCloseL(f);
    if (!problem.empty()) throw fileError(shownName, problem);
}

DatasetPtr openDataset(const std::string& gdalName, const std::string& shownName) {
    registerGdal();
    checkNetcdfHeader(gdalName, shownName);
    ErrorCapture errors;
    DatasetPtr ds(GDALDataset::Open(gdalName.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
    if (!ds) {
        std::string msg = errors.message("not recognized as a supported file format");
        if (msg.find("not recognized as a supported file format") != std::string::npos ||
            msg.find("not recognised") != std::string::npos)
            msg = "not an image nephele can read (GDAL recognises no raster format in it)";
        // Drivers often start with the file's name, which fileError already gives.
        for (const std::string& name : {gdalName + ": ", shownName + ": "})
            if (msg.rfind(name, 0) == 0) msg = msg.substr(name.size());
        throw fileError(shownName, msg);
    }
    return ds;
}

}  // namespace

namespace {

// The checks GDAL's messages do not make clear: a missing file, a folder, an empty file.
void checkImageFile(const std::string& path) {
    std::string file = fileOfImageName(path);
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) throw fileError(path, "file not found");
    if (std::filesystem::is_directory(file, ec)) throw fileError(path, "is a folder, not an image");
    if (file == path && std::filesystem::file_size(file, ec) == 0) throw fileError(path, "file is empty");
}

}  // namespace

Image loadImage(const std::string& path, const LoadOptions& options) {
    checkImageFile(path);
    DatasetPtr ds = openDataset(path, path);
    return loadDataset(*ds, path, options);
}

Image loadImageFromMemory(std::span<const uint8_t> bytes, const std::string& name, const LoadOptions& options) {
    if (bytes.empty()) throw fileError(name, "file is empty");
    registerGdal();
    static std::atomic<int> counter{0};
    std::string ext = std::filesystem::path(name).extension().string();
    std::string vsiName = fmt::format("/vsimem/nephele_{}{}", counter++, ext);
    VSILFILE* f =
        VSIFileFromMemBuffer(vsiName.c_str(), const_cast<GByte*>(bytes.data()), vsi_l_offset(bytes.size()), FALSE);
    if (!f) throw fileError(name, "cannot map bytes into memory");
    VSIFCloseL(f);
    struct Unlink {
        std::string n;
        ~Unlink() { VSIUnlink(n.c_str()); }
    } unlink{vsiName};
    DatasetPtr ds = openDataset(vsiName, name);
    return loadDataset(*ds, name, options);
}

Image loadImageFromRaster(const RasterView& raster, const std::string& name, const LoadOptions& options) {
    if (raster.width <= 0 || raster.height <= 0)
        throw fileError(name, fmt::format("image is {}x{} pixels", raster.width, raster.height));
    if (int64_t(raster.width) * raster.height > options.maxPixels)
        throw fileError(name, fmt::format("image is {}x{} pixels ({:.1f} Mpx), over the limit of {:.1f} Mpx; "
                                          "raise it with --max-pixels",
                                          raster.width, raster.height, double(raster.width) * raster.height / 1e6,
                                          options.maxPixels / 1e6));
    registerGdal();
    GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
    if (!mem) throw Error("GDAL has no MEM driver");
    GDALDataType type = GDT_Float64;
    switch (raster.type) {
        case SampleType::u8:
            type = GDT_Byte;
            break;
        case SampleType::u16:
            type = GDT_UInt16;
            break;
        case SampleType::i16:
            type = GDT_Int16;
            break;
        case SampleType::u32:
            type = GDT_UInt32;
            break;
        case SampleType::i32:
            type = GDT_Int32;
            break;
        case SampleType::f32:
            type = GDT_Float32;
            break;
        case SampleType::f64:
            type = GDT_Float64;
            break;
    }
    ErrorCapture errors;
    DatasetPtr ds(mem->Create("", raster.width, raster.height, 1, type, nullptr));
    if (!ds) throw Error("cannot create a GDAL in-memory dataset: " + errors.message());
    if (ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, raster.width, raster.height, const_cast<void*>(raster.data),
                                       raster.width, raster.height, type, 0, 0, nullptr) != CE_None)
        throw fileError(name, "cannot read pixels: " + errors.message());
    return loadDataset(*ds, name, options, false);
}

std::array<Image, 3> loadImageChannels(const std::string& path, const LoadOptions& options) {
    Image grey = loadImage(path, options);  // validates the file and gives the mask
    std::array<Image, 3> out{grey, grey, grey};
    DatasetPtr ds = openDataset(path, path);
    BandSet bands = pickBands(*ds, path);
    const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
    if (w != grey.width || h != grey.height) return out;  // resampled: grey is what we have
    auto read = [&](GDALRasterBand* band, std::vector<float>& v) {
        ErrorCapture errors;
        v.resize(size_t(w) * size_t(h));
        if (band->RasterIO(GF_Read, 0, 0, w, h, v.data(), w, h, GDT_Float32, 0, 0, nullptr) != CE_None)
            throw fileError(path, "cannot read pixels: " + errors.message());
    };
    std::vector<float> v;
    GDALColorTable* palette = bands.grey ? bands.grey->GetColorTable() : nullptr;
    if (palette) {
        read(bands.grey, v);
        int entries = palette->GetColorEntryCount();
        for (size_t i = 0; i < v.size(); ++i) {
            int e = int(v[i]);
            if (e < 0 || e >= entries) continue;
            const GDALColorEntry* ce = palette->GetColorEntry(e);
            out[0].pixels[i] = float(ce->c1) / 255.0f;
            out[1].pixels[i] = float(ce->c2) / 255.0f;
            out[2].pixels[i] = float(ce->c3) / 255.0f;
        }
    } else if (bands.red) {
        GDALDataType type = bands.red->GetRasterDataType();
        if (type != GDT_Byte && type != GDT_UInt16) return out;
        const float range = type == GDT_Byte ? 255.0f : 65535.0f;
        GDALRasterBand* rgb[3] = {bands.red, bands.green, bands.blue};
        for (int c = 0; c < 3; ++c) {
            read(rgb[c], v);
            for (size_t i = 0; i < v.size(); ++i) out[size_t(c)].pixels[i] = v[i] / range;
        }
    }
    return out;
}

PhysicalBand loadPhysicalBand(const std::string& path, const LoadOptions& options) {
    Image mask = loadImage(path, options);  // checks the file, its size and gives NoData/NaN masks
    DatasetPtr ds = openDataset(path, path);
    GDALRasterBand* band = ds->GetRasterBand(1);
    PhysicalBand out;
    out.width = ds->GetRasterXSize();
    out.height = ds->GetRasterYSize();
    out.values.resize(size_t(out.width) * size_t(out.height));
    ErrorCapture errors;
    if (band->RasterIO(GF_Read, 0, 0, out.width, out.height, out.values.data(), out.width, out.height, GDT_Float64, 0,
                       0, nullptr) != CE_None)
        throw fileError(path, "cannot read pixels: " + errors.message());
    int hasScale = 0, hasOffset = 0;
    double scale = band->GetScale(&hasScale), offset = band->GetOffset(&hasOffset);
    for (double& v : out.values) v = v * (hasScale ? scale : 1.0) + (hasOffset ? offset : 0.0);
    if (netcdfRowsSouthUp(path, out.width, out.height)) {  // as loadImage does: north at row 0
        std::vector<uint8_t> unused(out.values.size());
        flipRows(out.values, unused, out.width);
    }
    out.valid = mask.valid;
    out.geo = mask.geo;
    if (mask.width != out.width) out.valid.assign(out.values.size(), 1);
    for (size_t i = 0; i < out.values.size(); ++i)
        if (!std::isfinite(out.values[i])) out.valid[i] = 0;
    // Units: the band's unit type, else a "units" metadata item (NetCDF's attribute).
    out.units = band->GetUnitType() ? band->GetUnitType() : "";
    if (out.units.empty()) {
        if (const char* u = band->GetMetadataItem("units")) out.units = u;
    }
    if (out.units.empty()) {
        char** md = band->GetMetadata();
        for (int i = 0; md && md[i]; ++i) {
            std::string item = md[i];
            size_t eq = item.find('=');
            if (eq != std::string::npos && item.substr(0, eq).size() >= 5 && item.substr(eq - 5, 5) == "units")
                out.units = item.substr(eq + 1);
        }
    }
    return out;
}

PaletteImage loadPaletteIndices(const std::string& path, const LoadOptions& options) {
    checkImageFile(path);
    DatasetPtr ds = openDataset(path, path);
    if (ds->GetRasterCount() != 1 || !ds->GetRasterBand(1)->GetColorTable())
        throw fileError(path, "not a one-band palette image; overlay colours are picked by palette index");
    PaletteImage out;
    out.width = ds->GetRasterXSize();
    out.height = ds->GetRasterYSize();
    if (int64_t(out.width) * out.height > options.maxPixels)
        throw fileError(path, fmt::format("image is {}x{} pixels, over the limit; raise it with --max-pixels",
                                          out.width, out.height));
    out.indices.resize(size_t(out.width) * out.height);
    ErrorCapture errors;
    if (ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, out.width, out.height, out.indices.data(), out.width, out.height,
                                       GDT_UInt16, 0, 0, nullptr) != CE_None)
        throw fileError(path, "cannot read pixels: " + errors.message());
    return out;
}

}  // namespace nephele
