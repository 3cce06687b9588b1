// Fuzz target: the model file reader (readModel). Any input must give a model or an Error.
#include "nephele/core/model.h"
#include "nephele/util/error.h"

#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
    try {
        nephele::CloudModel m = nephele::readModel(in, "fuzz.json");
        std::ostringstream out;  // what was accepted must also write back
        nephele::writeModel(out, m);
    } catch (const nephele::Error&) {
    }
    return 0;
}
