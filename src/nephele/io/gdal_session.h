// gdal_session.h: what the GDAL readers (image_io.cpp, georef.cpp) share, and only they
// include: one registration of the drivers, GDAL's error text captured per thread instead of
// printed, and datasets closed by their owner.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include <gdal_priv.h>

namespace nephele::gdal {

inline void registerGdal() {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
}

// Collects GDAL's error text for the current thread instead of printing it.
class ErrorCapture {
public:
    ErrorCapture() { CPLPushErrorHandlerEx(&ErrorCapture::handler, this); }
    ~ErrorCapture() { CPLPopErrorHandler(); }
    ErrorCapture(const ErrorCapture&) = delete;
    ErrorCapture& operator=(const ErrorCapture&) = delete;
    std::string message(const std::string& fallback = "unknown GDAL error") const {
        return message_.empty() ? fallback : message_;
    }

private:
    static void CPL_STDCALL handler(CPLErr level, CPLErrorNum, const char* msg) {
        auto* self = static_cast<ErrorCapture*>(CPLGetErrorHandlerUserData());
        if (self && level >= CE_Failure && self->message_.empty() && msg) self->message_ = msg;
    }
    std::string message_;
};

struct DatasetCloser {
    void operator()(GDALDataset* ds) const { GDALClose(GDALDataset::ToHandle(ds)); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

}  // namespace nephele::gdal
