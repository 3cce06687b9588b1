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

namespace nephele {

using gdal::api;
using gdal::bandInfo;
using gdal::DatasetPtr;
using gdal::ErrorCapture;
using gdal::sizeOf;

namespace {

float luma(double r, double g, double b) { return float(0.2126 * r + 0.7152 * g + 0.0722 * b); }

// Band numbers (from 1; 0: none).
struct BandSet {
    int grey = 0;
    int red = 0;
    int green = 0;
    int blue = 0;
};

BandSet pickBands(void* ds, const std::string& name) {
    BandSet bands;
    int count = sizeOf(ds).bands;
    for (int b = 1; b <= count; ++b) {
        switch (api().colour(ds, b)) {
            case NG_COLOUR_RED:
                bands.red = b;
                break;
            case NG_COLOUR_GREEN:
                bands.green = b;
                break;
            case NG_COLOUR_BLUE:
                bands.blue = b;
                break;
            default:
                break;
        }
    }
    if (bands.red && bands.green && bands.blue) return bands;
    bands = {};
    if (count == 3 || count == 4) {
        int c4 = count == 4 ? api().colour(ds, 4) : NG_COLOUR_ALPHA;
        if (c4 == NG_COLOUR_ALPHA || c4 == NG_COLOUR_UNDEFINED) {
            bands.red = 1;
            bands.green = 2;
            bands.blue = 3;
            return bands;
        }
    }
    bands.grey = 1;
    if (count > 2 && api().colour(ds, 2) != NG_COLOUR_ALPHA)
        throw fileError(name, fmt::format("has {} bands that are not RGB(A); nephele reads one grey band, "
                                          "an RGB(A) image or one NetCDF variable (NETCDF:\"file.nc\":var)",
                                          count));
    return bands;
}

Image resampleImage(const Image& src, int w, int h);

// Reverses the order of the rows of a row-major raster of width w; the second, of its mask too.
template <typename T>
void flipRows(std::vector<T>& values, int w) {
    const size_t width = size_t(w), rows = values.size() / width;
    for (size_t y = 0; y < rows / 2; ++y)
        std::swap_ranges(values.begin() + ptrdiff_t(y * width), values.begin() + ptrdiff_t((y + 1) * width),
                         values.begin() + ptrdiff_t((rows - 1 - y) * width));
}
template <typename T>
void flipRows(std::vector<T>& values, std::vector<uint8_t>& valid, int w) {
    flipRows(values, w);
    flipRows(valid, w);
}

// The checks of a dataset's header before any pixel is read: it has a band, a size within
// options.maxPixels, and the memory to decode it (up to 4 bands read as float plus the
// intensities and the valid mask).
void checkDataset(void* ds, const std::string& name, const LoadOptions& options) {
    const gdal::DatasetSize size = sizeOf(ds);
    const int srcW = size.width, srcH = size.height;
    if (size.bands == 0) {
        std::string hint;
        for (int i = 0; const char* sub = api().metadataEntry(ds, 0, "SUBDATASETS", i); ++i) {
            std::string entry = sub;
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
    requireMemory(fmt::format("reading {} ({} x {} pixels)", name, srcW, srcH), uint64_t(srcPixels) * 21);
}

// georef: look for the file's georeferencing (none for rasters made in memory); southUp, if given:
// whether the rows were turned north up (a south-up NetCDF).
Image loadDataset(void* ds, const std::string& name, const LoadOptions& options, bool georef = true,
                  bool* southUp = nullptr) {
    checkDataset(ds, name, options);
    const gdal::DatasetSize size = sizeOf(ds);
    const int srcW = size.width, srcH = size.height;
    const int w = srcW, h = srcH;
    auto read = [&](int band, bool mask, NepheleGdalType type, void* out) {
        ErrorCapture errors;
        if (api().read(ds, band, mask ? 1 : 0, type, out, w, h, 0) != 0)
            throw fileError(name, "cannot read pixels: " + errors.message());
    };

    Image img = makeImage(w, h, 0.0f);
    const size_t n = img.size();
    BandSet bands = pickBands(ds, name);
    const int first = bands.grey ? bands.grey : bands.red;
    const NepheleGdalBand info = bandInfo(ds, first);

    // Validity from GDAL's mask (alpha band, NoData, per-dataset masks).
    if (!info.allValid) {
        std::vector<uint8_t> mask(n);
        read(first, true, NG_U8, mask.data());
        for (size_t i = 0; i < n; ++i) img.valid[i] = mask[i] > 127 ? 1 : 0;
    }

    const bool palette = bands.grey && info.paletteEntries >= 0;
    const int type = info.type;
    const int hasScale = info.hasScale, hasOffset = info.hasOffset;
    const double scale = info.scale, offset = info.offset;
    bool scaled = (hasScale && scale != 1.0) || (hasOffset && offset != 0.0);
    bool isInteger8or16 = type == NG_U8 || type == NG_U16 || type == NG_I16;

    if (palette && (type == NG_U8 || type == NG_U16)) {
        // Palette: each entry's colour to luma; entries with alpha 0 are masked.
        std::vector<uint16_t> idx(n);
        read(bands.grey, false, NG_U16, idx.data());
        int entries = info.paletteEntries;
        std::vector<float> value(std::max(entries, 1), 0.0f);
        std::vector<uint8_t> opaque(std::max(entries, 1), 1);
        for (int e = 0; e < entries; ++e) {
            short c[4] = {0, 0, 0, 0};
            api().paletteEntry(ds, bands.grey, e, c);
            value[e] = luma(c[0], c[1], c[2]) / 255.0f;
            opaque[e] = c[3] != 0;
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
        double lo = type == NG_I16 ? -32768.0 : 0.0;
        double range = type == NG_U8 ? 255.0 : 65535.0;
        const char* rule = type == NG_U8 ? "v / 255" : type == NG_U16 ? "v / 65535" : "(v + 32768) / 65535";
        std::vector<float> buf(n);
        auto toUnit = [&](float v) { return float((v - lo) / range); };
        if (bands.grey) {
            read(bands.grey, false, NG_F32, img.pixels.data());
            for (auto& v : img.pixels) v = toUnit(v);
            img.conversion = fmt::format("grey {}", rule);
        } else {
            read(bands.red, false, NG_F32, buf.data());
            for (size_t i = 0; i < n; ++i) img.pixels[i] = 0.2126f * toUnit(buf[i]);
            read(bands.green, false, NG_F32, buf.data());
            for (size_t i = 0; i < n; ++i) img.pixels[i] += 0.7152f * toUnit(buf[i]);
            read(bands.blue, false, NG_F32, buf.data());
            for (size_t i = 0; i < n; ++i) img.pixels[i] += 0.0722f * toUnit(buf[i]);
            img.conversion = fmt::format("Rec. 709 luma 0.2126 R + 0.7152 G + 0.0722 B of {}", rule);
        }
    } else {
        // Float or calibrated data: physical values, mapped linearly from their range.
        if (!bands.grey) throw fileError(name, "colour bands of float data are not supported; give one band");
        std::vector<double> v(n);
        read(bands.grey, false, NG_F64, v.data());
        const int hasNoData = info.hasNoData;
        const double noData = info.noData;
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
        img.conversion = fmt::format("{} values mapped linearly: {:.6g} -> 0, {:.6g} -> 1", info.typeName, lo, hi);
    }
    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(img.pixels[i])) img.valid[i] = 0, img.pixels[i] = 0;

    if (georef) {
        const bool turn = netcdfRowsSouthUp(name, srcW, srcH);
        if (turn) flipRows(img.pixels, img.valid, w);  // north at row 0
        if (southUp) *southUp = turn;
        NepheleGdalGeo geo{};
        api().geo(ds, &geo);
        img.geo = geoFromTransform(geo, srcW, srcH);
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
    void* handle = nullptr;
    const int made = api().createMem(src.width, src.height, 2, NG_F32, &handle);
    DatasetPtr ds(handle);
    if (made == 1) throw Error("GDAL has no MEM driver");
    if (made != 0) throw Error("cannot create a GDAL in-memory dataset");
    std::vector<float> valid(src.size());
    for (size_t i = 0; i < src.size(); ++i) valid[i] = src.valid[i] ? 1.0f : 0.0f;
    std::vector<float> weighted(src.size());
    for (size_t i = 0; i < src.size(); ++i) weighted[i] = src.valid[i] ? src.pixels[i] : 0.0f;
    ErrorCapture errors;
    auto check = [&](int status) {
        if (status != 0) throw Error("resampling failed: " + errors.message());
    };
    check(api().write(ds.get(), 1, NG_F32, weighted.data()));
    check(api().write(ds.get(), 2, NG_F32, valid.data()));
    Image out = makeImage(w, h);
    std::vector<float> outValid(out.size());
    check(api().read(ds.get(), 1, 0, NG_F32, out.pixels.data(), w, h, 1));
    check(api().read(ds.get(), 2, 0, NG_F32, outValid.data(), w, h, 1));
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
    uint64_t size = 0;
    void* f = api().fileOpen(file.c_str(), &size);
    if (!f) return;
    ReadAt read = [f](uint64_t offset, std::span<uint8_t> out) -> size_t {
        return api().fileRead(f, offset, out.data(), out.size());
    };
    std::string problem = classicNetcdfHeaderProblem(read, size);
    api().fileClose(f);
    if (!problem.empty()) throw fileError(shownName, problem);
}

DatasetPtr openDataset(const std::string& gdalName, const std::string& shownName) {
    checkNetcdfHeader(gdalName, shownName);
    ErrorCapture errors;
    DatasetPtr ds(api().open(gdalName.c_str()));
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
    return loadDataset(ds.get(), path, options);
}

Image loadImageFromMemory(std::span<const uint8_t> bytes, const std::string& name, const LoadOptions& options) {
    if (bytes.empty()) throw fileError(name, "file is empty");
    static std::atomic<int> counter{0};
    std::string ext = std::filesystem::path(name).extension().string();
    std::string vsiName = fmt::format("/vsimem/nephele_{}{}", counter++, ext);
    if (api().memFile(vsiName.c_str(), bytes.data(), bytes.size()) != 0)
        throw fileError(name, "cannot map bytes into memory");
    struct Unlink {
        std::string n;
        ~Unlink() { api().unlink(n.c_str()); }
    } unlink{vsiName};
    DatasetPtr ds = openDataset(vsiName, name);
    return loadDataset(ds.get(), name, options);
}

Image loadImageFromRaster(const RasterView& raster, const std::string& name, const LoadOptions& options) {
    if (raster.width <= 0 || raster.height <= 0)
        throw fileError(name, fmt::format("image is {}x{} pixels", raster.width, raster.height));
    if (int64_t(raster.width) * raster.height > options.maxPixels)
        throw fileError(name, fmt::format("image is {}x{} pixels ({:.1f} Mpx), over the limit of {:.1f} Mpx; "
                                          "raise it with --max-pixels",
                                          raster.width, raster.height, double(raster.width) * raster.height / 1e6,
                                          options.maxPixels / 1e6));
    NepheleGdalType type = NG_F64;
    switch (raster.type) {
        case SampleType::u8:
            type = NG_U8;
            break;
        case SampleType::u16:
            type = NG_U16;
            break;
        case SampleType::i16:
            type = NG_I16;
            break;
        case SampleType::u32:
            type = NG_U32;
            break;
        case SampleType::i32:
            type = NG_I32;
            break;
        case SampleType::f32:
            type = NG_F32;
            break;
        case SampleType::f64:
            type = NG_F64;
            break;
    }
    ErrorCapture errors;
    void* handle = nullptr;
    const int made = api().createMem(raster.width, raster.height, 1, type, &handle);
    DatasetPtr ds(handle);
    if (made == 1) throw Error("GDAL has no MEM driver");
    if (made != 0) throw Error("cannot create a GDAL in-memory dataset: " + errors.message());
    if (api().write(ds.get(), 1, type, raster.data) != 0)
        throw fileError(name, "cannot read pixels: " + errors.message());
    return loadDataset(ds.get(), name, options, false);
}

std::array<Image, 3> loadImageChannels(const std::string& path, const LoadOptions& options) {
    // One dataset for the grey image (which validates the file and gives the mask) and the
    // colour bands, so that GDAL decodes the file once (its block cache holds the rows).
    checkImageFile(path);
    DatasetPtr ds = openDataset(path, path);
    bool flip = false;  // a south-up NetCDF: its rows are turned as loadDataset turned grey's and its mask
    Image grey = loadDataset(ds.get(), path, options, true, &flip);
    BandSet bands = pickBands(ds.get(), path);
    const gdal::DatasetSize size = sizeOf(ds.get());
    const int w = size.width, h = size.height;
    const int entries = bands.grey ? bandInfo(ds.get(), bands.grey).paletteEntries : -1;
    const int type = bands.red ? bandInfo(ds.get(), bands.red).type : NG_OTHER;
    // Resampled (grey is what we have), or neither a palette nor 8- or 16-bit colour: grey three times.
    if (w != grey.width || h != grey.height || (entries < 0 && type != NG_U8 && type != NG_U16))
        return {grey, grey, grey};
    // The channels share grey's mask and georeferencing; their pixels are read, not copied.
    std::vector<float> greyPixels = std::move(grey.pixels);
    grey.pixels.clear();
    std::array<Image, 3> out{grey, grey, grey};
    auto read = [&](int band, std::vector<float>& v) {
        ErrorCapture errors;
        v.resize(size_t(w) * size_t(h));
        if (api().read(ds.get(), band, 0, NG_F32, v.data(), w, h, 0) != 0)
            throw fileError(path, "cannot read pixels: " + errors.message());
        if (flip) flipRows(v, w);
    };
    if (entries >= 0) {
        std::vector<float> v;
        read(bands.grey, v);
        for (Image& c : out) c.pixels = greyPixels;  // an index outside the palette keeps its grey
        for (size_t i = 0; i < v.size(); ++i) {
            int e = int(v[i]);
            if (e < 0 || e >= entries) continue;
            short ce[4] = {0, 0, 0, 0};
            api().paletteEntry(ds.get(), bands.grey, e, ce);
            out[0].pixels[i] = float(ce[0]) / 255.0f;
            out[1].pixels[i] = float(ce[1]) / 255.0f;
            out[2].pixels[i] = float(ce[2]) / 255.0f;
        }
        return out;
    }
    const float range = type == NG_U8 ? 255.0f : 65535.0f;
    const int rgb[3] = {bands.red, bands.green, bands.blue};
    for (int c = 0; c < 3; ++c) {
        std::vector<float>& v = out[size_t(c)].pixels;
        read(rgb[c], v);
        for (float& x : v) x /= range;
    }
    return out;
}

bool loadImageRgb8(const std::string& path, const LoadOptions& options, int& width, int& height,
                   std::array<std::vector<uint8_t>, 3>& rgb) {
    if (options.resampleTo) return false;
    checkImageFile(path);
    DatasetPtr ds = openDataset(path, path);
    checkDataset(ds.get(), path, options);
    const BandSet bands = pickBands(ds.get(), path);
    if (!bands.red) return false;
    const int ids[3] = {bands.red, bands.green, bands.blue};
    // What loadImageChannels reads as v / 255 with nothing else to check: three 8-bit bands, no
    // scale or offset (loadDataset refuses those as float colour) and no mask (it reads one).
    for (int id : ids) {
        const NepheleGdalBand info = bandInfo(ds.get(), id);
        const bool scaled = (info.hasScale && info.scale != 1.0) || (info.hasOffset && info.offset != 0.0);
        if (info.type != NG_U8 || scaled || !info.allValid) return false;
    }
    const gdal::DatasetSize size = sizeOf(ds.get());
    const bool flip = netcdfRowsSouthUp(path, size.width, size.height);  // north at row 0, as loadImage
    for (int c = 0; c < 3; ++c) {
        ErrorCapture errors;
        std::vector<uint8_t>& v = rgb[size_t(c)];
        v.resize(size_t(size.width) * size_t(size.height));
        if (api().read(ds.get(), ids[c], 0, NG_U8, v.data(), size.width, size.height, 0) != 0)
            throw fileError(path, "cannot read pixels: " + errors.message());
        if (flip) flipRows(v, size.width);
    }
    width = size.width;
    height = size.height;
    return true;
}

PhysicalBand loadPhysicalBand(const std::string& path, const LoadOptions& options) {
    Image mask = loadImage(path, options);  // checks the file, its size and gives NoData/NaN masks
    DatasetPtr ds = openDataset(path, path);
    PhysicalBand out;
    const gdal::DatasetSize size = sizeOf(ds.get());
    out.width = size.width;
    out.height = size.height;
    out.values.resize(size_t(out.width) * size_t(out.height));
    ErrorCapture errors;
    if (api().read(ds.get(), 1, 0, NG_F64, out.values.data(), out.width, out.height, 0) != 0)
        throw fileError(path, "cannot read pixels: " + errors.message());
    const NepheleGdalBand info = bandInfo(ds.get(), 1);
    const int hasScale = info.hasScale, hasOffset = info.hasOffset;
    const double scale = info.scale, offset = info.offset;
    for (double& v : out.values) v = v * (hasScale ? scale : 1.0) + (hasOffset ? offset : 0.0);
    if (netcdfRowsSouthUp(path, out.width, out.height))
        flipRows(out.values, out.width);  // as loadImage: north at row 0
    out.valid = mask.valid;
    out.geo = mask.geo;
    if (mask.width != out.width) out.valid.assign(out.values.size(), 1);
    for (size_t i = 0; i < out.values.size(); ++i)
        if (!std::isfinite(out.values[i])) out.valid[i] = 0;
    // Units: the band's unit type, else a "units" metadata item (NetCDF's attribute).
    out.units = info.unitType;
    if (out.units.empty()) {
        if (const char* u = api().metadataItem(ds.get(), 1, "units")) out.units = u;
    }
    if (out.units.empty()) {
        for (int i = 0; const char* md = api().metadataEntry(ds.get(), 1, nullptr, i); ++i) {
            std::string item = md;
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
    const gdal::DatasetSize size = sizeOf(ds.get());
    if (size.bands != 1 || bandInfo(ds.get(), 1).paletteEntries < 0)
        throw fileError(path, "not a one-band palette image; overlay colours are picked by palette index");
    PaletteImage out;
    out.width = size.width;
    out.height = size.height;
    if (int64_t(out.width) * out.height > options.maxPixels)
        throw fileError(path, fmt::format("image is {}x{} pixels, over the limit; raise it with --max-pixels",
                                          out.width, out.height));
    out.indices.resize(size_t(out.width) * out.height);
    ErrorCapture errors;
    if (api().read(ds.get(), 1, 0, NG_U16, out.indices.data(), out.width, out.height, 0) != 0)
        throw fileError(path, "cannot read pixels: " + errors.message());
    return out;
}

}  // namespace nephele
