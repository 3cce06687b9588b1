#include "nephele/core/image.h"

#include "nephele/io/image_io.h"
#include "nephele/io/png.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "test_util.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <zlib.h>

namespace nephele {
namespace {

using test::TempDir;

// Expects loadImage(path) to throw an Error whose message names path and contains `what`.
void expectLoadError(const std::string& path, const std::string& what, const LoadOptions& o = {}) {
    try {
        loadImage(path, o);
        FAIL() << "no error for " << path;
    } catch (const Error& e) {
        std::string msg = e.what();
        EXPECT_NE(msg.find(path), std::string::npos) << msg;
        EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
}

TEST(LoadImage, PaletteIsExpandedAndTransparentEntriesMasked) {
    TempDir dir;
    std::string path = dir.file("palette.png");
    test::writeRaster(path, 3, 1, 1, "Byte", {0, 1, 2}, {{255, 0, 0, 255}, {10, 20, 30, 255}, {0, 0, 0, 0}});
    Image img = loadImage(path);
    ASSERT_EQ(img.width, 3);
    EXPECT_NEAR(img.pixels[0], 0.2126f, 1e-5);
    EXPECT_NEAR(img.pixels[1], (0.2126f * 10 + 0.7152f * 20 + 0.0722f * 30) / 255, 1e-5);
    EXPECT_EQ(img.valid[0], 1);
    EXPECT_EQ(img.valid[1], 1);
    EXPECT_EQ(img.valid[2], 0);
}

TEST(LoadImage, RgbaLumaAndAlphaZeroMasked) {
    TempDir dir;
    std::string path = dir.file("rgba.png");
    // Two pixels: opaque orange, transparent white.
    test::writeRaster(path, 2, 1, 4, "Byte", {255, 255, 128, 255, 0, 255, 255, 0});
    Image img = loadImage(path);
    EXPECT_NEAR(img.pixels[0], (0.2126 * 255 + 0.7152 * 128 + 0.0722 * 0) / 255, 1e-5);
    EXPECT_EQ(img.valid[0], 1);
    EXPECT_EQ(img.valid[1], 0);
    EXPECT_EQ(img.validCount(), 1u);
}

TEST(LoadImage, Grey16BitIsDividedBy65535) {
    TempDir dir;
    std::string path = dir.file("grey16.png");
    test::writeRaster(path, 3, 1, 1, "UInt16", {0, 32768, 65535});
    Image img = loadImage(path);
    EXPECT_FLOAT_EQ(img.pixels[0], 0.0f);
    EXPECT_NEAR(img.pixels[1], 32768.0 / 65535.0, 1e-6);
    EXPECT_FLOAT_EQ(img.pixels[2], 1.0f);
    EXPECT_NE(img.conversion.find("65535"), std::string::npos);
}

TEST(LoadImage, GeoTiffGivesPixelSize) {
    TempDir dir;
    std::string path = dir.file("geo.tif");
    test::writeGeoTiff(path, 10, 10, 0.0, 60.05, 0.01);  // centre latitude 60 degrees
    Image img = loadImage(path);
    ASSERT_TRUE(img.geo.pixelSizeKm.has_value());
    double kmPerDeg = 3.14159265358979 / 180 * 6371;
    double expected = 0.5 * (0.01 * kmPerDeg * std::cos(60.0 * 3.14159265358979 / 180) + 0.01 * kmPerDeg);
    EXPECT_NEAR(*img.geo.pixelSizeKm, expected, 1e-3);
}

TEST(LoadImage, RealHimawariGeoTiff) {
    Image img = loadImage(test::testData("real/harold_himawari8_ahi_wv_20200405_0000Z.tif"));
    EXPECT_EQ(img.width, 1400);
    ASSERT_TRUE(img.geo.pixelSizeKm.has_value());
    // 0.00899 deg/px near 15 S: about 0.97 km.
    EXPECT_NEAR(*img.geo.pixelSizeKm, 0.97, 0.03);
    EXPECT_NE(img.conversion.find("palette"), std::string::npos);
}

TEST(LoadImage, NetCdfVariableWithNaNMaskedAndLatLonSpacing) {
    std::string file = test::testData("real/goes16_abi_ir_bt_latlon_20200918_1950Z.nc");
    Image img = loadImage("NETCDF:\"" + file + "\":Infrared");
    EXPECT_EQ(img.width, 300);
    EXPECT_EQ(img.height, 300);
    double validShare = double(img.validCount()) / double(img.size());
    EXPECT_GT(validShare, 0.15);
    EXPECT_LT(validShare, 0.35);
    float lo = 1, hi = 0;
    for (size_t i = 0; i < img.size(); ++i)
        if (img.valid[i]) lo = std::min(lo, img.pixels[i]), hi = std::max(hi, img.pixels[i]);
    EXPECT_FLOAT_EQ(lo, 0.0f);
    EXPECT_FLOAT_EQ(hi, 1.0f);
    ASSERT_TRUE(img.geo.pixelSizeKm.has_value());
    EXPECT_NEAR(*img.geo.pixelSizeKm, 10.0, 1.0);
}

// A south-up NetCDF of three byte channels (its latitude rising down GDAL's rows): loadImage
// turns its rows north up, and the colour channels turn with them (loadImageChannels, and
// loadImageRgb8, the ground's 8-bit reader), so each pixel's colour stays with its grey and its
// mask. Before, the channels kept GDAL's rows: upside down against the grey.
TEST(LoadImage, SouthUpNetcdfColourRowsTurnWithTheGrey) {
    TempDir dir;
    const int w = 4, h = 3;
    std::vector<uint8_t> planes(size_t(3 * w * h));
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) planes[size_t((c * h + y) * w + x)] = uint8_t(20 * y + x + 1);  // grey
    // Stored latitudes falling (12, 11, 10 N): GDAL shows the stored rows bottom-up, so its rows'
    // latitudes rise (south up) and nephele turns them back: row 0 is the stored row 0, 12 N.
    const std::string file = dir.file("rgb.nc");
    test::writeNetcdfRgb(file, w, h, planes, {12, 11, 10});
    const std::string name = "NETCDF:\"" + file + "\":rgb";
    const Image grey = loadImage(name);
    const std::array<Image, 3> channels = loadImageChannels(name);
    ASSERT_EQ(grey.width, w);
    ASSERT_EQ(grey.height, h);
    for (int c = 0; c < 3; ++c) {
        ASSERT_EQ(channels[size_t(c)].pixels.size(), grey.pixels.size());
        for (size_t i = 0; i < grey.pixels.size(); ++i) {
            EXPECT_FLOAT_EQ(channels[size_t(c)].pixels[i], float(planes[i]) / 255.0f)
                << "channel " << c << ", pixel " << i;
            EXPECT_NEAR(grey.pixels[i], channels[size_t(c)].pixels[i], 1e-6) << "channel " << c << ", pixel " << i;
        }
    }
    int fw = 0, fh = 0;
    std::array<std::vector<uint8_t>, 3> bytes;
    ASSERT_TRUE(loadImageRgb8(name, {}, fw, fh, bytes));
    ASSERT_EQ(fw, w);
    ASSERT_EQ(fh, h);
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < planes.size() / 3; ++i)
            EXPECT_EQ(bytes[size_t(c)][i], planes[i]) << "channel " << c << ", pixel " << i;
}

TEST(LoadImage, NetCdfWithoutVariableListsThem) {
    std::string file = test::testData("real/goes16_abi_ir_bt_latlon_20200918_1950Z.nc");
    expectLoadError(file, "Infrared");
    expectLoadError("NETCDF:\"" + file + "\":NoSuchVariable", "NoSuchVariable");
}

TEST(LoadImage, MemoryTwinReadsTheSame) {
    std::string path = test::sample("irma_goes13_ir_20170907_1215Z.png");
    std::string bytes = readFile(path);
    Image a = loadImage(path);
    Image b = loadImageFromMemory({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()}, "irma.png");
    EXPECT_EQ(a.pixels, b.pixels);
    EXPECT_EQ(a.valid, b.valid);
}

TEST(LoadImage, ResampleKeepsMeanAndMask) {
    TempDir dir;
    std::string path = dir.file("grad.png");
    std::vector<double> v;
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) v.push_back(x * 30);
    test::writeRaster(path, 8, 8, 1, "Byte", v);
    LoadOptions o;
    o.resampleTo = std::pair{4, 2};
    Image img = loadImage(path, o);
    ASSERT_EQ(img.width, 4);
    ASSERT_EQ(img.height, 2);
    double mean = 0;
    for (float p : img.pixels) mean += p / img.size();
    EXPECT_NEAR(mean, 105.0 / 255, 0.03);
    EXPECT_LT(img.pixels[0], img.pixels[3]);
}

