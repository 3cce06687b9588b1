// camera.js: the cameras of src/nephele/render/camera.cpp, line for line, so the page and
// `nephele render` see the same rays. World frame: km, x east, y south, z up (left-handed).
const DEG = Math.PI / 180;

export const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
export const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
export const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
export const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
export const length = (a) => Math.sqrt(dot(a, a));
export const normalize = (a) => mul(a, 1 / length(a));

// Compass direction (azimuth clockwise from north, north = -y) as a horizontal unit vector.
export function horizontal(azimuthDeg) {
  const a = azimuthDeg * DEG;
  return [Math.sin(a), -Math.cos(a), 0];
}

// Unit vector toward the sun (camera.cpp sunDirection).
export function sunDirection(azimuthDeg, elevationDeg) {
  const el = elevationDeg * DEG;
  return add(mul(horizontal(azimuthDeg), Math.cos(el)), [0, 0, Math.sin(el)]);
}

export function makeSatelliteCamera(widthKm, heightKm, width, height, topKm) {
  return {
    projection: "orthographic", width, height,
    eye: [widthKm / 2, heightKm / 2, topKm + 1], forward: [0, 0, -1], right: [1, 0, 0], up: [0, -1, 0],
    tanHalfFovY: 0.36, halfWidth: widthKm / 2, halfHeight: heightKm / 2,
  };
}

export function makeLookAtCamera(eye, target, fovYDeg, width, height) {
  const forward = normalize(sub(target, eye));
  let worldUp = [0, 0, 1];
  if (Math.abs(dot(forward, worldUp)) > 0.999) worldUp = [0, -1, 0];  // straight down: north up
  const right = normalize(cross(worldUp, forward));
  const up = cross(forward, right);
  return {
    projection: "perspective", width, height, eye: [...eye], forward, right, up,
    tanHalfFovY: Math.tan(0.5 * fovYDeg * DEG), halfWidth: 1, halfHeight: 1,
  };
}

// The nearest look-at camera from elevationDeg / azimuthDeg that keeps the field's box in frame.
export function makeObliqueCamera(widthKm, heightKm, topKm, elevationDeg, azimuthDeg, fovYDeg, width, height) {
  const W = widthKm, H = heightKm;
  const target = [W / 2, H / 2, topKm / 2];
  const el = elevationDeg * DEG;
  const toEye = add(mul(horizontal(azimuthDeg), Math.cos(el)), [0, 0, Math.sin(el)]);
  const corners = [];
  for (let i = 0; i < 8; ++i) corners.push([i & 1 ? W : 0, i & 2 ? H : 0, i & 4 ? topKm : 0]);
  const fits = (d) => {
    const c = makeLookAtCamera(add(target, mul(toEye, d)), target, fovYDeg, width, height);
    const aspect = width / height;
    for (const p of corners) {
      const q = sub(p, c.eye);
      const z = dot(q, c.forward);
      if (z <= 0) return false;
      const x = dot(q, c.right) / (z * c.tanHalfFovY * aspect), y = dot(q, c.up) / (z * c.tanHalfFovY);
      if (Math.abs(x) > 0.95 || Math.abs(y) > 0.95) return false;
    }
    return true;
  };
  let lo = 0, hi = Math.max(W, H) + topKm;
  while (!fits(hi)) hi *= 2;
  for (let it = 0; it < 40; ++it) {
    const mid = 0.5 * (lo + hi);
    if (fits(mid)) hi = mid; else lo = mid;
  }
  const c = makeLookAtCamera(add(target, mul(toEye, hi)), target, fovYDeg, width, height);
  c.target = target;
  return c;
}
