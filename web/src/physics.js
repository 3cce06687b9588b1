// physics.js: the per-sun quantities of src/nephele/render (the optical depth toward the sun on a
// lattice sheared along it, core/volume.cpp buildSunDepth; the column scattering's constants,
// shading.cpp ColumnScattering; the macro grid of block maxima), computed here when the sun moves.

// Optical depth extinction * integral of density toward the sun from each node of a lattice
// sheared along the sun (buildSunDepth): node (i, j, k) lies on the sun ray through ground point
// (u0 + i h, v0 + j h) at height k hz; each ray summed from the top down by the trapezoid rule.
// density: the lattice's values times toDensity (its bytes).
export function buildSunDepth(L, density, toDensity, sun, extinction) {
  if (sun[0] === 0 && sun[1] === 0) return buildColumnDepth(L, density, toDensity * extinction, sun);
  const shearX = sun[0] / sun[2], shearY = sun[1] / sun[2];
  const top = L.voxel[2] * (L.nz - 1);
  const shiftX = -top * shearX, shiftY = -top * shearY;
  const S = {
    voxel: [...L.voxel], nz: L.nz,
    origin: [L.origin[0] + Math.min(0, shiftX), L.origin[1] + Math.min(0, shiftY), 0],
    nx: L.nx + Math.ceil(Math.abs(shiftX) / L.voxel[0]) + 1,
    ny: L.ny + Math.ceil(Math.abs(shiftY) / L.voxel[1]) + 1,
  };
  const values = new Float32Array(S.nx * S.ny * S.nz);
  const hz = L.voxel[2], step = hz / sun[2], scale = 0.5 * extinction * toDensity * step;
  const plane = S.nx * S.ny, lplane = L.nx * L.ny;
  // Every ray of a level samples the density at the same fraction of a cell (the sheared
  // lattice has the density's spacing), so a level is one 2 x 2 filter with that level's
  // weights, run over the plane, and each ray's sum is carried from level to level
  // (a bilinear lookup at every node took most of the page's load).
  const tau = new Float64Array(plane), above = new Float64Array(plane);
  for (let k = S.nz - 1; k >= 0; --k) {
    const z = k * hz;
    const cx = (S.origin[0] - L.origin[0] + z * shearX) / L.voxel[0];
    const cy = (S.origin[1] - L.origin[1] + z * shearY) / L.voxel[1];
    const ci = Math.floor(cx), cj = Math.floor(cy), tx = cx - ci, ty = cy - cj;
    const lbase = k * lplane, out = k * plane, first = k === S.nz - 1;
    for (let j = 0; j < S.ny; ++j) {
      const lj = j + cj, row = j * S.nx;
      const inRows = lj >= 0 && lj < L.ny - 1;
      for (let i = 0; i < S.nx; ++i) {
        const li = i + ci;
        let rho = 0;
        if (inRows && li >= 0 && li < L.nx - 1) {
          const b = lbase + lj * L.nx + li;
          const c0 = density[b] + tx * (density[b + 1] - density[b]);
          const c1 = density[b + L.nx] + tx * (density[b + L.nx + 1] - density[b + L.nx]);
          rho = c0 + ty * (c1 - c0);
        }
        const n = row + i;
        if (!first) tau[n] += scale * (rho + above[n]);
        above[n] = rho;
        values[out + n] = tau[n];
      }
    }
  }
  return { lattice: S, values, shearX, shearY };
}

// buildSunDepth for a sun overhead (the column scattering's vertical optical depth): each ray runs
// through nodes, read directly (0 on the last row and column, as Lattice::sampleLevel gives).
function buildColumnDepth(L, density, extinction, sun) {
  const S = { voxel: [...L.voxel], nz: L.nz, origin: [...L.origin], nx: L.nx + 1, ny: L.ny + 1 };
  const values = new Float32Array(S.nx * S.ny * S.nz);
  const scale = 0.5 * extinction * (L.voxel[2] / sun[2]);
  const plane = S.nx * S.ny, lplane = L.nx * L.ny;
  for (let j = 0; j < L.ny - 1; ++j)
    for (let i = 0; i < L.nx - 1; ++i) {
      let tau = 0, above = 0;
      for (let k = S.nz - 1; k >= 0; --k) {
        const rho = density[k * lplane + j * L.nx + i];
        if (k < S.nz - 1) tau += scale * (rho + above);
        above = rho;
        values[k * plane + j * S.nx + i] = tau;
      }
    }
  return { lattice: S, values, shearX: 0, shearY: 0 };
}

