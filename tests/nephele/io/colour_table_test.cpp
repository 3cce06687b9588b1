#include "nephele/io/colour_table.h"

#include "nephele/fit/fit.h"
#include "nephele/io/image_io.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include <algorithm>
#include <sstream>

#include <gtest/gtest.h>

namespace nephele {
namespace {

const std::string kMtgDisk = "mtg_i1_fci_ir_enhanced_fulldisk_20250623_1200Z.png";

ColourTable parse(const std::string& text, const std::string& name = "t.csv") {
    std::istringstream in(text);
    return parseColourTable(in, name);
}

std::string errorOf(const std::string& text) {
    try {
        parse(text, "bad.csv");
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

// The 8-bit bytes of an RGB image as loadImageChannels gives them.
std::vector<uint8_t> bytesOf(const std::array<Image, 3>& rgb) {
    std::vector<uint8_t> out(rgb[0].size() * 3);
    for (size_t i = 0; i < rgb[0].size(); ++i)
        for (int c = 0; c < 3; ++c) out[i * 3 + size_t(c)] = uint8_t(std::lround(rgb[size_t(c)].pixels[i] * 255.0f));
    return out;
}

TEST(ColourTable, TheBundledTableIsGeoIpsInfrared) {
    const ColourTable t = loadColourTable("geoips-infrared");
    EXPECT_EQ(loadColourTable("Infrared").colours, t.colours);  // GeoIPS's own name
    ASSERT_EQ(t.colours.size(), 256u);
    EXPECT_EQ(t.units, "C");
    // Infrared.py: darkorange at -90 C, black at +30 C; whitesmoke starts at -30 C.
    EXPECT_EQ(t.colours.front(), (std::array<uint8_t, 3>{255, 140, 0}));
    EXPECT_EQ(t.colours.back(), (std::array<uint8_t, 3>{0, 0, 0}));
    EXPECT_NEAR(t.values.front(), -90 + 60.0 / 256, 1e-3);  // the centre of the first bin
    EXPECT_TRUE(std::is_sorted(t.values.begin(), t.values.end()));
}

TEST(ColourTable, ASyntheticImageOfTheTableRoundTripsExactly) {
    // Every colour of the table once (16 x 16), plus a masked pixel: inverted, then coloured again.
    const ColourTable t = loadColourTable("geoips-infrared");
    test::TempDir dir;
    std::vector<double> data(16 * 16 * 4);
    for (int i = 0; i < 256; ++i) {
        for (int c = 0; c < 3; ++c) data[size_t(c) * 256 + size_t(i)] = t.colours[size_t(i)][size_t(c)];
        data[3 * 256 + size_t(i)] = i == 7 ? 0 : 255;  // alpha
    }
    test::writeRaster(dir.file("table.png"), 16, 16, 4, "Byte", data);
    const auto rgb = loadImageChannels(dir.file("table.png"));
    const ColourInversion inv = invertColourTable(rgb, t, 0.0);
    EXPECT_EQ(inv.farPixels, 0u);
    EXPECT_EQ(inv.validPixels, 255u);
    EXPECT_EQ(inv.maxDistance, 0.0);
    const std::vector<uint8_t> again = recolour(inv.values, t), original = bytesOf(rgb);
    for (size_t i = 0; i < 256; ++i) {
        if (i == 7) continue;
        // A colour listed once gives its value; one listed for several bins (the grey ramp has
        // fewer 8-bit levels than entries), the mean of theirs, within their range.
        float lo = t.values[i], hi = t.values[i];
        for (size_t k = 0; k < 256; ++k)
            if (t.colours[k] == t.colours[i]) lo = std::min(lo, t.values[k]), hi = std::max(hi, t.values[k]);
        EXPECT_GE(inv.values.pixels[i], lo) << "entry " << i;
        EXPECT_LE(inv.values.pixels[i], hi) << "entry " << i;
        if (lo == hi) {
            EXPECT_EQ(inv.values.pixels[i], t.values[i]) << "entry " << i;
        }
        for (size_t c = 0; c < 3; ++c) EXPECT_EQ(again[i * 3 + c], original[i * 3 + c]) << "entry " << i;
    }
}

TEST(ColourTable, ARealDiskRecoloursWithinOneLevel) {
    // The MTG-I1 disk GeoIPS made with its Infrared table: every pixel within one 8-bit level
    // per channel of a table colour (98 % exactly; matplotlib's rounding differs from the
    // table's by one level on a few entries), so recolouring the values gives the image back.
    const ColourTable t = loadColourTable("geoips-infrared");
    const auto rgb = loadImageChannels(test::sample(kMtgDisk));
    const ColourInversion inv = invertColourTable(rgb, t, 1.8);
    EXPECT_EQ(inv.farPixels, 0u);
    EXPECT_GT(inv.validPixels, 700'000u);
    EXPECT_LE(inv.maxDistance, std::sqrt(3.0) + 1e-6);
    const std::vector<uint8_t> again = recolour(inv.values, t), original = bytesOf(rgb);
    size_t exact = 0, checked = 0;
    for (size_t i = 0; i < rgb[0].size(); ++i) {
        if (!inv.values.valid[i]) continue;
        ++checked;
        bool same = true;
        for (size_t c = 0; c < 3; ++c) {
            EXPECT_LE(std::abs(int(again[i * 3 + c]) - int(original[i * 3 + c])), 1) << "pixel " << i;
            same = same && again[i * 3 + c] == original[i * 3 + c];
        }
        exact += same;
    }
    EXPECT_GT(double(exact) / double(checked), 0.97);
}

TEST(ColourTable, ColdTopsBecomeTheBrightestCloud) {
    test::TempDir dir;
    // Three pixels: a red cold top (-75 C), a blue one (-45 C) and warm grey sea (+10 C).
    const ColourTable t = loadColourTable("geoips-infrared");
    auto entry = [&](float c) {
        return size_t(std::min_element(t.values.begin(), t.values.end(),
                                       [&](float a, float b) { return std::abs(a - c) < std::abs(b - c); }) -
                      t.values.begin());
    };
    const size_t e[3] = {entry(-75), entry(-45), entry(10)};
    std::vector<double> data(3 * 3);
    for (size_t i = 0; i < 3; ++i)
        for (size_t c = 0; c < 3; ++c) data[c * 3 + i] = t.colours[e[i]][c];
    test::writeRaster(dir.file("three.png"), 3, 1, 3, "Byte", data);
    FitInputSpec spec;
    spec.image = dir.file("three.png");
    spec.colourTable = "geoips-infrared";
    const FitInputs in = loadFitInputs(spec);
    EXPECT_GT(in.target.pixels[0], in.target.pixels[1]);
    EXPECT_GT(in.target.pixels[1], in.target.pixels[2]);
    EXPECT_EQ(in.colourTable, "geoips-infrared");
    // The plain reader sees red darker than the blue top's luma: the holes the table makes.
    const Image plain = loadImage(spec.image);
    EXPECT_LT(plain.pixels[0], in.target.pixels[0]);
    // With --heights ir the values are the brightness temperatures: the red top is the highest.
    spec.heights = HeightsMode::ir;
    const FitInputs ir = loadFitInputs(spec);
    ASSERT_TRUE(ir.cloudTopsKm.has_value());
    EXPECT_GT(ir.cloudTopsKm->pixels[0], ir.cloudTopsKm->pixels[1]);
}

TEST(ColourTable, AnImageOfOtherColoursIsRefusedWithTheCount) {
    test::TempDir dir;
    std::vector<double> data(4 * 4 * 3, 0.0);
    for (size_t i = 0; i < 16; ++i) data[i] = 255, data[32 + i] = 255;  // magenta
    test::writeRaster(dir.file("magenta.png"), 4, 4, 3, "Byte", data);
    FitInputSpec spec;
    spec.image = dir.file("magenta.png");
    spec.colourTable = "geoips-infrared";
    try {
        loadFitInputs(spec);
        FAIL() << "no error";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("magenta.png: 16 of its 16 pixels"), std::string::npos) << m;
        EXPECT_NE(m.find("geoips-infrared"), std::string::npos) << m;
    }
}

TEST(ColourTable, ACsvTableIsRead) {
    const ColourTable t = parse("# a ramp\nr,g,b,value\n0,0,0,0\n255,255,255,1.5\n");
    ASSERT_EQ(t.colours.size(), 2u);
    EXPECT_EQ(t.units, "");
    EXPECT_EQ(t.values[1], 1.5f);
    EXPECT_EQ(parse("# units: K\n1,2,3,200\n").units, "K");
}

TEST(ColourTable, BadCsvsNameTheFileAndLine) {
    EXPECT_NE(errorOf("0,0,0\n").find("bad.csv: line 1: '0,0,0' has 3 fields"), std::string::npos);
    EXPECT_NE(errorOf("r,g,b,value\n0,300,0,1\n").find("bad.csv: line 2: colour component '300'"), std::string::npos);
    EXPECT_NE(errorOf("0,0,0,abc\n").find("bad.csv: line 1: value 'abc' is not a finite number"), std::string::npos);
    EXPECT_NE(errorOf("0,0,0,nan\n").find("not a finite number"), std::string::npos);
    EXPECT_NE(errorOf("# only a comment\n").find("bad.csv: has no colour"), std::string::npos);
    EXPECT_NE(errorOf("# units: furlongs\n").find("units 'furlongs'"), std::string::npos);
    EXPECT_THROW(loadColourTable("/no/such/table.csv"), Error);
}

}  // namespace
}  // namespace nephele
