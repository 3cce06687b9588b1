// textures.js: the pages' 3D data textures (one channel, clamped at the edges, no mipmaps): the
// lattices of both pages and the exact-slab table.
import * as THREE from "three";

export function texture3d(data, nx, ny, nz, type, filter) {
  const t = new THREE.Data3DTexture(data, nx, ny, nz);
  t.format = THREE.RedFormat;
  t.type = type;
  t.minFilter = t.magFilter = filter;
  t.wrapS = t.wrapT = t.wrapR = THREE.ClampToEdgeWrapping;
  t.unpackAlignment = 1;
  t.generateMipmaps = false;
  t.needsUpdate = true;
  return t;
}
