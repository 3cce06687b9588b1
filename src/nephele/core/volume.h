// volume.h: the cloud as a voxel lattice in world kilometres, the acceleration structure of
// the renderer: Eq. 1's density sampled on nodes, the optical depth toward the sun on the same
// nodes, and a coarse grid of block maxima for skipping empty space.
#pragma once

#include "nephele/core/model.h"
#include "nephele/util/vec3.h"
#include "nephele/util/zero_alloc.h"

#include <cstdint>
#include <vector>

namespace nephele {

// Which blocks of 4 x 4 x 4 cells of a lattice may hold a non-zero node: block (bi, bj, bk)
// covers nodes 4 bi .. 4 bi + 4 (shared with its neighbours) in each axis, like MacroGrid's.
// Outside the marked blocks every node is exactly 0.
struct BlockMask {
    static constexpr int kBlock = 4;
    int bx = 0, by = 0, bz = 0;
    std::vector<uint8_t> marked;
    bool empty() const { return marked.empty(); }
    bool at(int i, int j, int k) const {
        return marked[(size_t(k) * size_t(by) + size_t(j)) * size_t(bx) + size_t(i)] != 0;
    }
};

// A lattice's node values: zeros until written, and free where never written (zero_alloc.h).
using LatticeValues = std::vector<float, ZeroInitAllocator<float>>;

// Values on the nodes origin + (i, j, k) * voxel, read back by trilinear interpolation.
struct Lattice {
    int nx = 0, ny = 0, nz = 0;
    Vec3 origin;  // z = 0 is the ground
    Vec3 voxel;   // node spacing, km
    LatticeValues values;
    // buildDensityLattice's blocks that may hold density (empty: unknown, any may); the sun's
    // optical depth, the macro grid and the detail factor then touch only those.
    BlockMask occupied;

