// globe_shader.js: the globe renderer of src/nephele/render/globe.cpp (shadeGlobe) in GLSL ES 3.0,
// one ray a pixel: the march through the cloud shell over the density lattice in map space
// (latitude and longitude per sample, the zonal mean toward the poles), multiple scattering by
// radial columns (or the octaves) with the column above each sample read toward the sun, the sunlight through the air from the library's
// transmittance table, the sky light fading through twilight, the ground map lit through the
// clouds' shadows, the air light in front of and behind the clouds (atmosphere.cpp
// integrateAir), then the tone mapping of tonemap.cpp (exposure, ACES, sRGB).
import { toneMapGlsl, columnMomentsGlsl } from "./shader.js";
import { slabGlsl } from "./slab.js";
export { vertexShader } from "./shader.js";

export const globeFragmentShader = `
precision highp float;
precision highp int;
precision highp sampler3D;
precision highp sampler2D;

uniform sampler3D density;     // 8 bits: times maxDensity
uniform sampler3D above;       // the column above each node, in byte units times node spacing 1
uniform sampler2D zonalRho, zonalAbove;  // their zonal means (as the textures' values), rows x levels
uniform vec3 rhoOrigin, rhoVoxel, rhoSize;
uniform float maxDensity, aboveScale;  // aboveScale: km x density per unit of 'above'
uniform float widthKm, heightKm, topKm, lonWest, earthRadius;
uniform vec2 poleBlend;        // degrees of latitude: from, to
uniform float poleRing, sunShiftMax, minSunCosine;

uniform sampler2D ground;      // sRGB reflectance, equirectangular, wrapping in longitude
uniform bool hasGround;
uniform vec3 groundMean;

uniform sampler2D transmittance;  // directions x altitudes (TransmittanceTable)
uniform vec2 transSize;
uniform sampler2D skyTable;       // skyLight by the sun's elevation
uniform vec2 skyRange;            // from, step (degrees)
uniform float skyEntries;

uniform float atmTop;
uniform vec3 rayleighScattering, ozoneAbsorption;
uniform float rayleighScale, mieScattering, mieExtinction, mieScale, mieG, ozoneCentre, ozoneHalfWidth;

uniform vec3 eye, forward, right, up;
uniform float tanHalfFovY;
uniform vec2 imageSize;
uniform float pixelScale;

uniform vec3 sunDir;
uniform bool atmosphere;
uniform float extinction, albedo, g, ambient, sunIrradiance;
uniform int octaves;
uniform float octaveA, octaveC;
uniform bool useColumn;                        // multiple scattering by columns (globe.cpp), else the octaves
uniform float msScale, msAlbedo, msG, msKFree;  // ColumnScattering's constants that do not depend on the sun
uniform float exposureScale;

out vec4 fragColour;

const float PI = 3.14159265358979;
const float RAD = 57.29577951308232;

float phaseHG(float cosTheta, float gg) {
  float denom = 1.0 + gg * gg - 2.0 * gg * cosTheta;
  return (1.0 - gg * gg) / (4.0 * PI * denom * sqrt(denom));
}
float rayleighPhase(float c) { return 3.0 / (16.0 * PI) * (1.0 + c * c); }
float miePhase(float c, float gg) {
  float g2 = gg * gg, d = 1.0 + g2 - 2.0 * gg * c;
  return 3.0 / (8.0 * PI) * (1.0 - g2) * (1.0 + c * c) / ((2.0 + g2) * d * sqrt(d));
}

// Ray-sphere intersection (centre 0) through the ray's closest approach to the centre, so that
// single precision holds from tens of thousands of km away.
bool intersectSphere(vec3 o, vec3 d, float radius, out float t0, out float t1) {
  float b = dot(o, d);
  vec3 q = o - d * b;
  float l = length(q);
  float disc = (radius - l) * (radius + l);
  t0 = t1 = 0.0;
  if (disc < 0.0) return false;
  float s = sqrt(disc);
  t0 = -b - s;
  t1 = -b + s;
  return true;
}

// Trilinear value on the lattice's nodes (Lattice::sample): 0 outside.
float sampleLattice(sampler3D tex, vec3 p) {
  vec3 f = (p - rhoOrigin) / rhoVoxel;
  if (!(f.x >= 0.0 && f.y >= 0.0 && f.z >= 0.0)) return 0.0;
  if (f.x >= rhoSize.x - 1.0 || f.y >= rhoSize.y - 1.0 || f.z >= rhoSize.z - 1.0) return 0.0;
  return texture(tex, (f + 0.5) / rhoSize).r;
}
// A zonal mean at (y, z) (the lattice two nodes wide of globe.cpp's zonalMean, read at x = 0.5).
float sampleZonal(sampler2D tex, vec2 yz) {
  vec2 f = (yz - rhoOrigin.yz) / rhoVoxel.yz;
  if (!(f.x >= 0.0 && f.y >= 0.0)) return 0.0;
  if (f.x >= rhoSize.y - 1.0 || f.y >= rhoSize.z - 1.0) return 0.0;
  return texture(tex, (f + 0.5) / rhoSize.yz).r;
}
// GlobeVolume::blend: toward a pole, into the zonal mean (times scale) of the ring at poleRing degrees.
float blendPole(float v, float w, sampler2D zonal, float scale, vec3 m) {
  float ring = (90.0 - poleRing) / 180.0 * heightKm;
  return w > 0.0 ? v + w * (scale * sampleZonal(zonal, vec2(clamp(m.y, ring, heightKm - ring), m.z)) - v) : v;
}
float poleWeight(float y) {
  float lat = abs(90.0 - 180.0 * y / heightKm);
  return clamp((lat - poleBlend.x) / (poleBlend.y - poleBlend.x), 0.0, 1.0);
}
float densityAt(vec3 m) {
  float w = poleWeight(m.y);
  float v = w < 1.0 ? maxDensity * sampleLattice(density, m) : 0.0;
  return blendPole(v, w, zonalRho, maxDensity, m);
}
float aboveAt(vec3 m) {
  float w = poleWeight(m.y);
  float v = w < 1.0 ? aboveScale * sampleLattice(above, m) : 0.0;
  return blendPole(v, w, zonalAbove, aboveScale, m);
}

// mapPoint: the map-space point (km) of planet-centred p at distance r.
vec3 mapPoint(vec3 p, float r) {
  float lat = asin(clamp(p.z / r, -1.0, 1.0)) * RAD;
  float lon = atan(p.y, p.x) * RAD;
  float u = (lon - lonWest) / 360.0;
  u -= floor(u);
  return vec3(u * widthKm, (90.0 - lat) / 180.0 * heightKm, r - earthRadius);
}

// towardSun: where to read the column above a cloud sample so that it follows the slanted sun ray.
vec3 towardSun(vec3 p, float r, vec3 m, float muSun) {
  float sinTheta = sqrt(max(0.0, 1.0 - muSun * muSun));
  float shift = min(sunShiftMax, 0.5 * max(0.0, topKm - m.z) * sinTheta / max(muSun, 1e-4));
  float horizontal = sqrt(p.x * p.x + p.y * p.y);
  if (shift < 0.1 * rhoVoxel.x || horizontal < 1e-3 * r) return m;
  vec3 upv = p / r, east = vec3(-p.y / horizontal, p.x / horizontal, 0.0);
  vec3 north = cross(upv, east);
  float se = dot(sunDir, east), sn = dot(sunDir, north), sh = sqrt(se * se + sn * sn);
  if (sh < 1e-6) return m;
  float x = m.x + shift * se / sh * (r / horizontal), y = m.y - shift * sn / sh;
  if (x < 0.0) x += widthKm;
  else if (x >= widthKm) x -= widthKm;
  return vec3(x, clamp(y, 0.0, heightKm), m.z);
}

${columnMomentsGlsl}
${slabGlsl}
// ColumnScattering::moments for the sun's cosine mu0 at this point (setSun).
vec2 moments(float t, float tc, float beam, float mu0) { return columnMoments(t, tc, beam, mu0, msAlbedo, msG, msKFree); }
// The whole column under map point m (GlobeVolume::column).
float columnAt(vec3 m) { return aboveAt(vec3(m.xy, rhoOrigin.z)); }

// TransmittanceTable::at: bilinear on rows u = sqrt(h / top) and columns x = sign(mu) sqrt(|mu|).
vec3 sunlightAt(float h, float mu) {
  float u = sqrt(clamp(h / atmTop, 0.0, 1.0)) * (transSize.y - 1.0);
  mu = clamp(mu, -1.0, 1.0);
  float x = mu >= 0.0 ? sqrt(mu) : -sqrt(-mu);
  float v = (x + 1.0) * 0.5 * (transSize.x - 1.0);
  return texture(transmittance, (vec2(v, u) + 0.5) / transSize).rgb;
}

// skyLight(muSun): the library's table over the sun's elevation.
vec3 skyLight(float muSun) {
  float e = asin(clamp(muSun, -1.0, 1.0)) * RAD;
  float f = clamp((e - skyRange.x) / skyRange.y, 0.0, skyEntries - 1.0);
  return texture(skyTable, vec2((f + 0.5) / skyEntries, 0.5)).rgb;
}

vec3 airExtinction(float h) {
  float ozone = max(0.0, 1.0 - abs(h - ozoneCentre) / ozoneHalfWidth);
  float hh = max(h, 0.0);
  return rayleighScattering * exp(-hh / rayleighScale) + vec3(mieExtinction * exp(-hh / mieScale)) + ozoneAbsorption * ozone;
}

// integrateAir: single scattering of sunlight by the air along [t0, t1]; its transmittance in 'trans'.
vec3 integrateAir(vec3 o, vec3 d, float t0, float t1, int steps, out vec3 trans) {
  vec3 radiance = vec3(0.0), depth = vec3(0.0);
  trans = vec3(1.0);
  if (!(t1 > t0)) return radiance;
  float cosTheta = dot(d, sunDir);
  float pr = rayleighPhase(cosTheta), pm = miePhase(cosTheta, mieG);
  float dt = (t1 - t0) / float(steps);
  for (int i = 0; i < 12; ++i) {
    if (i >= steps) break;
    float t = t0 + (float(i) + 0.5) * dt;
    vec3 p = o + d * t;
    float r = length(p), h = r - earthRadius;
    vec3 ext = airExtinction(h);
    vec3 half_ = depth + ext * (0.5 * dt);
    vec3 sunT = sunlightAt(h, dot(p, sunDir) / r);
    float hh = max(h, 0.0);
    vec3 scatter = rayleighScattering * exp(-hh / rayleighScale) * pr + vec3(mieScattering * exp(-hh / mieScale) * pm);
    radiance += exp(-half_) * sunT * scatter * dt;
    depth += ext * dt;
  }
  trans = exp(-depth);
  return radiance;
}

vec3 shadeGlobe(vec3 o, vec3 d) {
  float R = earthRadius, Rtop = R + atmTop;
  float a0, a1;
  if (!intersectSphere(o, d, Rtop, a0, a1) || a1 <= 0.0) return vec3(0.0);
  a0 = max(a0, 0.0);
  float g0, g1;
  bool hitGround = intersectSphere(o, d, R, g0, g1) && g0 > 0.0;
  float tEnd = hitGround ? g0 : a1;

  // The clouds: the part of the ray inside the cloud shell.
  vec3 Lc = vec3(0.0);
  float Tc = 1.0, Ts = 1.0, tFirst = -1.0;  // Ts: at the delta-scaled optical depth (columns), else Tc
  float c0, c1;
  if (intersectSphere(o, d, R + topKm, c0, c1) && c1 > 0.0) {
    c0 = max(c0, 0.0);
    c1 = min(c1, tEnd);
    float cosTheta = dot(sunDir, d);
    float w[16];
    float a = 1.0, gi = g;
    int nOct = useColumn ? 1 : octaves;
    for (int i = 0; i < 16; ++i) {
      w[i] = i < nOct ? a * phaseHG(cosTheta, gi) : 0.0;
      a *= octaveA;
      gi *= octaveC;
    }
    float pSmooth = useColumn ? phaseHG(cosTheta, msG) : 0.0;
    vec3 entry = o + d * c0;
    float muView = abs(dot(d, normalize(entry)));
    float dt = clamp(0.75 * rhoVoxel.z / max(muView, 1e-3), 0.75 * rhoVoxel.z, 0.5 * rhoVoxel.x);
    for (int i = 0; i < 4096; ++i) {
      float t = c0 + float(i) * dt;
      if (!(t < c1 && Ts > 1e-3)) break;
      float h = min(dt, c1 - t);
      vec3 p = o + d * (t + 0.5 * h);
      float r = length(p);
      vec3 m = mapPoint(p, r);
      float rho = densityAt(m);
      if (rho <= 0.0) continue;
      float sigma = extinction * rho;
      float muSun = dot(p, sunDir) / r;
      vec3 sunlight = atmosphere ? sunlightAt(m.z, muSun) : (muSun > 0.0 ? vec3(1.0) : vec3(0.0));
      bool sunlit = sunlight.x + sunlight.y + sunlight.z > 0.0;
      float dT = exp(-sigma * h);
      float scattered = Tc * (1.0 - dT) * albedo * sunIrradiance;
      vec3 sky = skyLight(muSun) * (ambient / PI * scattered);
      if (useColumn) {
        // As globe.cpp: single scattering, the forward peak's light scattered once by the smooth
        // part and the column's diffuse light, seen through the delta-scaled optical depth.
        float k = msScale, dTs = exp(-k * sigma * h);
        if (sunlit) {
          float mu0 = max(muSun, minSunCosine);
          float above = extinction * aboveAt(towardSun(p, r, m, muSun));
          float tauSun = above / mu0, sunT = exp(-tauSun), beam = exp(-k * tauSun);
          float tCol = k * above, tcCol = max(tCol, k * extinction * columnAt(m));
          float muEye = -dot(d, p) / r;
          vec2 I = moments(tCol, tcCol, beam, mu0);
          float Jss = sunIrradiance * w[0] * sunT * albedo;
          float Jpeak = sunIrradiance * msAlbedo * pSmooth * (beam - sunT);
          float Jdiffuse = max(0.0, msAlbedo * (I.x + msG * muEye * I.y)) * (sunIrradiance / PI);
          // Made exact for one slab (slab.js), the slab's sun and view at this point's vertical.
          float slab = slabFactor(clamp(mu0, 1e-3, 1.0), muEye, slabCosPhi(-d, sunDir, p / r), tcCol / k);
          Lc += sunlight * (Ts * ((1.0 - dT) * Jss + (1.0 - dTs) * slab * (Jpeak + Jdiffuse)));
        }
        Lc += sky;
        Tc *= dT;
        Ts *= dTs;
      } else {
        float J = 0.0;
        if (sunlit) {
          float trans = exp(-extinction * aboveAt(towardSun(p, r, m, muSun)) / max(muSun, minSunCosine));
          for (int k = 0; k < 16; ++k) {
            if (k >= octaves) break;
            J += w[k] * trans;
            trans = sqrt(trans);
          }
        }
        Lc += sunlight * (J * scattered) + sky;
        Tc *= dT;
        Ts = Tc;
      }
      if (tFirst < 0.0 && Tc < 0.7) tFirst = t;
    }
  }

  // The ground: the map's reflectance lit by the sun through the air and the clouds above.
  vec3 Lg = vec3(0.0);
  if (hitGround) {
    vec3 p = o + d * g0;
    vec3 m = mapPoint(p, length(p));
    vec3 refl = hasGround ? texture(ground, vec2(m.x / widthKm, m.y / heightKm)).rgb : groundMean;
    float muSun = dot(p, sunDir) / length(p);
    vec3 E = vec3(0.0);
    if (muSun > 0.0) {
      // The clouds' shadow: density summed along the sun ray through the cloud shell.
      float u0, u1, column = 0.0;
      if (intersectSphere(p, sunDir, R + topKm, u0, u1) && u1 > 0.0) {
        float du = u1 / 8.0;
        for (int i = 0; i < 8; ++i) {
          vec3 q = p + sunDir * ((float(i) + 0.5) * du);
          column += densityAt(mapPoint(q, length(q))) * du;
        }
      }
      vec3 sunlight = atmosphere ? sunlightAt(0.0, muSun) : vec3(1.0);
      if (useColumn) {
        // The forward peak counts as direct light; the column's diffuse light comes down too.
        float mu0 = max(muSun, minSunCosine), k = msScale, tc = k * extinction * columnAt(m);
        vec2 I = moments(tc, tc, exp(-tc / clamp(mu0, 1e-3, 1.0)), mu0);
        E = sunlight * (sunIrradiance * (muSun * exp(-k * extinction * column) + max(0.0, I.x - 2.0 / 3.0 * I.y)));
      } else {
        E = sunlight * (sunIrradiance * muSun * exp(-extinction * column));
      }
    }
    E += skyLight(muSun) * (ambient * sunIrradiance);
    Lg = refl * E / PI;
  }
  if (!atmosphere) return Lc + Lg * Ts;

  // The air in front of the clouds, then behind them (Nishita et al. 1993, single scattering).
  float split = tFirst > 0.0 ? clamp(tFirst, a0, tEnd) : tEnd;
  vec3 frontT, backT;
  vec3 front = integrateAir(o, d, a0, split, 12, frontT);
  vec3 back = integrateAir(o, d, split, tEnd, 6, backT);
  vec3 behind = (back * sunIrradiance + backT * Lg) * Ts;
  return front * sunIrradiance + frontT * (Lc + behind);
}

${toneMapGlsl}

void main() {
  vec2 px = vec2(gl_FragCoord.x, imageSize.y / pixelScale - gl_FragCoord.y) * pixelScale;
  float u = 2.0 * px.x / imageSize.x - 1.0, v = 1.0 - 2.0 * px.y / imageSize.y;
  float aspect = imageSize.x / imageSize.y;
  vec3 dir = normalize(forward + right * (u * tanHalfFovY * aspect) + up * (v * tanHalfFovY));
  vec3 Lr = shadeGlobe(eye, dir);
  fragColour = vec4(toneMapped(Lr * exposureScale), 1.0);
}
`;
