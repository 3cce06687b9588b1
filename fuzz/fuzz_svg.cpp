// Fuzz target: SVG flow curves: the path-data parser (parseSvgPath) on the raw input, and the
// whole SVG reader (XML, transforms, viewBox) on it as a document.
#include "nephele/animate/flow.h"
#include "nephele/io/flow_file.h"
#include "nephele/util/error.h"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        (void)nephele::parseSvgPath(text);
    } catch (const nephele::Error&) {
    }
    try {
        (void)nephele::readFlowSvgText(text, "fuzz.svg", 720, 480);
    } catch (const nephele::Error&) {
    }
    return 0;
}
