// shader.js: the ray march of src/nephele/render/render.cpp (shade) in GLSL ES 3.0, one ray a
// pixel: extinction, single scattering with the optical depth toward the sun, the column
// scattering (delta-Eddington) or the octaves, sky light, the ground lit through the clouds'
// shadows, then the tone mapping of tonemap.cpp (exposure, ACES, sRGB).
import { slabGlsl } from "./slab.js";

// The tone mapping of render/tonemap.cpp (the ACES filmic curve on the luminance, the channels
// scaled by the same factor and, where one would pass 1, moved toward the grey of that luminance;
// then sRGB), for the shaders of both pages: toneMapped(linear radiance times the exposure) is
// the pixel's colour.
export const toneMapGlsl = `
float linearToSrgb(float v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1.0 / 2.4) - 0.055; }
vec3 toneMapped(vec3 L) {
  vec3 c = max(L, vec3(0.0));
  float y = dot(c, vec3(0.2126, 0.7152, 0.0722));
  // The curve passes 1 at 7.24; beyond, y * y could overflow.
  float fy = y < 8.0 ? clamp((y * (2.51 * y + 0.03)) / (y * (2.43 * y + 0.59) + 0.14), 0.0, 1.0) : 1.0;
  if (fy >= 1.0) return vec3(1.0);
  c *= y > 0.0 ? fy / y : 0.0;
  float m = max(c.r, max(c.g, c.b));
  float keep = m > 1.0 ? (1.0 - fy) / (m - fy) : 1.0;
  vec3 outc;
  for (int i = 0; i < 3; ++i) outc[i] = linearToSrgb(clamp(fy + keep * (c[i] - fy), 0.0, 1.0));
  return outc;
}
`;

// ColumnScattering::moments (shading.cpp) for the sun's cosine mu0 (setSun), for the shaders of
// both pages: the Eddington moments (I0, I1) at scaled depth t of a column tc thick, the direct
// beam there given; w, gg and kFree are ColumnScattering's albedo', g' and the k of the two
// albedo and g' alone (columnScattering in physics.js).
export const columnMomentsGlsl = `
vec2 columnMoments(float t, float tc, float beam, float mu0, float w, float gg, float kFree) {
  float m = clamp(mu0, 1e-3, 1.0), T = max(0.0, tc), x = clamp(t, 0.0, T);
  float eBottom = exp(-T / m);
  if (w > 0.9999) {
    float b = 0.75 * w * m;
    float A = -b * (m + 2.0 / 3.0 + (2.0 / 3.0 - m) * eBottom) / ((1.0 - gg) * T + 4.0 / 3.0);
    float B = b * (m + 2.0 / 3.0) + 2.0 / 3.0 * A;
    return vec2(-b * m * beam + (1.0 - gg) * A * x + B, b * beam + A);
  }
  float k = kFree;
  if (abs(k * m - 1.0) < 1e-4) k *= 1.0 + 2e-4;
  float P = k / (1.0 - w * gg);
  float beta = 0.75 * w * m * (1.0 + 3.0 * (1.0 - w) * gg * m * m) / (1.0 - k * k * m * m);
  float alpha = -m * (1.0 - w * gg) * beta - 0.75 * w * gg * m * m;
  float E = exp(-k * T), lo = 1.0 - 2.0 * P / 3.0, hi = 1.0 + 2.0 * P / 3.0;
  float r1 = 2.0 / 3.0 * beta - alpha, r2 = -(alpha + 2.0 / 3.0 * beta) * eBottom;
  float det = E * lo * E * lo - hi * hi;
  float D = (r1 * E * lo - r2 * hi) / det, C = (E * lo * r2 - hi * r1) / det;
  float upw = exp(-k * (T - x)), down = exp(-k * x);
  return vec2(D * upw + C * down + alpha * beam, P * (D * upw - C * down) + beta * beam);
}
`;

export const vertexShader = `
in vec3 position;
void main() { gl_Position = vec4(position.xy, 0.0, 1.0); }
`;

