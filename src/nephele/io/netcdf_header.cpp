// netcdf_header.cpp: the classic NetCDF header walk (NetCDF "Classic Format Specification",
// Unidata, CDF-1/CDF-2/CDF-5): every count is checked against the bytes left before it is
// trusted, so nothing here or in libnetcdf allocates from a count the file cannot back.
#include "nephele/io/netcdf_header.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

namespace nephele {

namespace {

struct HeaderProblem {
    std::string what;
};

// Big-endian reads through a small window, so a file on disk is read once, in order.
class Cursor {
public:
    Cursor(const ReadAt& read, uint64_t size, uint64_t pos) : read_(read), size_(size), pos_(pos) {}

    uint64_t remaining() const { return size_ - pos_; }

    void need(uint64_t n, const std::string& what) const {
        if (n > remaining())
            throw HeaderProblem{
                fmt::format("corrupt NetCDF header: it is cut off in {} (byte {} of {})", what, pos_, size_)};
    }

    uint64_t number(int bytes, const std::string& what) {
        need(uint64_t(bytes), what);
        std::array<uint8_t, 8> b{};
        fill(std::span<uint8_t>(b.data(), size_t(bytes)));
        uint64_t v = 0;
        for (int i = 0; i < bytes; ++i) v = v << 8 | b[size_t(i)];
        pos_ += uint64_t(bytes);
        return v;
    }

    void skip(uint64_t n, const std::string& what) {
        need(n, what);
        pos_ += n;
    }

private:
    void fill(std::span<uint8_t> out) {
        if (pos_ < windowStart_ || pos_ + out.size() > windowStart_ + window_.size()) {
            window_.resize(size_t(std::min<uint64_t>(kWindow, size_ - pos_)));
            size_t got = read_(pos_, window_);
            window_.resize(got);
            windowStart_ = pos_;
            if (got < out.size()) throw HeaderProblem{fmt::format("cannot read byte {} of the NetCDF header", pos_)};
        }
        std::memcpy(out.data(), window_.data() + (pos_ - windowStart_), out.size());
    }

    static constexpr uint64_t kWindow = 64 * 1024;
    const ReadAt& read_;
    uint64_t size_, pos_;
    std::vector<uint8_t> window_;
    uint64_t windowStart_ = 0;
};

// Bytes of one value of an nc_type (1 byte .. 6 double; CDF-5 adds 7 ubyte .. 11 uint64).
int typeSize(uint64_t type) {
    switch (type) {
        case 1:
        case 2:
        case 7:
            return 1;
        case 3:
        case 8:
            return 2;
        case 4:
        case 5:
        case 9:
            return 4;
        case 6:
        case 10:
        case 11:
            return 8;
        default:
            return 0;
    }
}

uint64_t padded(uint64_t n) { return (n + 3) / 4 * 4; }

class HeaderWalk {
public:
    HeaderWalk(Cursor& in, int version) : in_(in), countBytes_(version == 5 ? 8 : 4), version_(version) {}

    void walk() {
        in_.number(countBytes_, "the record count");
        list(0x0A, "dimensions", 2 * uint64_t(countBytes_), [&] {
            name("a dimension's name");
            in_.number(countBytes_, "a dimension's length");
        });
        attributes("global attributes");
        const uint64_t beginBytes = version_ == 1 ? 4 : 8;
        const uint64_t minVariable = 4 * uint64_t(countBytes_) + 8 + beginBytes;
        list(0x0B, "variables", minVariable, [&] {
            name("a variable's name");
            uint64_t ndims = in_.number(countBytes_, "a variable's dimension count");
            bounded(ndims, uint64_t(countBytes_), "dimension ids of a variable");
            in_.skip(ndims * uint64_t(countBytes_), "a variable's dimension ids");
            attributes("attributes of a variable");
            in_.number(4, "a variable's type");
            in_.number(countBytes_, "a variable's size");
            in_.skip(beginBytes, "a variable's offset");
        });
    }

private:
    // tag nelems [entry ...]; an empty list may carry any tag (libnetcdf reads it so).
    template <class Entry>
    void list(uint64_t tag, const std::string& what, uint64_t minEntryBytes, Entry&& entry) {
        const std::string header = fmt::format("the list of {}", what);
        uint64_t t = in_.number(4, header);
        uint64_t n = in_.number(countBytes_, header);
        if (n == 0) return;
        if (t != tag)
            throw HeaderProblem{
                fmt::format("corrupt NetCDF header: the list of {} has tag {} (expected {})", what, t, tag)};
        bounded(n, minEntryBytes, what);
        for (uint64_t i = 0; i < n; ++i) entry();
    }

    void attributes(const std::string& what) {
        list(0x0C, what, 2 * uint64_t(countBytes_) + 4, [&] {
            name("an attribute's name");
            uint64_t type = in_.number(4, "an attribute's type");
            int size = typeSize(type);
            if (size == 0)
                throw HeaderProblem{fmt::format("corrupt NetCDF header: an attribute has unknown type {}", type)};
            uint64_t n = in_.number(countBytes_, "an attribute's length");
            bounded(n, uint64_t(size), "values of an attribute");
            in_.skip(padded(n * uint64_t(size)), "an attribute's values");
        });
    }

    void name(const std::string& what) {
        uint64_t n = in_.number(countBytes_, what);
        bounded(n, 1, "characters in a name");
        in_.skip(padded(n), what);
    }

    // A count of entries of at least minBytes each must fit in what is left of the file.
    void bounded(uint64_t count, uint64_t minBytes, const std::string& what) const {
        if (count > in_.remaining() / minBytes)
            throw HeaderProblem{fmt::format("corrupt NetCDF header: it declares {} {} but only {} bytes follow", count,
                                            what, in_.remaining())};
    }

    Cursor& in_;
    int countBytes_, version_;
};

}  // namespace

std::string classicNetcdfHeaderProblem(const ReadAt& read, uint64_t fileSize) {
    std::array<uint8_t, 4> magic{};
    if (fileSize < 4 || read(0, magic) != 4) return "";
    if (magic[0] != 'C' || magic[1] != 'D' || magic[2] != 'F') return "";
    const int version = magic[3];
    if (version != 1 && version != 2 && version != 5) return "";
    try {
        Cursor in(read, fileSize, 4);
        HeaderWalk(in, version).walk();
    } catch (const HeaderProblem& p) {
        return p.what;
    }
    return "";
}

std::string classicNetcdfHeaderProblem(std::span<const uint8_t> bytes) {
    ReadAt read = [bytes](uint64_t offset, std::span<uint8_t> out) -> size_t {
        if (offset >= bytes.size()) return 0;
        size_t n = std::min<size_t>(out.size(), size_t(bytes.size() - offset));
        std::memcpy(out.data(), bytes.data() + offset, n);
        return n;
    };
    return classicNetcdfHeaderProblem(read, bytes.size());
}

}  // namespace nephele
