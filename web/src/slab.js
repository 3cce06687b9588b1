// The exact-slab factor of the column model (src/nephele/render/slab_factor.h, docs/light-check.md,
// "The exact-slab table"), for the shaders of both pages: the table that nephele writes into the
// scene (meta.slab) as a 3D texture (x: log2 of the slab's optical thickness, y: the view's cosine,
// z: the sun's cosine's block of azimuths), read as slabFactor reads it: linear in log2 tc, the
// view's cosine and the azimuth's angle (the texture's filtering), and in the sun's cosine (two
// reads); 1 for views from below and for optics other than the table's.
import * as THREE from "three";
import { texture3d } from "./textures.js";

// The table's shape, fixed by src/nephele/render/slab_table.inc; slabUniforms refuses another.
export const SLAB_SHAPE = { mu0: 12, mu: 6, tc: 9, phi: 5 };

export const slabGlsl = `
uniform sampler3D slabTable;
uniform bool useSlab;  // the table's optics (g, albedo)
const int SLAB_MU0 = ${SLAB_SHAPE.mu0}, SLAB_MU = ${SLAB_SHAPE.mu}, SLAB_TC = ${SLAB_SHAPE.tc}, SLAB_PHI = ${SLAB_SHAPE.phi};
uniform float slabMu0Knots[SLAB_MU0], slabMuKnots[SLAB_MU];
uniform float slabLog2TcMin;
// slabFactor (slab_factor.cpp): a slab lit at the sun's cosine mu0, seen at cosine mu toward the
// eye, cosPhi the azimuth between the eye and the sun's beam, tc its optical thickness (unscaled).
float slabFactor(float mu0, float mu, float cosPhi, float tc) {
  if (!useSlab || !(mu > 0.0)) return 1.0;
  float blend = min(1.0, mu / slabMuKnots[0]);
  float m0 = clamp(mu0, slabMu0Knots[0], 1.0);
  int i = 0;
  for (int n = 0; n < SLAB_MU0 - 2; ++n) if (slabMu0Knots[n + 1] < m0) i = n + 1;
  float fi = clamp((m0 - slabMu0Knots[i]) / (slabMu0Knots[i + 1] - slabMu0Knots[i]), 0.0, 1.0);
  float mv = clamp(mu, slabMuKnots[0], 1.0);
  int k = 0;
  for (int n = 0; n < SLAB_MU - 2; ++n) if (slabMuKnots[n + 1] < mv) k = n + 1;
  float muPos = float(k) + clamp((mv - slabMuKnots[k]) / (slabMuKnots[k + 1] - slabMuKnots[k]), 0.0, 1.0);
  float phiPos = clamp(acos(clamp(cosPhi, -1.0, 1.0)) / (3.14159265358979 / float(SLAB_PHI - 1)), 0.0, float(SLAB_PHI - 1));
  float l = clamp(log2(max(tc, 1e-30)) - slabLog2TcMin, 0.0, float(SLAB_TC - 1));
  vec3 size = vec3(float(SLAB_TC), float(SLAB_MU), float(SLAB_MU0 * SLAB_PHI));
  float a = texture(slabTable, vec3(l + 0.5, muPos + 0.5, float(i * SLAB_PHI) + phiPos + 0.5) / size).r;
  float b = texture(slabTable, vec3(l + 0.5, muPos + 0.5, float((i + 1) * SLAB_PHI) + phiPos + 0.5) / size).r;
  return 1.0 + blend * (mix(a, b, fi) - 1.0);
}
// The cosine of the azimuth between the direction toward the eye and the sun's beam on the plane
// normal to up (SunFrame::cosAzimuthFromBeam): 1 where either is along up.
float slabCosPhi(vec3 toEye, vec3 sun, vec3 up) {
  vec3 h = sun - up * dot(sun, up);
  float hl = length(h), eyeUp = dot(toEye, up), side = sqrt(max(0.0, 1.0 - eyeUp * eyeUp));
  if (hl < 1e-4 || dot(sun, up) <= 0.0 || side <= 1e-6) return 1.0;
  return clamp(-dot(toEye, h / hl) / side, -1.0, 1.0);
}
`;

// The table as the texture slabGlsl reads (nephele writes the factors in its order). Half floats
// where the GPU cannot filter float textures.
export function slabTexture(slab, floatLinear) {
  let data = Float32Array.from(slab.factors), type = THREE.FloatType;
  if (!floatLinear) {
    data = Uint16Array.from(slab.factors, (v) => THREE.DataUtils.toHalfFloat(v));
    type = THREE.HalfFloatType;
  }
  return texture3d(data, slab.tc_count, slab.mu.length, slab.mu0.length * slab.phi_count, type, THREE.LinearFilter);
}

// The scene's table, checked against the shape the shaders were built for, and its uniforms
// (useSlab is set per draw, for the draw's optics: slabApplies).
export function slabUniforms(slab, floatLinear) {
  const s = SLAB_SHAPE;
  if (!slab || slab.mu0.length !== s.mu0 || slab.mu.length !== s.mu || slab.tc_count !== s.tc || slab.phi_count !== s.phi ||
      slab.factors.length !== s.mu0 * s.mu * s.tc * s.phi)
    throw new Error("scene.js: the exact-slab table (meta.slab) is missing or not the shape this page draws; write the " +
      "folder again with the nephele that built the page");
  return {
    slabTable: { value: slabTexture(slab, floatLinear) },
    useSlab: { value: false },
    slabMu0Knots: { value: slab.mu0 },
    slabMuKnots: { value: slab.mu },
    slabLog2TcMin: { value: slab.log2_tc_min },
  };
}

// Whether the table holds these optics (slabTableApplies).
export const slabApplies = (slab, g, albedo) => Math.abs(g - slab.g) < 1e-4 && Math.abs(albedo - slab.albedo) < 1e-4;
