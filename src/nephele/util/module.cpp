#include "nephele/util/module.h"

#include "nephele/util/error.h"

#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include <dlfcn.h>
#include <fmt/format.h>
#include <link.h>

// Set for this file only by CMake (src/nephele/CMakeLists.txt, python/CMakeLists.txt).
#ifndef NEPHELE_MODULE_BUILD_DIR
#define NEPHELE_MODULE_BUILD_DIR ""
#endif
#ifndef NEPHELE_MODULE_INSTALL_DIR
#define NEPHELE_MODULE_INSTALL_DIR ""
#endif

namespace nephele {

namespace {

// The folder of the executable or shared object that holds this function.
std::string ownFolder() {
    Dl_info info{};
    link_map* map = nullptr;
    if (dladdr1(reinterpret_cast<void*>(&ownFolder), &info, reinterpret_cast<void**>(&map), RTLD_DL_LINKMAP) == 0)
        return {};
    std::error_code ec;
    std::filesystem::path file;
    // The main program's link map has no name (and dli_fname is then argv[0], maybe a bare name).
    if (!map || !map->l_name || !map->l_name[0]) file = std::filesystem::read_symlink("/proc/self/exe", ec);
    else file = map->l_name;
    if (ec || file.empty()) return {};
    std::filesystem::path canonical = std::filesystem::weakly_canonical(file, ec);
    return (ec ? file : canonical).parent_path().string();
}

struct Slot {
    std::once_flag once;
    const void* api = nullptr;
    std::string error;
};

void openModule(Slot& slot, const std::string& name, const char* entry, uint32_t version) {
    const std::string file = fmt::format("libnephele_{}.so", name);
    std::string tried;
    for (const std::string& dir : moduleDirs()) {
        const std::string path = (std::filesystem::path(dir) / file).string();
        std::error_code ec;
        if (!std::filesystem::exists(path, ec)) {
            tried += fmt::format("\n  {}: not there", path);
            continue;
        }
        void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle) {
            const char* why = dlerror();
            tried += fmt::format("\n  {}: {}", path, why ? why : "dlopen failed");
            continue;
        }
        using Entry = const void* (*)(uint32_t);
        auto get = reinterpret_cast<Entry>(dlsym(handle, entry));
        if (!get) {
            const char* why = dlerror();
            tried += fmt::format("\n  {}: {}", path, why ? std::string(why) : fmt::format("no symbol {}", entry));
            continue;
        }
        if (const void* api = get(version)) {
            slot.api = api;  // the module stays open until the process ends
            return;
        }
        tried += fmt::format("\n  {}: built from other sources (not interface version {})", path, version);
    }
    slot.error = fmt::format("cannot load nephele's {} module {} (set NEPHELE_MODULE_DIR to its folder); tried:{}",
                             name, file, tried);
}

}  // namespace

std::vector<std::string> moduleDirs() {
    std::vector<std::string> dirs;
    auto add = [&](const std::string& dir) {
        if (dir.empty()) return;
        for (const std::string& d : dirs)
            if (d == dir) return;
        dirs.push_back(dir);
    };
    if (const char* env = std::getenv("NEPHELE_MODULE_DIR")) add(env);
    add(ownFolder());
    add(NEPHELE_MODULE_BUILD_DIR);
    add(NEPHELE_MODULE_INSTALL_DIR);
    return dirs;
}

const void* moduleApi(const std::string& name, const char* entry, uint32_t version) {
    static std::mutex mutex;
    static std::map<std::string, std::unique_ptr<Slot>> slots;
    Slot* slot = nullptr;
    {
        std::lock_guard lock(mutex);
        std::unique_ptr<Slot>& s = slots[name];
        if (!s) s = std::make_unique<Slot>();
        slot = s.get();
    }
    std::call_once(slot->once, [&] { openModule(*slot, name, entry, version); });
    if (!slot->api) throw Error(slot->error);
    return slot->api;
}

}  // namespace nephele
