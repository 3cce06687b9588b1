// netcdf_header.h: a bounds check of classic NetCDF headers, run before libnetcdf reads one.
//
// libnetcdf (4.9, Debian 12) allocates the dimension, attribute and variable tables of a
// classic file from the counts in its header before it reads the entries, and when such an
// allocation fails it frees a table it never made and crashes (NC_hashmapfree(NULL), found by
// fuzz_image with allocations over 3 GiB failing as they do on a machine without overcommit).
// A corrupt header's count can ask for tens of GiB from a file of a few KiB. This check walks
// the header as the format specification lays it out (CDF-1, CDF-2 64-bit offset and CDF-5
// 64-bit data) and refuses any count or length that the bytes after it cannot hold, so every
// table libnetcdf then allocates is bounded by the file's size.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>

namespace nephele {

// Reads up to out.size() bytes at offset into out; returns how many it read.
using ReadAt = std::function<size_t(uint64_t offset, std::span<uint8_t> out)>;

// What is wrong with the header of a classic NetCDF file of fileSize bytes, or "" when it is
// sound or the bytes are not a classic NetCDF file at all (other formats are left to GDAL).
std::string classicNetcdfHeaderProblem(const ReadAt& read, uint64_t fileSize);

// The same for bytes in memory.
std::string classicNetcdfHeaderProblem(std::span<const uint8_t> bytes);

}  // namespace nephele