    size_t index(int i, int j, int k) const { return (size_t(k) * size_t(ny) + size_t(j)) * size_t(nx) + size_t(i); }
    // Trilinear value at p; 0 outside the lattice (no cloud there). Inline: the renderer's
    // march takes three a step.
    float sample(Vec3 p) const {
        return sampleNodes((p.x - origin.x) / voxel.x, (p.y - origin.y) / voxel.y, (p.z - origin.z) / voxel.z);
    }
    // The same at node coordinates (fx, fy, fz) = (p - origin) / voxel (a march computes them
    // along its ray without a division a sample).
    float sampleNodes(float fx, float fy, float fz) const {
        if (!(fx >= 0 && fy >= 0 && fz >= 0)) return 0.0f;
        const int i = int(fx), j = int(fy), k = int(fz);
        if (i >= nx - 1 || j >= ny - 1 || k >= nz - 1) return 0.0f;
        const float tx = fx - float(i), ty = fy - float(j), tz = fz - float(k);
        const float* v = values.data() + index(i, j, k);
        const size_t sy = size_t(nx), sz = size_t(nx) * size_t(ny);
        const float c00 = v[0] + tx * (v[1] - v[0]), c10 = v[sy] + tx * (v[sy + 1] - v[sy]);
        const float c01 = v[sz] + tx * (v[sz + 1] - v[sz]), c11 = v[sz + sy] + tx * (v[sz + sy + 1] - v[sz + sy]);
        const float c0 = c00 + ty * (c10 - c00), c1 = c01 + ty * (c11 - c01);
        return c0 + tz * (c1 - c0);
    }
    // Bilinear value at (x, y) on node level k; 0 outside.
    float sampleLevel(float x, float y, int k) const {
        return sampleLevelNodes((x - origin.x) / voxel.x, (y - origin.y) / voxel.y, k);
    }
    // The same at node coordinates (fx, fy) = ((x, y) - origin) / voxel.
    float sampleLevelNodes(float fx, float fy, int k) const {
        if (!(fx >= 0 && fy >= 0) || k < 0 || k >= nz) return 0.0f;
        const int i = int(fx), j = int(fy);
        if (i >= nx - 1 || j >= ny - 1) return 0.0f;
        const float tx = fx - float(i), ty = fy - float(j);
        const float* v = values.data() + index(i, j, k);
        const float c0 = v[0] + tx * (v[1] - v[0]), c1 = v[nx] + tx * (v[nx + 1] - v[nx]);
        return c0 + ty * (c1 - c0);
    }
    Vec3 upper() const {
        return origin + Vec3{voxel.x * float(nx - 1), voxel.y * float(ny - 1), voxel.z * float(nz - 1)};
    }
};

struct VolumeOptions {
    float voxelKm = 0;              // horizontal node spacing; 0: the model's pixel size
    float voxelZKm = 0;             // vertical node spacing; 0: from the thinnest common metaballs
    int64_t maxNodes = 24'000'000;  // spacing grows until the lattice fits
    // The finest footprint (km) of the pixels that will see the lattice (viewFootprintKm); 0:
    // none given. When voxelKm is 0 and it is 8 or more spacings, the horizontal spacing grows
    // by powers of two up to half of it (the vertical one stays): a small image gets a coarse
    // lattice, as it cannot show finer detail. That lattice is prefiltered to keep the cloud's
    // mass: a metaball narrower than 1.5 spacings is splatted widened to 1.5 spacings at a
    // density that keeps its integral over each level, and the detail factor is averaged over
    // each node's cell.
    float footprintKm = 0;
};

// The box the metaballs fill (km): the model's ground [0, W] x [0, H], widened to where
// metaballs reach, from the ground to the highest top.
struct Bounds {
    Vec3 lo, hi;
};
Bounds densityBounds(const CloudModel& model);

// World position (km) of a metaball's centre, and its horizontal and vertical semi-axes (km).
struct WorldBall {
    Vec3 center;
    float radiusKm, halfHeightKm, density;
};
std::vector<WorldBall> worldBalls(const CloudModel& model);
// Eq. 1 with spheroids, summed over every metaball (the exact density, for references); with
// the model, times its detail factor D at (x, y) (model version 2).
float exactDensity(const std::vector<WorldBall>& balls, Vec3 p);
float exactDensity(const CloudModel& model, const std::vector<WorldBall>& balls, Vec3 p);

// The node spacing (horizontal, vertical) buildDensityLattice uses for model; fix it in
// options to keep one spacing across the frames of an animation.
struct Spacing {
    float horizontal, vertical;
    bool prefiltered = false;  // the footprint coarsened the horizontal spacing (VolumeOptions)
};
Spacing latticeSpacing(const CloudModel& model, const VolumeOptions& options);

// The lattice of density over [0, W] x [0, H] x [0, top] (and beyond where metaballs reach),
// each column times the model's detail factor D (model version 2).
Lattice buildDensityLattice(const CloudModel& model, const VolumeOptions& options);
// The same at a spacing latticeSpacing gave (a caller that needs the spacing first).
Lattice buildDensityLatticeAt(const CloudModel& model, const Spacing& spacing);
// Multiplies each column of nodes by the model's detail factor D at its (x, y) (periodic in x on
// a map that wraps), or by D's mean over the node's cell when `average` (a prefiltered lattice);
// nothing for a model without detail. buildDensityLattice calls it.
void applyDetail(Lattice& lattice, const CloudModel& model, bool average = false);

// Optical depth c * integral of density from a point toward the sun (Eq. 5's tau(s)), stored
// on a lattice sheared along the sun: node (i, j, k) lies on the sun ray through ground point
// (u0 + i h, v0 + j h) at height k hz. Each ray is summed once from the top down (trapezoid
// rule, one bilinear density sample a level), so a lookup interpolates only once and shadows
// keep their edges, unlike a level-by-level sweep that re-interpolates and blurs. The rays of
// one level all sample the density level at the same fractional offset (the sheared lattice has
// the density's spacing): the weights are found once per level, then each ray is 2 x 2 filters.
struct SunDepth {
    Lattice sheared;               // x, y of its nodes are the ground point (u, v) of each sun ray
    float shearX = 0, shearY = 0;  // sunDir.xy / sunDir.z

    float at(Vec3 p) const { return sheared.sample({p.x - p.z * shearX, p.y - p.z * shearY, p.z}); }
    float atGround(float x, float y) const { return sheared.sampleLevel(x, y, 0); }
};
SunDepth buildSunDepth(const Lattice& density, Vec3 sunDir, float extinction);

// The integral of density straight up from each node to the top (the trapezoid rule on density's
// levels, summed from the top down), times scale, on a lattice stride times coarser than density
// horizontally: its nodes on every stride-th of density's, covering all of it (a last coarse row
// and column beyond density's last node hold 0), the same levels. The globe's sunlight (stride 1,
// scale 1) and the columns' lit face (render.cpp, SunFrame::face) read it.
Lattice columnAbove(const Lattice& density, float scale, int stride = 1);

// Maxima of blocks of 4 x 4 x 4 cells (nodes shared with neighbours included).
struct MacroGrid {
    int bx = 0, by = 0, bz = 0;
    static constexpr int kBlock = 4;
    std::vector<float> maxValue;
    float at(int i, int j, int k) const {
        return maxValue[(size_t(k) * size_t(by) + size_t(j)) * size_t(bx) + size_t(i)];
    }
};
MacroGrid buildMacroGrid(const Lattice& density);

// The largest vertical integral of density (km x density units) over the model's pixels:
// the optical depth of the densest column is extinction times this.
double maxColumnIntegral(const CloudModel& model);
// The default extinction c (per km per unit density) of the renderer and the export: the densest
// column has optical depth 8.
float defaultExtinction(const CloudModel& model);

}  // namespace nephele
