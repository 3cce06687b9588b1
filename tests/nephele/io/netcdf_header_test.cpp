#include "nephele/io/netcdf_header.h"

#include "nephele/core/image.h"
#include "nephele/io/image_io.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "test_util.h"

#include <fmt/format.h>
#include <cstring>
#include <map>

#include <gtest/gtest.h>

namespace nephele {
namespace {

using test::TempDir;

// A classic NetCDF file written field by field from the format specification: dimensions
// y = 2 and x = 3, a global "title", and one float variable v(y, x) with a "units" attribute
// and its six values. `counts` replaces chosen counts (by field name) to corrupt the header.
struct CdfFile {
    std::vector<uint8_t> bytes;
    size_t headerSize = 0;
};

CdfFile sampleCdf(int version, const std::map<std::string, uint64_t>& counts = {}) {
    const int countBytes = version == 5 ? 8 : 4;
    std::vector<uint8_t> b = {'C', 'D', 'F', uint8_t(version)};
    auto be = [&](uint64_t v, int n) {
        for (int i = n - 1; i >= 0; --i) b.push_back(uint8_t(v >> (8 * i)));
    };
    auto count = [&](const std::string& field, uint64_t v) {
        auto it = counts.find(field);
        be(it == counts.end() ? v : it->second, countBytes);
    };
    auto pad = [&] {
        while (b.size() % 4) b.push_back(0);
    };
    auto name = [&](const std::string& field, const std::string& s) {
        count(field, s.size());
        b.insert(b.end(), s.begin(), s.end());
        pad();
    };
    auto charAttribute = [&](const std::string& field, const std::string& key, const std::string& value) {
        name("name", key);
        be(counts.count("type") ? counts.at("type") : 2, 4);  // NC_CHAR
        count(field, value.size());
        b.insert(b.end(), value.begin(), value.end());
        pad();
    };
    count("numrecs", 0);
    be(counts.count("dim_tag") ? counts.at("dim_tag") : 0x0A, 4);
    count("dims", 2);
    const bool noDims = counts.count("dims") && counts.at("dims") == 0;
    if (!noDims) {
        name("name", "y");
        count("length", 2);
        name("name", "x");
        count("length", 3);
    }
    be(0x0C, 4);
    count("gatts", 1);
    charAttribute("gatt_values", "title", "nephele test");
    be(0x0B, 4);
    count("vars", 1);
    name("var_name", "v");
    count("ndims", 2);
    if (!noDims) {
        count("dimid", 0);
        count("dimid", 1);
    }
    be(0x0C, 4);
    count("vatts", 1);
    charAttribute("vatt_values", "units", "K");
    be(5, 4);            // NC_FLOAT
    count("vsize", 24);  // 6 floats
    size_t beginAt = b.size();
    be(0, version == 1 ? 4 : 8);
    size_t header = b.size();
    for (size_t i = 0; i < size_t(version == 1 ? 4 : 8); ++i)  // patch begin = the header's size
        b[beginAt + i] = uint8_t(header >> (8 * ((version == 1 ? 3 : 7) - i)));
    for (float v : {200.f, 210.f, 220.f, 230.f, 240.f, 250.f}) {
        uint32_t u;
        std::memcpy(&u, &v, 4);
        be(u, 4);
    }
    return {b, header};
}

TEST(NetcdfHeader, SoundHeadersPassAndGdalReadsTheFile) {
    TempDir dir;
    for (int version : {1, 2, 5}) {
        SCOPED_TRACE(version);
        CdfFile f = sampleCdf(version);
        EXPECT_EQ(classicNetcdfHeaderProblem(f.bytes), "");
        // The hand-made file is a real NetCDF file: libnetcdf, through GDAL, reads its values
        // (GDAL 3.6 does not identify CDF-5 by its bytes; NETCDF:"f.nc":v would still open it).
        if (version == 5) continue;
        std::string path = dir.file(fmt::format("v{}.nc", version));
        writeFileAtomic(path, std::string(f.bytes.begin(), f.bytes.end()));
        Image img = loadImage(path);
        ASSERT_EQ(img.width, 3);
        ASSERT_EQ(img.height, 2);
        // 200..250 K to 0..1; GDAL reads NetCDF rows bottom-up when no y coordinate says otherwise.
        const std::vector<float> expected = {0.6f, 0.8f, 1.0f, 0.0f, 0.2f, 0.4f};
        for (size_t i = 0; i < expected.size(); ++i) EXPECT_NEAR(img.pixels[i], expected[i], 1e-6) << i;
    }
}

TEST(NetcdfHeader, TheFilesGdalWritesPass) {
    TempDir dir;
    std::string path = dir.file("gdal.nc");
    test::writeRaster(path, 4, 3, 1, "Byte", {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11});
    std::string bytes = readFile(path);
    ASSERT_EQ(bytes.substr(0, 3), "CDF");
    EXPECT_EQ(classicNetcdfHeaderProblem(std::span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size())), "");
}

TEST(NetcdfHeader, EveryCutInTheHeaderIsFound) {
    for (int version : {1, 2, 5}) {
        CdfFile f = sampleCdf(version);
        for (size_t n = 4; n < f.headerSize; ++n) {
            // Cut off in a field, or a count that the bytes left cannot hold.
            std::string problem = classicNetcdfHeaderProblem(std::span(f.bytes.data(), n));
            EXPECT_EQ(problem.rfind("corrupt NetCDF header: ", 0), 0u)
                << "version " << version << ", " << n << " bytes: " << problem;
        }
    }
}

TEST(NetcdfHeader, CountsTheFileCannotHoldAreRefused) {
    TempDir dir;
    // Each field, inflated, names what it declares; 2^31 - 1 is the largest count CDF-1 holds.
    const std::map<std::string, std::string> fields = {{"dims", "dimensions"},
                                                       {"gatts", "global attributes"},
                                                       {"vars", "variables"},
                                                       {"name", "characters in a name"},
                                                       {"ndims", "dimension ids"},
                                                       {"vatts", "attributes of a variable"},
                                                       {"gatt_values", "values of an attribute"}};
    for (int version : {1, 5}) {
        for (const auto& [field, noun] : fields) {
            SCOPED_TRACE(field);
            CdfFile f = sampleCdf(version, {{field, version == 5 ? uint64_t(1) << 40 : 0x7fffffff}});
            std::string problem = classicNetcdfHeaderProblem(f.bytes);
            EXPECT_NE(problem.find("declares"), std::string::npos) << problem;
            EXPECT_NE(problem.find(noun), std::string::npos) << problem;
            // From a file, loadImage names it and says what is wrong; GDAL never sees the header.
            std::string path = dir.file(field + ".nc");
            writeFileAtomic(path, std::string(f.bytes.begin(), f.bytes.end()));
            try {
                loadImage(path);
                ADD_FAILURE() << "no error for " << field;
            } catch (const Error& e) {
                EXPECT_EQ(std::string(e.what()), path + ": " + problem);
            }
        }
    }
}

TEST(NetcdfHeader, WrongTagsAndTypesAreRefused) {
    EXPECT_NE(classicNetcdfHeaderProblem(sampleCdf(1, {{"dim_tag", 0x0B}}).bytes).find("tag 11 (expected 10)"),
              std::string::npos);
    EXPECT_NE(classicNetcdfHeaderProblem(sampleCdf(1, {{"type", 99}}).bytes).find("unknown type 99"),
              std::string::npos);
    // An empty list may carry any tag, as libnetcdf reads it (here a scalar variable).
    EXPECT_EQ(classicNetcdfHeaderProblem(sampleCdf(1, {{"dim_tag", 0x0B}, {"dims", 0}, {"ndims", 0}}).bytes), "");
}

TEST(NetcdfHeader, OtherFormatsAreLeftToGdal) {
    auto bytes = [](std::string s) { return std::vector<uint8_t>(s.begin(), s.end()); };
    EXPECT_EQ(classicNetcdfHeaderProblem(bytes("\x89PNG\r\n\x1a\n")), "");
    EXPECT_EQ(classicNetcdfHeaderProblem(bytes("\x89HDF\r\n\x1a\n")), "");
    EXPECT_EQ(classicNetcdfHeaderProblem(bytes(std::string("CDF\x03", 4) + std::string(20, '\xff'))), "");
    EXPECT_EQ(classicNetcdfHeaderProblem(bytes("CD")), "");
}

}  // namespace
}  // namespace nephele
