// Fuzz target: the flow curve JSON reader (readFlowJson), then the flow field it defines.
#include "nephele/animate/flow.h"
#include "nephele/io/flow_file.h"
#include "nephele/util/error.h"

#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
    try {
        std::vector<nephele::FlowCurve> curves = nephele::readFlowJson(in, "fuzz.json");
        for (const nephele::FlowCurve& c : curves) (void)nephele::closestPoint(c, {10.0f, 10.0f});
    } catch (const nephele::Error&) {
    }
    return 0;
}