TEST(LoadImage, BadFiles) {
    TempDir dir;
    expectLoadError(dir.file("missing.png"), "file not found");

    std::string empty = dir.file("empty.png");
    test::writeText(empty, "");
    expectLoadError(empty, "empty");

    std::string text = dir.file("text.png");
    test::writeText(text, "this is not an image\n");
    expectLoadError(text, "not an image");

    std::string real = readFile(test::sample("irma_goes13_ir_20170907_1215Z.png"));
    std::string truncated = dir.file("truncated.png");
    test::writeText(truncated, real.substr(0, real.size() / 3));
    EXPECT_THROW(loadImage(truncated), Error);
    expectLoadError(truncated, "");

    expectLoadError(dir.path().string(), "folder");
}

// A PNG whose header claims width x height, with no pixel data behind it.
std::string pngHeaderOnly(uint32_t width, uint32_t height) {
    std::string ihdr = "IHDR";
    auto be32 = [](std::string& s, uint32_t v) {
        for (int i = 3; i >= 0; --i) s.push_back(char((v >> (8 * i)) & 0xff));
    };
    be32(ihdr, width);
    be32(ihdr, height);
    ihdr += std::string("\x08\x00\x00\x00\x00", 5);  // 8-bit grey
    std::string png = "\x89PNG\r\n\x1a\n";
    be32(png, 13);
    png += ihdr;
    be32(png, uint32_t(crc32(0, reinterpret_cast<const Bytef*>(ihdr.data()), uInt(ihdr.size()))));
    // A little pixel data (a zlib stream), so the reader gets as far as the header's size.
    std::string idat = std::string("IDAT") + std::string("\x78\x9c\x63\x60\xa0\x0c\x00\x00\x00\x40\x00\x01", 12);
    be32(png, 12);
    png += idat;
    be32(png, uint32_t(crc32(0, reinterpret_cast<const Bytef*>(idat.data()), uInt(idat.size()))));
    std::string iend = "IEND";
    be32(png, 0);
    png += iend;
    be32(png, uint32_t(crc32(0, reinterpret_cast<const Bytef*>(iend.data()), 4)));
    return png;
}

