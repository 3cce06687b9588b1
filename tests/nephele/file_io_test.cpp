#include "nephele/file_io.h"

#include "nephele/error.h"
#include "test_util.h"

#include <filesystem>

#include <gtest/gtest.h>

namespace nephele {
namespace {

namespace fs = std::filesystem;

TEST(WriteFileAtomic, WritesAndLeavesNoTemporary) {
    test::TempDir dir;
    writeFileAtomic(dir.file("a.txt"), std::string("hello"));
    writeFileAtomic(dir.file("a.txt"), std::string("world"));
    EXPECT_EQ(readFile(dir.file("a.txt")), "world");
    int files = 0;
    for (auto& e : fs::directory_iterator(dir.path())) files += e.is_regular_file();
    EXPECT_EQ(files, 1);
}

TEST(WriteFileAtomic, FailureKeepsTheOldFileAndNamesThePath) {
    test::TempDir dir;
    std::string missing = dir.file("no/such/folder/out.json");
    try {
        writeFileAtomic(missing, std::string("x"));
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(missing), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos);
    }
    fs::create_directory(dir.file("taken"));
    EXPECT_THROW(writeFileAtomic(dir.file("taken"), std::string("x")), Error);
    EXPECT_TRUE(fs::is_directory(dir.file("taken")));
}

TEST(ReadFile, MissingIsNamed) {
    try {
        readFile("/no/such/file.txt");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/no/such/file.txt: file not found"), std::string::npos);
    }
}

}  // namespace
}  // namespace nephele
