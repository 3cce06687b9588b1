// gdal_session.h: what the GDAL readers (image_io.cpp, georef.cpp) share, and only they
// include: the GDAL module's table (io/gdal_api.h, opened on first use), GDAL's error text
// captured per thread instead of printed, and datasets closed by their owner.
#pragma once

#include "nephele/io/gdal_api.h"
#include "nephele/util/module.h"

#include <memory>
#include <string>

namespace nephele::gdal {

// The GDAL module's functions (its drivers registered). Throws Error when it cannot be loaded.
inline const NepheleGdalApi& api() {
    static const NepheleGdalApi* table =
        static_cast<const NepheleGdalApi*>(moduleApi("gdal", NEPHELE_GDAL_API_ENTRY, NEPHELE_GDAL_API_VERSION));
    return *table;
}

// Collects GDAL's error text for the current thread instead of printing it.
class ErrorCapture {
public:
    ErrorCapture() { api().pushCapture(); }
    ~ErrorCapture() { api().popCapture(); }
    ErrorCapture(const ErrorCapture&) = delete;
    ErrorCapture& operator=(const ErrorCapture&) = delete;
    std::string message(const std::string& fallback = "unknown GDAL error") const {
        std::string message = api().captured();
        return message.empty() ? fallback : message;
    }
};

struct DatasetCloser {
    void operator()(void* ds) const { api().close(ds); }
};
// An open dataset (a handle of the module's).
using DatasetPtr = std::unique_ptr<void, DatasetCloser>;

// A dataset's width, height and band count.
struct DatasetSize {
    int width = 0, height = 0, bands = 0;
};
inline DatasetSize sizeOf(void* ds) {
    DatasetSize s;
    api().size(ds, &s.width, &s.height, &s.bands);
    return s;
}

inline NepheleGdalBand bandInfo(void* ds, int band) {
    NepheleGdalBand info{};
    api().bandInfo(ds, band, &info);
    return info;
}

}  // namespace nephele::gdal
