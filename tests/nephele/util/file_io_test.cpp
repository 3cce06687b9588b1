#include "nephele/util/file_io.h"

#include "nephele/util/error.h"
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

// The guard against writing over an input (refuseOverwrite): every way two names can reach
// one file, and the ones that must pass.
TEST(SameFile, LinksOtherSpellingsAndFilesNotYetWritten) {
    test::TempDir dir;
    writeFileAtomic(dir.file("a.png"), std::string("a"));
    writeFileAtomic(dir.file("b.png"), std::string("a"));  // same bytes, another file
    fs::create_directory(dir.file("sub"));
    fs::create_symlink("a.png", dir.file("link.png"));
    fs::create_hard_link(dir.file("a.png"), dir.file("hard.png"));
    fs::create_directory_symlink(dir.path(), dir.file("alias"));
    EXPECT_TRUE(sameFile(dir.file("a.png"), dir.file("a.png")));
    EXPECT_TRUE(sameFile(dir.file("link.png"), dir.file("a.png")));
    EXPECT_TRUE(sameFile(dir.file("hard.png"), dir.file("a.png")));
    EXPECT_TRUE(sameFile(dir.file("sub/../a.png"), dir.file("a.png")));
    EXPECT_TRUE(sameFile(dir.file("alias/a.png"), dir.file("a.png")));
    EXPECT_FALSE(sameFile(dir.file("b.png"), dir.file("a.png")));
    EXPECT_FALSE(sameFile(dir.file("new.png"), dir.file("a.png")));
    EXPECT_FALSE(sameFile("", dir.file("a.png")));
    // Neither exists yet: the same resolved path through a folder's link is the same file.
    EXPECT_TRUE(sameFile(dir.file("alias/new.json"), dir.file("sub/../new.json")));
    EXPECT_FALSE(sameFile(dir.file("new.json"), dir.file("new2.json")));
    // A relative name against an absolute one.
    const fs::path cwd = fs::current_path();
    fs::current_path(dir.path());
    EXPECT_TRUE(sameFile("a.png", dir.file("a.png")));
    EXPECT_TRUE(sameFile("./new.json", dir.file("new.json")));
    fs::current_path(cwd);
}

TEST(RefuseOverwrite, NamesBothFilesAndPassesDistinctOnes) {
    test::TempDir dir;
    writeFileAtomic(dir.file("a.png"), std::string("a"));
    fs::create_symlink("a.png", dir.file("link.png"));
    auto message = [&](const std::vector<FileRole>& in, const std::vector<FileRole>& out) -> std::string {
        try {
            refuseOverwrite(in, out);
        } catch (const UsageError& e) {
            return e.what();
        }
        return "";
    };
    const std::string a = dir.file("a.png"), link = dir.file("link.png");
    EXPECT_EQ(message({{a, "image"}}, {{a, "model"}}).rfind("output " + a + " is the input image " + a + ":", 0), 0u);
    EXPECT_NE(message({{a, "image"}}, {{link, "model"}})
                  .find("output " + link + " is the input image " + a + " (the same file, through a link"),
              std::string::npos);
    EXPECT_NE(message({}, {{dir.file("m.json"), "model"}, {dir.file("m.json"), "report"}})
                  .find("(report) is also the model " + dir.file("m.json")),
              std::string::npos);
    EXPECT_EQ(message({{a, "image"}, {"", "mask"}},
                      {{dir.file("m.json"), "model"}, {"", "report"}, {dir.file("s.png"), "synth"}}),
              "");
}

}  // namespace
}  // namespace nephele
