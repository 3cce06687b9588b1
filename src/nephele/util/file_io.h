// file_io.h: outputs that are never half-written, and early checks on output paths.
#pragma once

#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace nephele {

// A file a command reads or writes, with what it is to the command ("input image", "mask",
// "report"): the words the refusal below names it with.
struct FileRole {
    std::string path;
    std::string role;
};

// True when a and b name the same file: for two existing paths, the same inode
// (std::filesystem::equivalent, so symbolic and hard links count); otherwise their resolved
// absolute paths (std::filesystem::weakly_canonical) are equal.
bool sameFile(const std::string& a, const std::string& b);

// The guard every command runs before any work: throws UsageError ("output a.png is the input
// image a.png") when an output is one of the inputs, or when two outputs are the same file (the
// second would replace the first). Empty paths are skipped.
void refuseOverwrite(const std::vector<FileRole>& inputs, const std::vector<FileRole>& outputs);

// Writes bytes to path through a temporary file in the same folder, then renames it over path,
// so a failure never leaves a partial file. Throws Error naming path.
void writeFileAtomic(const std::string& path, std::span<const char> bytes);
void writeFileAtomic(const std::string& path, const std::string& text);

// For writers that only take a file name (OpenEXR, OpenVDB, ffmpeg, gnuplot): calls
// write(temporary) with a temporary name beside path (ending in suffix, so tools that go by the
// extension see the right one), then renames it over path. On any failure the temporary is
// removed and Error names path (with what the writer threw).
void writeFileAtomicWith(const std::string& path, const std::string& suffix,
                         const std::function<void(const std::string& temporary)>& write);

// Throws Error naming path unless its folder exists and is writable. Call before long work.
void checkOutputPath(const std::string& path);

// Creates the folder dir (and its parents) for outputs, if it is not there; throws Error
// "DIR: cannot create the output folder: WHY" when it cannot, or when DIR is not a folder.
void createOutputFolder(const std::string& dir);

// True when path's file name ends with extension (".json"), letters in any case.
bool hasExtension(const std::string& path, std::string_view extension);

// Reads a whole file; throws Error naming path when it is missing or unreadable.
std::string readFile(const std::string& path);

}  // namespace nephele