TEST(LoadImage, HugeDeclaredSizeRefusedBeforeAllocating) {
    TempDir dir;
    std::string path = dir.file("huge.png");
    test::writeText(path, pngHeaderOnly(100000, 100000));
    expectLoadError(path, "--max-pixels");
    LoadOptions small;
    small.maxPixels = 100;
    expectLoadError(test::sample("irma_goes13_ir_20170907_1215Z.png"), "over the limit", small);
}

TEST(ApplyMask, NonZeroIsIgnoredAndSizeChecked) {
    Image img = makeImage(3, 1, 0.5f);
    Image mask = makeImage(3, 1, 0.0f);
    mask.pixels[1] = 0.2f;
    applyMask(img, mask, "m.png");
    EXPECT_EQ(img.valid, (std::vector<uint8_t>{1, 0, 1}));
    try {
        applyMask(img, makeImage(2, 2), "m.png");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("m.png"), std::string::npos);
    }
}

TEST(WritePng, Grey16RoundTripIsExact) {
    TempDir dir;
    Image img = makeImage(5, 2);
    for (size_t i = 0; i < img.size(); ++i) img.pixels[i] = float(i) / 9.0f;
    writePng16(dir.file("a.png"), img);
    Image back = loadImage(dir.file("a.png"));
    for (size_t i = 0; i < img.size(); ++i) EXPECT_EQ(back.pixels[i], quantize16(img.pixels[i]));
    writePng(dir.file("b.png"), img);
    Image back8 = loadImage(dir.file("b.png"));
    for (size_t i = 0; i < img.size(); ++i) EXPECT_NEAR(back8.pixels[i], img.pixels[i], 0.5 / 255 + 1e-6);
}

TEST(WritePng, MissingFolderIsAnErrorAndLeavesNothing) {
    TempDir dir;
    std::string path = dir.file("nope/out.png");
    EXPECT_THROW(writePng(path, makeImage(2, 2)), Error);
    EXPECT_FALSE(std::filesystem::exists(dir.file("nope")));
}

}  // namespace
}  // namespace nephele
