// mosaic_files.h: nephele mosaic's files: geostationary model files (and their backgrounds) in,
// one whole-Earth model (and its background) out (core/mosaic.h does the work).
#pragma once

#include "nephele/core/mosaic.h"
#include "nephele/util/file_io.h"

#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace nephele {

// Reads each model file and its background (relative to it), then mosaics them. Throws Error
// naming the file.
MosaicResult mosaicModelFiles(const std::vector<std::string>& modelPaths, const MosaicOptions& options);

// The files mosaicModelFiles reads (each model and its background image), for refuseOverwrite.
std::vector<FileRole> mosaicInputFiles(const std::vector<std::string>& modelPaths);

// Writes the mosaic's model to path, its background image beside it (io/background_file.h).
void writeMosaic(const std::string& path, MosaicResult& result);

// The --report: width, height, pixel size, metaballs, and per disk its metaballs in and kept and
// the share of the Earth's surface it leads; the share no disk sees.
nlohmann::json mosaicReport(const MosaicResult& result, const MosaicOptions& options);

}  // namespace nephele
