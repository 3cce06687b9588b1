// The OpenVDB module (libnephele_vdb.so): nephele's calls into OpenVDB behind io/vdb_api.h. It
// links OpenVDB, not nephele_lib, and lets no exception out.
#include "nephele/io/vdb_api.h"

#include <exception>
#include <stdexcept>
#include <string>

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

namespace {

thread_local std::string lastMessage;

const char* lastError() { return lastMessage.c_str(); }

// The grid with the accessor that splatting goes through (it caches the nodes last visited).
struct Grid {
    openvdb::FloatGrid::Ptr grid;
    openvdb::FloatGrid::Accessor accessor;
    explicit Grid(openvdb::FloatGrid::Ptr g) : grid(std::move(g)), accessor(grid->getAccessor()) {}
};

Grid& grid(void* handle) { return *static_cast<Grid*>(handle); }

void* createGrid(const char* name, double hx, double hz) {
    try {
        openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(0.0f);
        g->setName(name);
        g->setGridClass(openvdb::GRID_FOG_VOLUME);
        openvdb::math::Mat4d xform = openvdb::math::Mat4d::identity();
        xform.preScale(openvdb::math::Vec3d(hx, hx, hz));
        g->setTransform(openvdb::math::Transform::createLinearTransform(xform));
        return new Grid(g);
    } catch (const std::exception& e) {
        lastMessage = e.what();
        return nullptr;
    }
}

void destroyGrid(void* handle) { delete static_cast<Grid*>(handle); }

void stringMeta(void* handle, const char* key, const char* value) {
    grid(handle).grid->insertMeta(key, openvdb::StringMetadata(value));
}

void floatMeta(void* handle, const char* key, float value) {
    grid(handle).grid->insertMeta(key, openvdb::FloatMetadata(value));
}

float add(void* handle, int i, int j, int k, float v) {
    Grid& g = grid(handle);
    const openvdb::Coord ijk(i, j, k);
    const float total = g.accessor.getValue(ijk) + v;
    g.accessor.setValue(ijk, total);
    return total;
}

void mapActive(void* handle, float (*f)(void* context, const int32_t ijk[3], float value), void* context) {
    for (auto it = grid(handle).grid->beginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        const int32_t ijk[3] = {c.x(), c.y(), c.z()};
        it.setValue(f(context, ijk, it.getValue()));
    }
}

int64_t activeVoxels(void* handle) { return int64_t(grid(handle).grid->activeVoxelCount()); }

int write(void* handle, const char* path) {
    const openvdb::FloatGrid::Ptr& g = grid(handle).grid;
    try {
        openvdb::io::File file(path);
        file.write({g});
        file.close();
    } catch (const std::exception& e) {
        lastMessage = e.what();
        return 1;
    }
    try {
        openvdb::io::File back(path);
        back.open();
        openvdb::GridBase::Ptr read = back.readGrid(g->getName());
        back.close();
        if (!read || read->activeVoxelCount() != g->activeVoxelCount()) throw std::runtime_error("grid differs");
    } catch (const std::exception& e) {
        lastMessage = e.what();
        return 2;
    }
    return 0;
}

int sample(const char* path, const char* name, double x, double y, double z, float* value) {
    try {
        openvdb::io::File file(path);
        file.open();
        openvdb::GridBase::Ptr base = file.readGrid(name);
        file.close();
        openvdb::FloatGrid::Ptr g = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
        if (!g) return 2;
        openvdb::tools::GridSampler<openvdb::FloatGrid, openvdb::tools::BoxSampler> sampler(*g);
        *value = sampler.wsSample(openvdb::Vec3R(x, y, z));
        return 0;
    } catch (const openvdb::Exception& e) {
        lastMessage = e.what();
        return 1;
    } catch (const std::exception& e) {
        lastMessage = e.what();
        return 3;
    }
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const void* nephele_vdb_api(uint32_t version) {
    static const NepheleVdbApi api = [] {
        openvdb::initialize();
        return NepheleVdbApi{NEPHELE_VDB_API_VERSION,
                             lastError,
                             createGrid,
                             destroyGrid,
                             stringMeta,
                             floatMeta,
                             add,
                             mapActive,
                             activeVoxels,
                             write,
                             sample};
    }();
    return version == NEPHELE_VDB_API_VERSION ? &api : nullptr;
}
