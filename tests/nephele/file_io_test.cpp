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

namespace nephele {
namespace {

TEST(WriteFileAtomicWith, RenamesOnSuccessAndLeavesNothingOnFailure) {
    test::TempDir dir;
    const std::string path = dir.file("out.bin");
    writeFileAtomicWith(path, ".bin", [](const std::string& tmp) { test::writeText(tmp, "data"); });
    EXPECT_EQ(readFile(path), "data");
    try {
        writeFileAtomicWith(path, ".bin", [](const std::string& tmp) {
            test::writeText(tmp, "half");
            throw std::runtime_error("disk full");
        });
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("disk full"), std::string::npos);
    }
    EXPECT_EQ(readFile(path), "data");  // the earlier output is intact
    int files = 0;
    for (auto& entry : std::filesystem::directory_iterator(dir.path())) files += entry.is_regular_file();
    EXPECT_EQ(files, 1);  // no temporary left
}

}  // namespace
}  // namespace nephele
