#include "nephele/util/module.h"

#include "nephele/io/gdal_api.h"
#include "nephele/util/error.h"

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

namespace nephele {
namespace {

// The test program's own folder comes first (no NEPHELE_MODULE_DIR), then the build tree's.
TEST(Module, LooksBesideTheProgramThenInTheBuildTree) {
    ASSERT_EQ(unsetenv("NEPHELE_MODULE_DIR"), 0);
    std::error_code ec;
    const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path().string();
    const std::vector<std::string> dirs = moduleDirs();
    ASSERT_GE(dirs.size(), 2u);
    EXPECT_EQ(dirs[0], self);
    bool buildTree = false;
    for (const std::string& d : dirs) buildTree = buildTree || std::filesystem::exists(d + "/libnephele_gdal.so", ec);
    EXPECT_TRUE(buildTree);
    ASSERT_EQ(setenv("NEPHELE_MODULE_DIR", "/somewhere/else", 1), 0);
    EXPECT_EQ(moduleDirs().front(), "/somewhere/else");
    ASSERT_EQ(unsetenv("NEPHELE_MODULE_DIR"), 0);
}

// A module that is nowhere: the message names the file and each path tried, and stays the same.
TEST(Module, AMissingModuleNamesEveryPathTried) {
    for (int attempt = 0; attempt < 2; ++attempt) {
        try {
            moduleApi("nosuch", "nephele_nosuch_api", 1);
            FAIL() << "no error";
        } catch (const Error& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find("libnephele_nosuch.so"), std::string::npos) << what;
            EXPECT_NE(what.find("NEPHELE_MODULE_DIR"), std::string::npos) << what;
            for (const std::string& dir : moduleDirs())
                EXPECT_NE(what.find(dir + "/libnephele_nosuch.so: not there"), std::string::npos) << what;
        }
    }
}

// The GDAL module opens once and gives its table of the interface's version.
TEST(Module, TheGdalModuleOpensOnce) {
    const void* a = moduleApi("gdal", NEPHELE_GDAL_API_ENTRY, NEPHELE_GDAL_API_VERSION);
    const void* b = moduleApi("gdal", NEPHELE_GDAL_API_ENTRY, NEPHELE_GDAL_API_VERSION);
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(a, b);
    EXPECT_EQ(static_cast<const NepheleGdalApi*>(a)->version, NEPHELE_GDAL_API_VERSION);
}

}  // namespace
}  // namespace nephele