export const fragmentShader = `
precision highp float;
precision highp int;
precision highp sampler3D;
precision highp sampler2D;

uniform sampler3D density;   // 8 bits: times maxDensity (the lattice's density_scale)
uniform vec3 rhoOrigin, rhoVoxel, rhoSize;
uniform float maxDensity;
uniform sampler3D macroGrid; // block maxima, nearest
uniform vec3 macroSize;
uniform sampler3D sunDepth;  // optical depth toward the sun, sheared lattice
uniform vec3 sunOrigin, sunSize;
uniform vec2 shear;
uniform sampler3D columnDepth;  // one level: each column's vertical optical depth (buildColumnTotals)
uniform vec3 colOrigin, colSize;
uniform sampler2D ground;    // sRGB reflectance
uniform bool hasGround;
uniform vec2 fieldKm;
uniform vec3 groundMean;

uniform bool orthographic;
uniform vec3 eye, forward, right, up;
uniform float tanHalfFovY, halfWidth, halfHeight;
uniform vec2 imageSize;      // the camera's pixels
uniform float pixelScale;    // image pixels per drawing-buffer pixel (a coarse preview while dragging)

uniform vec3 sunDir, sunColour, skyColour;
uniform bool hasSun, useColumn;
uniform float extinction, albedo, g, ambient, stepVoxels, sunIrradiance;
uniform int octaves;
uniform float octaveA, octaveC;
uniform float msScale, msAlbedo, msG, msMu0, msKFree;
uniform float exposureScale;

out vec4 fragColour;

const float PI = 3.14159265358979;

float phaseHG(float cosTheta, float gg) {
  float denom = 1.0 + gg * gg - 2.0 * gg * cosTheta;
  return (1.0 - gg * gg) / (4.0 * PI * denom * sqrt(denom));
}

// Trilinear value on the nodes of a lattice (Lattice::sample): 0 outside.
float sampleLattice(sampler3D tex, vec3 origin, vec3 voxel, vec3 size, vec3 p) {
  vec3 f = (p - origin) / voxel;
  if (!(f.x >= 0.0 && f.y >= 0.0 && f.z >= 0.0)) return 0.0;
  if (f.x >= size.x - 1.0 || f.y >= size.y - 1.0 || f.z >= size.z - 1.0) return 0.0;
  return texture(tex, (f + 0.5) / size).r;
}
// Bilinear value on node level 0 (Lattice::sampleLevel(x, y, 0)).
float sampleGround(sampler3D tex, vec3 origin, vec3 voxel, vec3 size, vec2 p) {
  vec2 f = (p - origin.xy) / voxel.xy;
  if (!(f.x >= 0.0 && f.y >= 0.0)) return 0.0;
  if (f.x >= size.x - 1.0 || f.y >= size.y - 1.0) return 0.0;
  return texture(tex, vec3((f + 0.5) / size.xy, 0.5 / size.z)).r;
}
float rhoAt(vec3 p) { return maxDensity * sampleLattice(density, rhoOrigin, rhoVoxel, rhoSize, p); }
float tauAt(vec3 p) { return sampleLattice(sunDepth, sunOrigin, rhoVoxel, sunSize, vec3(p.xy - p.z * shear, p.z)); }
float tauGround(vec2 p) { return sampleGround(sunDepth, sunOrigin, rhoVoxel, sunSize, p); }
float columnGround(vec2 p) { return sampleGround(columnDepth, colOrigin, rhoVoxel, colSize, p); }

${columnMomentsGlsl}
${slabGlsl}
// ColumnScattering::moments: the Eddington moments (I0, I1) at scaled depth t of a column tc thick.
vec2 moments(float t, float tc) {
  return columnMoments(t, tc, exp(-clamp(t, 0.0, max(0.0, tc)) / msMu0), msMu0, msAlbedo, msG, msKFree);
}
float diffuseSource(float t, float tc, float mu) {
  vec2 I = moments(t, tc);
  return max(0.0, msAlbedo * (I.x + msG * mu * I.y));
}

vec3 groundAt(vec2 p) {
  if (!hasGround || p.x < 0.0 || p.y < 0.0 || p.x >= fieldKm.x || p.y >= fieldKm.y) return groundMean;
  return texture(ground, p / fieldKm).rgb;
}

bool clipToBox(vec3 o, vec3 d, vec3 lo, vec3 hi, out float t0, out float t1) {
  t0 = 0.0;
  t1 = 1e30;
  for (int a = 0; a < 3; ++a) {
    if (abs(d[a]) < 1e-12) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    float ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) { float s = ta; ta = tb; tb = s; }
    t0 = max(t0, ta);
    t1 = min(t1, tb);
  }
  return t0 < t1;
}

vec3 shade(vec3 origin, vec3 dir) {
  vec3 L = vec3(0.0);
  float T = 1.0, Ts = 1.0;
  float tGround = dir.z < 0.0 && origin.z >= 0.0 ? -origin.z / dir.z : 1e30;
  bool hitsGround = tGround < 1e29;
  float t0, t1;
  vec3 upper = rhoOrigin + rhoVoxel * (rhoSize - 1.0);
  if (clipToBox(origin, dir, rhoOrigin, upper, t0, t1)) {
    t1 = min(t1, tGround);
    float cosTheta = dot(sunDir, dir);
    int nOct = useColumn ? 1 : octaves;
    float pSmooth = useColumn ? phaseHG(cosTheta, msG) : 0.0, mu = -dir.z;
    float skyIn = ambient * sunIrradiance / PI;
    float cosPhi = slabCosPhi(-dir, sunDir, vec3(0.0, 0.0, 1.0));  // the exact-slab factor's azimuth
    float dt = stepVoxels / max(max(abs(dir.x) / rhoVoxel.x, abs(dir.y) / rhoVoxel.y), abs(dir.z) / rhoVoxel.z);
    vec3 cell = rhoVoxel * 4.0;
    float w0 = phaseHG(cosTheta, g);
    float t = t0;
    for (int iter = 0; iter < 100000; ++iter) {
      if (!(t < t1 && (T > 1e-4 || Ts > 1e-4))) break;
      vec3 p = origin + dir * t;
      vec3 fb = (p - rhoOrigin) / cell;
      const float kSlack = 1e-3;
      if (!(fb.x > -kSlack && fb.y > -kSlack && fb.z > -kSlack) || fb.x > macroSize.x + kSlack ||
          fb.y > macroSize.y + kSlack || fb.z > macroSize.z + kSlack) break;
      vec3 b = clamp(floor(max(fb, 0.0)), vec3(0.0), macroSize - 1.0);
      if (texelFetch(macroGrid, ivec3(b), 0).r <= 0.0) {
        float exitT = 1e30;
        vec3 lo = rhoOrigin + cell * b;
        for (int ax = 0; ax < 3; ++ax) {
          float d = dir[ax];
          if (d > 1e-12) exitT = min(exitT, (lo[ax] + cell[ax] - p[ax]) / d);
          else if (d < -1e-12) exitT = min(exitT, (lo[ax] - p[ax]) / d);
        }
        t += max(exitT, 0.0) + 1e-3 * dt;
        continue;
      }
      float h = min(dt, t1 - t);
      vec3 mid = origin + dir * (t + 0.5 * h);
      t += h;
      float rho = rhoAt(mid);
      if (rho <= 0.0) continue;
      float sigma = extinction * rho;
      float dT = exp(-sigma * h);
      float scattered = T * (1.0 - dT) * albedo;
      if (useColumn) {
        float tauSun = tauAt(mid), sunT = exp(-tauSun);
        float k = msScale;
        float dTs = exp(-k * sigma * h);
        float Jss = sunIrradiance * w0 * sunT * albedo;
        float Jpeak = sunIrradiance * msAlbedo * pSmooth * (exp(-k * tauSun) - sunT);
        // As render.cpp: the point at the depth mu0 k tauSun of its vertical column's slab.
        float tCol = msMu0 * k * tauSun, tcCol = max(tCol, k * columnGround(mid.xy));
        float Jdiffuse = diffuseSource(tCol, tcCol, mu) * (sunIrradiance / PI);
        float slab = slabFactor(msMu0, mu, cosPhi, tcCol / k);  // made exact for one slab (slab.js)
        L += sunColour * (Ts * ((1.0 - dT) * Jss + (1.0 - dTs) * slab * (Jpeak + Jdiffuse))) + skyColour * (skyIn * scattered);
        T *= dT;
        Ts *= dTs;
        continue;
      }
      float J = 0.0;
      if (hasSun) {
        float trans = exp(-tauAt(mid)), a = 1.0, gi = g;
        for (int i = 0; i < 16; ++i) {
          if (i >= nOct) break;
          J += a * phaseHG(cosTheta, gi) * trans;
          trans = sqrt(trans);
          a *= octaveA;
          gi *= octaveC;
        }
        J *= sunIrradiance;
      }
      L += sunColour * (J * scattered) + skyColour * (skyIn * scattered);
      T *= dT;
      Ts = T;
    }
  }
  if (hitsGround) {
    vec3 p = origin + dir * tGround;
    vec3 refl = groundAt(p.xy);
    float direct = 0.0, seen = T;
    if (hasSun && sunDir.z > 0.0) {
      float tg = tauGround(p.xy);
      if (useColumn) {
        float k = msScale, tc = k * columnGround(p.xy);
        vec2 I = moments(tc, tc);
        direct = sunIrradiance * (sunDir.z * exp(-k * tg) + max(0.0, I.x - 2.0 / 3.0 * I.y));
        seen = Ts;
      } else {
        direct = sunIrradiance * sunDir.z * exp(-tg);
      }
    }
    vec3 E = sunColour * direct + skyColour * (ambient * sunIrradiance);
    L += refl * E * (seen / PI);
  } else {
    float upv = max(0.0, dir.z);
    L += skyColour * (T * ambient * (1.5 - upv));
  }
  return L;
}

${toneMapGlsl}

void main() {
  vec2 px = vec2(gl_FragCoord.x, imageSize.y / pixelScale - gl_FragCoord.y) * pixelScale;
  float u = 2.0 * px.x / imageSize.x - 1.0, v = 1.0 - 2.0 * px.y / imageSize.y;
  vec3 origin, dir;
  if (orthographic) {
    origin = eye + right * (u * halfWidth) + up * (v * halfHeight);
    dir = forward;
  } else {
    float aspect = imageSize.x / imageSize.y;
    origin = eye;
    dir = normalize(forward + right * (u * tanHalfFovY * aspect) + up * (v * tanHalfFovY));
  }
  vec3 Lr = shade(origin, dir);
  fragColour = vec4(toneMapped(Lr * exposureScale), 1.0);
}
`;
