#include "nephele/io/mosaic_files.h"

#include "nephele/io/background_file.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <nlohmann/json.hpp>

namespace nephele {

MosaicResult mosaicModelFiles(const std::vector<std::string>& paths, const MosaicOptions& options) {
    std::vector<CloudModel> models;
    std::vector<Image> backgrounds;
    models.reserve(paths.size());
    backgrounds.reserve(paths.size());
    for (const std::string& p : paths) {
        models.push_back(readModel(p));
        if (!models.back().projection.isGeostationary())
            throw fileError(p, "is not a geostationary model (fit a full disk with --projection geostationary)");
        backgrounds.push_back(loadBackground(models.back(), p));
    }
    std::vector<MosaicDisk> disks;
    for (size_t k = 0; k < paths.size(); ++k) disks.push_back({&models[k], &backgrounds[k], paths[k]});
    return mosaicDisks(disks, options);
}

std::vector<FileRole> mosaicInputFiles(const std::vector<std::string>& paths) {
    std::vector<FileRole> files;
    for (const std::string& p : paths) {
        files.push_back({p, "model"});
        files.push_back({backgroundImagePath(readModel(p), p), "background of an input model"});
    }
    return files;
}

void writeMosaic(const std::string& path, MosaicResult& result) {
    writeModelFiles(path, result.model, result.background);
}

nlohmann::json mosaicReport(const MosaicResult& r, const MosaicOptions& options) {
    nlohmann::json disks = nlohmann::json::array();
    for (const MosaicPart& p : r.parts)
        disks.push_back({{"model", p.name},
                         {"metaballs_in", p.metaballsIn},
                         {"metaballs_kept", p.metaballsKept},
                         {"lead_area", p.leadArea}});
    return {{"width", r.model.width},
            {"height", r.model.height},
            {"pixel_size_km", r.model.pixelSizeKm},
            {"seam_deg", options.seamDeg},
            {"metaballs", r.model.metaballs.size()},
            {"unseen_area", r.unseenArea},
            {"disks", disks}};
}

}  // namespace nephele
