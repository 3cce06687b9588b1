#include "nephele/file_io.h"

#include "nephele/error.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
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

}  // namespace

void checkOutputPath(const std::string& path) {
    if (path.empty()) throw Error("output path is empty");
    fs::path folder = folderOf(path);
    std::error_code ec;
    if (!fs::is_directory(folder, ec))
        throw fileError(path, "output folder '" + folder.string() + "' does not exist");
    if (fs::is_directory(path, ec))
        throw fileError(path, "is a folder; expected a file name");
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

std::string readFile(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw fileError(path, "file not found");
    if (fs::is_directory(path, ec)) throw fileError(path, "is a folder, not a file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw fileError(path, "cannot open for reading");
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) throw fileError(path, "read failed");
    return ss.str();
}

}  // namespace nephele