// Each column's vertical optical depth from the ground to the top, on one level (the column
// scattering's slab thickness; render.cpp's columnOpticalDepth): nodes i < nx - 1, j < ny - 1,
// 0 beyond, as buildColumnDepth's ground level.
export function buildColumnTotals(L, density, toDensity, extinction) {
  const S = { voxel: [...L.voxel], nz: 1, origin: [...L.origin], nx: L.nx + 1, ny: L.ny + 1 };
  const values = new Float32Array(S.nx * S.ny);
  const scale = 0.5 * extinction * toDensity * L.voxel[2], lplane = L.nx * L.ny;
  for (let j = 0; j < L.ny - 1; ++j)
    for (let i = 0; i < L.nx - 1; ++i) {
      let sum = 0;
      for (let k = L.nz - 1; k > 0; --k) sum += density[k * lplane + j * L.nx + i] + density[(k - 1) * lplane + j * L.nx + i];
      values[j * S.nx + i] = scale * sum;
    }
  return { lattice: S, values, shearX: 0, shearY: 0 };
}

// Maxima of blocks of 4 x 4 x 4 cells, nodes shared with neighbours included (buildMacroGrid).
export function buildMacroGrid(L, bytes, B) {
  const bx = Math.ceil((L.nx - 1) / B), by = Math.ceil((L.ny - 1) / B), bz = Math.ceil((L.nz - 1) / B);
  const out = new Uint8Array(bx * by * bz);
  for (let bk = 0; bk < bz; ++bk)
    for (let bj = 0; bj < by; ++bj)
      for (let bi = 0; bi < bx; ++bi) {
        let m = 0;
        const k1 = Math.min(L.nz - 1, bk * B + B), j1 = Math.min(L.ny - 1, bj * B + B);
        const i1 = Math.min(L.nx - 1, bi * B + B);
        for (let k = bk * B; k <= k1 && m === 0; ++k)
          for (let j = bj * B; j <= j1; ++j) {
            const row = (k * L.ny + j) * L.nx;
            for (let i = bi * B; i <= i1; ++i) if (bytes[row + i] > m) m = bytes[row + i];
          }
        out[(bk * by + bj) * bx + bi] = m;
      }
  return { bx, by, bz, values: out };
}

// The constants of ColumnScattering (shading.cpp) for asymmetry g, albedo and the sun's mu0 that
// the shaders' columnMoments takes: the delta-scaling, albedo', g', mu0 (clamped as setSun does)
// and the k of albedo' and g' alone (kFree_).
export function columnScattering(hgG, singleAlbedo, sunMu0) {
  const f32 = Math.fround;
  const f = f32(hgG * hgG);
  const scale = f32(1 - singleAlbedo * f);
  const albedo = scale > 0 ? f32((f32(1 - f) * singleAlbedo) / scale) : 0;
  const g = f32(hgG / (1 + hgG));
  const mu0 = Math.min(1, Math.max(1e-3, sunMu0));
  const kFree = Math.sqrt(3 * (1 - albedo) * (1 - albedo * g));
  return { scale, albedo, g, mu0, kFree };
}

// A colour by the sun's elevation from one of the tables the library wrote.
function fromTable(t, elevationDeg) {
  const n = t.rgb.length / 3;
  const x = Math.min(n - 1, Math.max(0, (elevationDeg - t.from_deg) / t.step_deg));
  const i = Math.min(n - 2, Math.floor(x)), f = x - i;
  return [0, 1, 2].map((c) => t.rgb[3 * i + c] * (1 - f) + t.rgb[3 * (i + 1) + c] * f);
}

// The sunlight's colour at the sun's elevation (shading.cpp sunlightColour); white without the
// atmosphere.
export function sunlightColour(meta, elevationDeg, throughAir) {
  return throughAir ? fromTable(meta.sunlight, elevationDeg) : [1, 1, 1];
}

// The sky light's colour and share at the sun's elevation (shading.cpp skylightColour); the
// constant sky colour without the atmosphere.
export function skylightColour(meta, elevationDeg, throughAir) {
  return throughAir ? fromTable(meta.skylight, elevationDeg) : meta.constants.sky_colour;
}
