#include "huge_pages.h"

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include <unistd.h>

namespace nephele::cli {

namespace {

constexpr const char* kTunable = "glibc.malloc.hugetlb";
constexpr const char* kSetting = "glibc.malloc.hugetlb=1";
// Set for the second process: the user's GLIBC_TUNABLES before ours, as "set:VALUE" or "unset".
constexpr const char* kMarker = "NEPHELE_GLIBC_TUNABLES_BEFORE";

std::string& status() {
    static std::string s = "malloc on the kernel's default pages";
    return s;
}

// The transparent huge page mode in brackets: "always", "madvise" or "never" ("" if unknown).
std::string thpMode() {
    std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string line;
    std::getline(in, line);
    const size_t open = line.find('['), close = line.find(']');
    return open != std::string::npos && close > open ? line.substr(open + 1, close - open - 1) : std::string();
}

}  // namespace

void restartWithHugePageMalloc(char** argv) {
    if (const char* before = std::getenv(kMarker)) {
        // The second process: glibc has read the tunable; the environment goes back as it was.
        if (std::strncmp(before, "set:", 4) == 0) setenv("GLIBC_TUNABLES", before + 4, 1);
        else unsetenv("GLIBC_TUNABLES");
        unsetenv(kMarker);
        status() = std::string("malloc on transparent huge pages (") + kSetting + ")";
        return;
    }
    const char* tunables = std::getenv("GLIBC_TUNABLES");
    if (tunables && std::strstr(tunables, kTunable)) {
        status() = std::string("malloc as GLIBC_TUNABLES says (") + tunables + ")";
        return;
    }
    const std::string mode = thpMode();
    if (mode != "madvise") {
        status() = "malloc on the kernel's default pages (transparent huge pages: " +
                   (mode.empty() ? std::string("unknown") : mode) + ")";
        return;
    }
    const std::string before = tunables ? std::string("set:") + tunables : std::string("unset");
    const std::string with = tunables && *tunables ? std::string(tunables) + ":" + kSetting : std::string(kSetting);
    if (setenv(kMarker, before.c_str(), 1) != 0 || setenv("GLIBC_TUNABLES", with.c_str(), 1) != 0) return;
    execv("/proc/self/exe", argv);
    // The exec failed (no /proc): carry on as we are, the environment as it was.
    if (tunables) setenv("GLIBC_TUNABLES", before.c_str() + 4, 1);
    else unsetenv("GLIBC_TUNABLES");
    unsetenv(kMarker);
    status() = "malloc on the kernel's default pages (could not run /proc/self/exe again)";
}

std::string hugePageMallocStatus() { return status(); }

}  // namespace nephele::cli
