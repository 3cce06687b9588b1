// module.h: the plug-in modules that hold the heavy libraries (GDAL, OpenVDB, OpenCV), opened
// with dlopen on first use so that a command that needs none of them does not pay for loading
// them (about 150 ms of relocations before main(); README.md, "Layout").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace nephele {

// The struct of function pointers that module `name` (libnephele_NAME.so) returns from its one
// extern "C" entry point `entry`, called with `version` (the interface's, from its header).
// Opens the module once per process (thread-safe); later calls return the same pointer. Throws
// Error naming each path tried, with dlerror(), when no folder has a module that opens, or when
// the module was built from other sources (another interface version).
const void* moduleApi(const std::string& name, const char* entry, uint32_t version);

// The folders searched for modules, in order: $NEPHELE_MODULE_DIR when set; the folder of the
// file that holds this library (the nephele program, the Python extension, a test program);
// the build tree's module folder; the folder cmake --install puts them in (when it does).
std::vector<std::string> moduleDirs();

}  // namespace nephele
