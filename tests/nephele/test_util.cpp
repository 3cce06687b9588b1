#include "test_util.h"

#include "nephele/fit/overlay_mask.h"

#include <fstream>
#include <random>
#include <stdexcept>

#include <gdal_priv.h>
#include <ogr_spatialref.h>

namespace nephele::test {

namespace fs = std::filesystem;

TempDir::TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("nephele_test_" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
}

TempDir::~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
}

namespace {

GDALDataset* makeMem(int width, int height, int bands, GDALDataType type) {
    GDALAllRegister();
    GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
    GDALDataset* ds = mem->Create("", width, height, bands, type, nullptr);
    if (!ds) throw std::runtime_error("cannot create MEM dataset");
    return ds;
}

void copyTo(GDALDataset* ds, const std::string& path, const char* driverName) {
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName(driverName);
    GDALDataset* out = drv->CreateCopy(path.c_str(), ds, FALSE, nullptr, nullptr, nullptr);
    if (!out) throw std::runtime_error("cannot write " + path);
    GDALClose(out);
    GDALClose(ds);
    std::error_code ec;
    fs::remove(path + ".aux.xml", ec);
}

const char* driverFor(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    if (ext == ".png") return "PNG";
    if (ext == ".tif") return "GTiff";
    if (ext == ".jpg") return "JPEG";
    if (ext == ".gif") return "GIF";
    if (ext == ".nc") return "netCDF";
    throw std::runtime_error("no driver for " + path);
}

}  // namespace

void writeRaster(const std::string& path, int width, int height, int bands, const std::string& type,
                 const std::vector<double>& data, const std::vector<PaletteEntry>& palette) {
    GDALDataType t = type == "UInt16" ? GDT_UInt16 : GDT_Byte;
    GDALDataset* ds = makeMem(width, height, bands, t);
    for (int b = 0; b < bands; ++b) {
        std::vector<double> band(data.begin() + size_t(b) * width * height,
                                 data.begin() + size_t(b + 1) * width * height);
        if (ds->GetRasterBand(b + 1)->RasterIO(GF_Write, 0, 0, width, height, band.data(), width, height, GDT_Float64,
                                               0, 0) != CE_None)
            throw std::runtime_error("RasterIO failed");
    }
    if (bands == 4) ds->GetRasterBand(4)->SetColorInterpretation(GCI_AlphaBand);
    if (bands == 2) ds->GetRasterBand(2)->SetColorInterpretation(GCI_AlphaBand);
    if (!palette.empty()) {
        GDALColorTable table;
        for (size_t i = 0; i < palette.size(); ++i) {
            GDALColorEntry e{palette[i].r, palette[i].g, palette[i].b, palette[i].a};
            table.SetColorEntry(int(i), &e);
        }
        ds->GetRasterBand(1)->SetColorTable(&table);
    }
    copyTo(ds, path, driverFor(path));
}

void writeGeoTiff(const std::string& path, int width, int height, double lon0, double lat0, double degPerPixel) {
    GDALDataset* ds = makeMem(width, height, 1, GDT_Byte);
    std::vector<uint8_t> v(size_t(width) * height, 128);
    if (ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, width, height, v.data(), width, height, GDT_Byte, 0, 0) !=
        CE_None)
        throw std::runtime_error("RasterIO failed");
    double gt[6] = {lon0, degPerPixel, 0, lat0, 0, -degPerPixel};
    ds->SetGeoTransform(gt);
    OGRSpatialReference srs;
    srs.importFromEPSG(4326);
    ds->SetSpatialRef(&srs);
    copyTo(ds, path, "GTiff");
}

void writeNetcdfRgb(const std::string& path, int width, int height, const std::vector<uint8_t>& planes,
                    const std::vector<double>& latRows) {
    GDALAllRegister();
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("netCDF");
    if (!drv) throw std::runtime_error("GDAL has no netCDF driver");
    GDALDataset* ds = drv->CreateMultiDimensional(path.c_str(), nullptr, nullptr);
    if (!ds) throw std::runtime_error("cannot create " + path);
    {
        auto root = ds->GetRootGroup();
        auto channel = root->CreateDimension("channel", "", "", 3);
        auto y = root->CreateDimension("y", "", "", GUInt64(height));
        auto x = root->CreateDimension("x", "", "", GUInt64(width));
        auto rgb = root->CreateMDArray("rgb", {channel, y, x}, GDALExtendedDataType::Create(GDT_Byte));
        auto lat = root->CreateMDArray("lat", {y, x}, GDALExtendedDataType::Create(GDT_Float64));
        if (!rgb || !lat) throw std::runtime_error("cannot create the variables of " + path);
        const GUInt64 start3[3] = {0, 0, 0}, start2[2] = {0, 0};
        const size_t count3[3] = {3, size_t(height), size_t(width)}, count2[2] = {size_t(height), size_t(width)};
        std::vector<double> latGrid(size_t(width) * size_t(height));
        for (size_t i = 0; i < latGrid.size(); ++i) latGrid[i] = latRows[i / size_t(width)];
        if (!rgb->Write(start3, count3, nullptr, nullptr, GDALExtendedDataType::Create(GDT_Byte), planes.data()) ||
            !lat->Write(start2, count2, nullptr, nullptr, GDALExtendedDataType::Create(GDT_Float64), latGrid.data()))
            throw std::runtime_error("cannot write " + path);
    }
    GDALClose(ds);
}

FitInputs maskedIrmaFrame() {
    const OverlayMaskOptions mo = noaaSectorOverlays();
    const std::string frame = sample("irma_goes13_ir_20170907_1215Z.png");
    FitInputSpec spec;
    spec.image = frame;
    spec.pixelSizeKm = 8.0;
    FitInputs in = loadFitInputs(spec);
    applyMask(in.target, makeOverlayMask({frame}, mo), "overlay mask");
    return in;
}

std::string testData(const std::string& name) { return std::string(NEPHELE_TEST_DATA) + "/" + name; }
std::string sample(const std::string& name) { return std::string(NEPHELE_SAMPLES) + "/" + name; }

void writeText(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

CloudModel squareModel(int size, float verticalScale, std::vector<Metaball> balls) {
    CloudModel m;
    m.width = m.height = size;
    m.pixelSizeKm = 1.0;
    m.verticalScale = verticalScale;
    m.synthesis.backgroundValue = 0.3f;
    m.metaballs = std::move(balls);
    return m;
}

}  // namespace nephele::test
