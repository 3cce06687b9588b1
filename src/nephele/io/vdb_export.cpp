#include "nephele/io/vdb_export.h"

#include "nephele/core/volume.h"
#include "nephele/io/vdb_api.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "nephele/util/flag_check.h"
#include "nephele/util/limits.h"
#include "nephele/util/module.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

#include <fmt/format.h>
#include <unistd.h>

namespace nephele {

namespace {

// The OpenVDB module's functions (OpenVDB initialised). Throws Error when it cannot be loaded.
const NepheleVdbApi& vdb() {
    static const NepheleVdbApi* table =
        static_cast<const NepheleVdbApi*>(moduleApi("vdb", NEPHELE_VDB_API_ENTRY, NEPHELE_VDB_API_VERSION));
    return *table;
}

// OpenVDB stamps each file with a random UUID (used only to tell files apart in caches). Replace
// it with one derived from the rest of the file (64-bit FNV-1a, twice), so that the same model
// and flags give byte-identical files. The header is: magic (8 bytes), file version, library
// major and minor (4 each), a grid-offsets flag (1), then the UUID as 36 ASCII characters.
void makeUuidDeterministic(const std::string& file, const std::string& name) {
    constexpr size_t kAt = 21, kLength = 36;
    std::string bytes = readFile(file);
    if (bytes.size() < kAt + kLength || bytes[kAt + 8] != '-') throw fileError(name, "unexpected OpenVDB header");
    uint64_t h[2] = {0xcbf29ce484222325ull, 0x84222325cbf29ce4ull};
    for (size_t i = 0; i < bytes.size(); ++i) {
        if (i >= kAt && i < kAt + kLength) continue;
        for (uint64_t& v : h) v = (v ^ uint8_t(bytes[i])) * 0x100000001b3ull;
    }
    const std::string hex = fmt::format("{:016x}{:016x}", h[0], h[1]);
    const std::string uuid = hex.substr(0, 8) + "-" + hex.substr(8, 4) + "-" + hex.substr(12, 4) + "-" +
                             hex.substr(16, 4) + "-" + hex.substr(20, 12);
    std::FILE* f = std::fopen(file.c_str(), "r+b");
    bool ok = f && std::fseek(f, long(kAt), SEEK_SET) == 0 && std::fwrite(uuid.data(), 1, kLength, f) == kLength;
    if (f) ok = std::fclose(f) == 0 && ok;
    if (!ok) throw fileError(name, "write failed (cannot stamp the file's UUID)");
}

// Eq. 1 integrated over the part of a spheroid (semi-axes R, R, H) above z = 0, per unit density.
// A slice at t = (z - cz) / H holds pi R^2 (8/27 - G(t^2)), G(s) = (9s - 11s^2 + 17/3 s^3 - s^4) / 9
// the integral of f from 0 to s; P below is that slice mass integrated over t (the whole
// spheroid: P(1) - P(-1) = 0.2596, i.e. 736 pi / 2835 R^2 H).
double massAboveGround(const WorldBall& b) {
    auto P = [](double t) {
        const double t2 = t * t;
        return 8.0 * t / 27.0 - t * t2 * (3.0 - t2 * (11.0 / 5.0 - t2 * (17.0 / 21.0 - t2 / 9.0))) / 9.0;
    };
    const double t0 = std::clamp(-double(b.center.z) / b.halfHeightKm, -1.0, 1.0);
    return std::numbers::pi * double(b.radiusKm) * b.radiusKm * b.halfHeightKm * (P(1.0) - P(t0));
}

}  // namespace

void checkVdbExportOptions(const VdbExportOptions& options) {
    if (options.voxelKm) checkFlagPositive(*options.voxelKm, "--voxel-size");
    if (options.extinction) checkFlagPositive(*options.extinction, "--extinction");
}

VdbExportStats exportVdb(const CloudModel& model, const std::string& path, const VdbExportOptions& options) {
    checkVdbExportOptions(options);
    const NepheleVdbApi& api = vdb();
    checkOutputPath(path);  // before the work
    const float c = options.extinction ? *options.extinction : defaultExtinction(model);
    if (!(c > 0 && std::isfinite(c))) throw Error(fmt::format("the extinction must be > 0, got {:g}", c));
    VolumeOptions vo;
    if (options.voxelKm) {
        // Cubic voxels (OpenVDB's own ray intersector, vdb_render, takes only uniform voxels).
        vo.voxelKm = vo.voxelZKm = *options.voxelKm;
        vo.maxNodes = int64_t(1) << 40;  // the user asked for this size
    }
    const Spacing sp = latticeSpacing(model, vo);
    const double hx = sp.horizontal, hz = sp.vertical;

    struct GridCloser {
        const NepheleVdbApi* api;
        void operator()(void* g) const { api->destroyGrid(g); }
    };
    std::unique_ptr<void, GridCloser> owned(api.createGrid("density", hx, hz), GridCloser{&api});
    if (!owned) throw Error(std::string("cannot make an OpenVDB grid: ") + api.lastError());
    void* grid = owned.get();
    api.stringMeta(grid, "units", "km");
    api.stringMeta(grid, "values", "extinction");
    api.stringMeta(grid, "value_units", "1/km");
    api.floatMeta(grid, "extinction_per_density", c);
    api.stringMeta(grid, "source", "nephele (Eq. 1 of Dobashi et al. 1999)");

    // Memory: at most every voxel of every metaball's box active (leaf nodes hold 4 bytes a
    // voxel and their masks; 8 with the tree above them), and never more than the whole box.
    const std::vector<WorldBall> balls = worldBalls(model);
    double boxVoxels = 0;
    for (const WorldBall& b : balls)
        boxVoxels += (2 * b.radiusKm / hx + 2) * (2 * b.radiusKm / hx + 2) * (2 * b.halfHeightKm / hz + 2);
    requireMemory(
        fmt::format("the OpenVDB grid of {} metaballs at {:.3g} x {:.3g} x {:.3g} km voxels", balls.size(), hx, hx, hz),
        uint64_t(std::min(boxVoxels * 8.0, 1e19)));

    // Splat each metaball over its voxels (y flipped to north); z >= 0 only (the ground). Sum
    // the voxels' values and each metaball's exact integral above the ground, to say how much of
    // the cloud the voxels keep.
    float maxValue = 0;
    double gridSum = 0, exactMass = 0;
    for (const WorldBall& b : balls) {
        exactMass += double(c) * b.density * massAboveGround(b);
        const double cy = -b.center.y;
        const double invR2 = 1.0 / (double(b.radiusKm) * b.radiusKm),
                     invH2 = 1.0 / (double(b.halfHeightKm) * b.halfHeightKm);
        const int i0 = int(std::floor((b.center.x - b.radiusKm) / hx)),
                  i1 = int(std::ceil((b.center.x + b.radiusKm) / hx));
        const int j0 = int(std::floor((cy - b.radiusKm) / hx)), j1 = int(std::ceil((cy + b.radiusKm) / hx));
        const int k0 = std::max(0, int(std::floor((b.center.z - b.halfHeightKm) / hz))),
                  k1 = int(std::ceil((b.center.z + b.halfHeightKm) / hz));
        for (int k = k0; k <= k1; ++k) {
            double dz = k * hz - b.center.z, sz = dz * dz * invH2;
            if (sz >= 1) continue;
            for (int j = j0; j <= j1; ++j) {
                double dy = j * hx - cy, syz = sz + dy * dy * invR2;
                if (syz >= 1) continue;
                for (int i = i0; i <= i1; ++i) {
                    double dx = i * hx - b.center.x, s = syz + dx * dx * invR2;
                    if (s >= 1) continue;
                    float v = c * b.density * fieldFunction(float(s));
                    if (v <= 0) continue;
                    gridSum += v;
                    maxValue = std::max(maxValue, api.add(grid, i, j, k, v));
                }
            }
        }
    }

    // Voxels so coarse that no centre falls inside a metaball would write an empty volume.
    if (api.activeVoxels(grid) == 0 && exactMass > 0) {
        double thinnest = 1e30;
        for (const WorldBall& b : balls)
            if (b.density > 0) thinnest = std::min(thinnest, 2.0 * std::min(b.radiusKm, b.halfHeightKm));
        throw Error(fmt::format(
            "--voxel-size {:g} km leaves every voxel centre outside the {} metaballs (the thinnest is {:.3g} km "
            "thick): use a smaller size",
            hx, balls.size(), thinnest));
    }

    // Model version 2: each column times the detail factor D at its (x, y) (y flipped back).
    if (!model.detail.empty()) {
        struct Detail {
            const CloudModel& model;
            float toPixel;
            double hx;
            float maxValue;
        } detail{model, float(1.0 / model.pixelSizeKm), hx, 0};
        api.mapActive(
            grid,
            [](void* context, const int32_t ijk[3], float value) {
                Detail& d = *static_cast<Detail*>(context);
                const float v =
                    value * detailAt(d.model, float(ijk[0] * d.hx) * d.toPixel, float(-ijk[1] * d.hx) * d.toPixel);
                d.maxValue = std::max(d.maxValue, v);
                return v;
            },
            &detail);
        maxValue = detail.maxValue;
    }

    VdbExportStats stats;
    stats.activeVoxels = api.activeVoxels(grid);
    stats.voxelKm = float(hx);
    stats.voxelZKm = float(hz);
    stats.extinction = c;
    stats.maxExtinction = maxValue;
    stats.maxDensity = maxValue / c;
    stats.massKept = exactMass > 0 ? float(gridSum * hx * hx * hz / exactMass) : 1.0f;

    writeFileAtomicWith(path, ".vdb", [&](const std::string& tmp) {
        // io::File does not report failed writes (a full disk leaves a short file and no
        // error): the module reads the grid back and compares, so a bad file is never renamed
        // into place.
        const int status = api.write(grid, tmp.c_str());
        if (status == 1) throw fileError(path, std::string("cannot write the OpenVDB file: ") + api.lastError());
        if (status != 0)
            throw fileError(path, std::string("write failed (the file read back is incomplete; is the disk full?): ") +
                                      api.lastError());
        makeUuidDeterministic(tmp, path);
    });
    return stats;
}

float sampleVdb(const std::string& path, double x, double y, double z) {
    const NepheleVdbApi& api = vdb();
    float value = 0;
    switch (api.sample(path.c_str(), "density", x, y, z, &value)) {
        case 0:
            return value;
        case 1:
            throw fileError(path, std::string("cannot read the OpenVDB file: ") + api.lastError());
        case 2:
            throw fileError(path, "grid 'density' is not a float grid");
        default:
            throw fileError(path, api.lastError());
    }
}

}  // namespace nephele
