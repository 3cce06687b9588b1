#include "nephele/util/file_io.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace nephele {

namespace fs = std::filesystem;

namespace {

fs::path folderOf(const std::string& path) {
    fs::path parent = fs::path(path).parent_path();
    return parent.empty() ? fs::path(".") : parent;
}

fs::path resolved(const std::string& path) {
    std::error_code ec;
    fs::path abs = fs::absolute(path, ec);
    if (ec) return fs::path(path).lexically_normal();
    fs::path canonical = fs::weakly_canonical(abs, ec);
    return ec ? abs.lexically_normal() : canonical;
}

// What identifies the file a path reaches: its device and inode when it exists (so hard and
// symbolic links count), else its resolved absolute path.
struct FileKey {
    bool exists = false;
    dev_t device = 0;
    ino_t inode = 0;
    std::string path;
    auto operator<=>(const FileKey&) const = default;
};

FileKey keyOf(const std::string& path) {
    FileKey k;
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
        k.exists = true;
        k.device = st.st_dev;
        k.inode = st.st_ino;
    } else {
        k.path = resolved(path).string();
    }
    return k;
}

// "the input image a.png", or "... a.png (the same file, through a link ...)" when the two
// names differ.
std::string describe(const FileRole& f, const std::string& other) {
    std::string text = f.role + " " + f.path;
    if (fs::path(f.path).lexically_normal() != fs::path(other).lexically_normal())
        text += " (the same file, through a link or another name)";
    return text;
}

}  // namespace

bool sameFile(const std::string& a, const std::string& b) {
    if (a.empty() || b.empty()) return false;
    return keyOf(a) == keyOf(b);
}

void refuseOverwrite(const std::vector<FileRole>& inputs, const std::vector<FileRole>& outputs) {
    std::map<FileKey, const FileRole*> read, written;
    for (const FileRole& in : inputs)
        if (!in.path.empty()) read.emplace(keyOf(in.path), &in);
    for (const FileRole& out : outputs) {
        if (out.path.empty()) continue;
        const FileKey key = keyOf(out.path);
        if (auto it = read.find(key); it != read.end())
            throw UsageError("output " + out.path + " is the input " + describe(*it->second, out.path) +
                             ": nephele never writes over a file it reads; choose another output name");
        if (auto [it, fresh] = written.emplace(key, &out); !fresh)
            throw UsageError("output " + out.path + " (" + out.role + ") is also the " +
                             describe(*it->second, out.path) +
                             ": one would replace the other; give them different names");
    }
}

void checkOutputPath(const std::string& path) {
    if (path.empty()) throw Error("output path is empty");
    fs::path folder = folderOf(path);
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) throw fileError(path, "output folder '" + folder.string() + "' does not exist");
    if (fs::is_directory(path, ec)) throw fileError(path, "is a folder; expected a file name");
    if (::access(folder.c_str(), W_OK) != 0)
        throw fileError(path, "output folder '" + folder.string() + "' is not writable");
}

void writeFileAtomic(const std::string& path, std::span<const char> bytes) {
    checkOutputPath(path);
    // The temporary lives beside the target so that rename() is atomic (same file system).
    std::string tmpl = path + ".tmp.XXXXXX";
    int fd = ::mkstemp(tmpl.data());
    if (fd < 0) throw fileError(path, std::string("cannot create a temporary file: ") + std::strerror(errno));
    const char* data = bytes.data();
    size_t left = bytes.size();
    while (left > 0) {
        ssize_t n = ::write(fd, data, left);
        if (n < 0) {
            if (errno == EINTR) continue;
            int err = errno;
            ::close(fd);
            ::unlink(tmpl.c_str());
            throw fileError(path, std::string("write failed: ") + std::strerror(err));
        }
        data += n;
        left -= static_cast<size_t>(n);
    }
    if (::fsync(fd) != 0 && errno != EINVAL) {
        int err = errno;
        ::close(fd);
        ::unlink(tmpl.c_str());
        throw fileError(path, std::string("write failed: ") + std::strerror(err));
    }
    if (::close(fd) != 0) {
        int err = errno;
        ::unlink(tmpl.c_str());
        throw fileError(path, std::string("write failed: ") + std::strerror(err));
    }
    ::chmod(tmpl.c_str(), 0644);
    if (std::rename(tmpl.c_str(), path.c_str()) != 0) {
        int err = errno;
        ::unlink(tmpl.c_str());
        throw fileError(path, std::string("cannot rename the temporary file into place: ") + std::strerror(err));
    }
}

void writeFileAtomic(const std::string& path, const std::string& text) {
    writeFileAtomic(path, std::span<const char>(text.data(), text.size()));
}

void writeFileAtomicWith(const std::string& path, const std::string& suffix,
                         const std::function<void(const std::string& temporary)>& write) {
    checkOutputPath(path);
    const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + suffix;
    try {
        write(tmp);
    } catch (const Error& e) {
        std::remove(tmp.c_str());
        throw;
    } catch (const std::exception& e) {
        std::remove(tmp.c_str());
        throw fileError(path, e.what());
    }
    std::error_code ec;
    if (!fs::exists(tmp, ec)) throw fileError(path, "the writer produced no file");
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        int err = errno;
        std::remove(tmp.c_str());
        throw fileError(path, std::string("cannot rename the temporary file into place: ") + std::strerror(err));
    }
}

void createOutputFolder(const std::string& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw fileError(dir, "cannot create the output folder: " + ec.message());
    if (!std::filesystem::is_directory(dir)) throw fileError(dir, "cannot create the output folder: not a folder");
}

bool hasExtension(const std::string& path, std::string_view extension) {
    if (path.size() < extension.size()) return false;
    return std::equal(
        extension.begin(), extension.end(), path.end() - std::ptrdiff_t(extension.size()), [](char a, char b) {
            return std::tolower(static_cast<unsigned char>(a)) == std::tolower(static_cast<unsigned char>(b));
        });
}

std::string readFile(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw fileError(path, "file not found");
    if (fs::is_directory(path, ec)) throw fileError(path, "is a folder, not a file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw fileError(path, "cannot open for reading");
    // Straight into a string of the file's size (a stringstream copies it twice); a file that
    // grows or shrinks meanwhile is read to its end.
    std::string text;
    const auto size = fs::file_size(path, ec);
    if (!ec) text.resize(size_t(size));
    in.read(text.data(), std::streamsize(text.size()));
    text.resize(size_t(in.gcount()));
    if (in.bad()) throw fileError(path, "read failed");
    if (in) {  // not at the end yet: the rest
        std::ostringstream ss;
        ss << in.rdbuf();
        text += ss.str();
    }
    return text;
}

}  // namespace nephele
