// globe.js: the globe of `nephele view` for a whole-Earth model (docs/viewer.md, "The globe"): the
// camera of `nephele render --view globe` (camera.cpp makeGlobeCamera), its flags by name in the URL
// fragment and back, the textures of the library's scene (the density lattice in map space, the
// transmittance table, the sky light), the column above each node and the zonal means that
// globe.cpp builds from the density, and the controls: drag turns the globe, the wheel zooms, sliders
// move the sun. main.js draws it through the same interface as the flat viewer.
import * as THREE from "three";
import { vertexShader, globeFragmentShader } from "./globe_shader.js";
import { PARSERS, number, flagEntries, shadingFlags, drawnMultipleScattering } from "./flags.js";
import * as cam from "./camera.js";
import { drawFrame } from "./frame.js";
import { columnScattering } from "./physics.js";
import { slabUniforms, slabApplies } from "./slab.js";
import { texture3d } from "./textures.js";

const $ = (id) => document.getElementById(id);
const DEG = Math.PI / 180;

// geo.cpp ecefFromLatLon: x toward 0 E, y toward 90 E, z north.
export function ecefFromLatLon(latDeg, lonDeg, r) {
  const lat = latDeg * DEG, lon = lonDeg * DEG;
  return [r * Math.cos(lat) * Math.cos(lon), r * Math.cos(lat) * Math.sin(lon), r * Math.sin(lat)];
}

// camera.cpp makeGlobeCamera: above the eye point at altitudeKm, looking at the Earth's centre,
// north up; fovDeg 0 frames the whole disk and the limb's glow.
export function makeGlobeCamera(earthRadius, eyeLatLon, altitudeKm, fovDeg, width, height) {
  const eye = ecefFromLatLon(eyeLatLon[0], eyeLatLon[1], earthRadius + altitudeKm);
  const forward = cam.normalize(cam.mul(eye, -1));
  let north = [0, 0, 1];
  if (Math.abs(cam.dot(forward, north)) > 0.999) north = [-1, 0, 0];  // over a pole: 180 E up
  const right = cam.normalize(cam.cross(forward, north));
  const up = cam.cross(right, forward);
  let fov = fovDeg;
  if (!(fov > 0)) {
    const edge = Math.asin(Math.min(1, (earthRadius + 80) / (earthRadius + altitudeKm)));
    fov = (2 * edge * 1.06 * 180) / Math.PI;
    if (width < height) fov = (2 * Math.atan((Math.tan(0.5 * fov * DEG) * height) / width) * 180) / Math.PI;
    fov = Math.min(fov, 150);
  }
  return { width, height, eye, forward, right, up, fovDeg: fov, tanHalfFovY: Math.tan(0.5 * fov * DEG) };
}

function latLon(name) {
  return (text) => {
    const v = text.split(",").map((s) => (s.trim() === "" ? NaN : Number(s)));
    if (v.length !== 2 || !v.every(Number.isFinite) || Math.abs(v[0]) > 90 || Math.abs(v[1]) > 720)
      throw new Error(`${name} must be LAT,LON in degrees (-90 <= LAT <= 90), got '${text}'`);
    return v;
  };
}

// The flags of `nephele render --view globe` the globe takes, parsed as render_options.cpp does.
const GLOBE_PARSERS = {
  view: (t) => {
    if (t !== "globe")
      throw new Error(`--view ${t}: this is a whole-Earth model, which the viewer shows on the globe (--view globe)`);
    return t;
  },
  "eye-latlon": latLon("--eye-latlon"),
  altitude: number("--altitude", 1, 1e6),
  "sun-latlon": latLon("--sun-latlon"),
  fov: PARSERS.fov,
  size: PARSERS.size,
  extinction: PARSERS.extinction,
  phase: PARSERS.phase,
  albedo: PARSERS.albedo,
  octaves: PARSERS.octaves,
  "multiple-scattering": PARSERS["multiple-scattering"],
  ambient: PARSERS.ambient,
  exposure: PARSERS.exposure,
  "vertical-exaggeration": PARSERS["vertical-exaggeration"],
  "no-atmosphere": PARSERS["no-atmosphere"],
};
const GLOBE_KEYS = {
  view: "view", "eye-latlon": "eyeLatLon", altitude: "altitude", "sun-latlon": "sunLatLon", fov: "fov", size: "size",
  extinction: "extinction", phase: "g", albedo: "albedo", octaves: "octaves", "multiple-scattering": "multipleScattering",
  ambient: "ambient", exposure: "exposure",
  "vertical-exaggeration": "verticalExaggeration", "no-atmosphere": "noAtmosphere",
};

// The options of `nephele render MODEL --view globe` with no other flag (meta.defaults).
export function defaultGlobeOptions(meta) {
  const d = meta.defaults;
  return {
    view: "globe", eyeLatLon: [...d.eye_latlon], altitude: d.altitude, sunLatLon: [...d.sun_latlon], fov: d.fov,
    size: null, extinction: null, g: d.g, albedo: d.albedo, octaves: d.octaves,
    multipleScattering: drawnMultipleScattering(d.multiple_scattering), ambient: d.ambient,
    exposure: d.exposure, verticalExaggeration: d.vertical_exaggeration, noAtmosphere: false,
  };
}

// Options from flags (an object or a fragment), over the defaults; Error naming a bad flag.
export function parseGlobeFlags(meta, flags) {
  const o = defaultGlobeOptions(meta);
  for (const [rawKey, value] of flagEntries(flags)) {
    const key = rawKey.replace(/^--/, "");
    if (!(key in GLOBE_PARSERS))
      throw new Error(`unknown flag --${key} for the globe (the viewer takes: ${Object.keys(GLOBE_PARSERS).join(", ")})`);
    o[GLOBE_KEYS[key]] = GLOBE_PARSERS[key](value);
  }
  return o;
}

const fmt = (v) => String(Math.round(v * 1000) / 1000);

// The options as `nephele render --view globe` flags (the camera, the size and the sun always;
// the rest where it differs from the default), and as a URL fragment.
export function toGlobeFlags(meta, o, size) {
  const d = defaultGlobeOptions(meta);
  const f = [["view", "globe"], ["eye-latlon", o.eyeLatLon.map(fmt).join(",")], ["altitude", fmt(o.altitude)]];
  if (o.fov > 0) f.push(["fov", fmt(o.fov)]);
  f.push(["size", `${size[0]}x${size[1]}`], ["sun-latlon", o.sunLatLon.map(fmt).join(",")]);
  f.push(...shadingFlags(o, d));
  // Against nephele's default, which the page may not draw (drawnMultipleScattering).
  if (o.multipleScattering !== meta.defaults.multiple_scattering) f.push(["multiple-scattering", o.multipleScattering]);
  if (o.ambient !== d.ambient) f.push(["ambient", String(o.ambient)]);
  if (o.noAtmosphere) f.push(["no-atmosphere", ""]);
  const command = f.map(([k, v]) => (v === "" ? `--${k}` : `--${k} ${v}`)).join(" ");
  const fragment = f.map(([k, v]) => (v === "" ? k : `${k}=${v}`)).join("&");
  return { command, fragment };
}

// What globe.cpp builds from the density (buildGlobeVolume): the column above each node (the
// trapezoid rule from the top, node spacing 1, in the density's byte units) and the zonal means
// of both over the nodes with x in [0, widthKm), rows x levels, in the units their textures read
// (the density's bytes / 255).
export function buildColumns(L, bytes, widthKm) {
  const { nx, ny, nz } = L;
  const plane = nx * ny;
  const above = new Float32Array(nx * ny * nz);
  for (let j = 0; j < ny; ++j)
    for (let i = 0; i < nx; ++i) {
      let sum = 0;
      const c = j * nx + i;
      for (let k = nz - 1; k >= 0; --k) {
        if (k < nz - 1) sum += 0.5 * (bytes[k * plane + c] + bytes[(k + 1) * plane + c]);
        above[k * plane + c] = sum;
      }
    }
  let i0 = 0, i1 = nx;  // the nodes inside the map
  while (i0 < nx && L.origin[0] + i0 * L.voxel[0] < 0) ++i0;
  while (i1 > i0 && L.origin[0] + (i1 - 1) * L.voxel[0] >= widthKm) --i1;
  const zonalRho = new Float32Array(ny * nz), zonalAbove = new Float32Array(ny * nz);
  const n = Math.max(1, i1 - i0);
  for (let k = 0; k < nz; ++k)
    for (let j = 0; j < ny; ++j) {
      let sr = 0, sa = 0;
      const row = k * plane + j * nx;
      for (let i = i0; i < i1; ++i) {
        sr += bytes[row + i];
        sa += above[row + i];
      }
      zonalRho[k * ny + j] = sr / n / 255;  // as the 8-bit texture reads its bytes
      zonalAbove[k * ny + j] = sa / n;
    }
  return { above, zonalRho, zonalAbove };
}

export class GlobeViewer {
  // The transmittance table is a stream of its own: inflated here (main.js's inflate).
  static async create(renderer, scene, density, groundBytes, inflate) {
    const meta = scene.meta, T = meta.transmittance;
    if (!scene.transmittance) throw new Error("scene.js: a globe scene without its transmittance table");
    const bytes = await inflate(scene.transmittance);
    if (bytes.length !== T.altitudes * T.directions * 3 * 2)
      throw new Error("scene.js: the transmittance table has the wrong size");
    return new GlobeViewer(renderer, meta, density, groundBytes, new Uint16Array(bytes.buffer, bytes.byteOffset, bytes.length / 2));
  }

  constructor(renderer, meta, density, groundBytes, table) {
    this.meta = meta;
    const L = meta.lattice, G = meta.globe, A = meta.atmosphere, T = meta.transmittance;
    this.canvas = $("view");
    this.renderer = renderer;
    this.renderer.setPixelRatio(1);
    this.gl = this.renderer.getContext();
    this.floatLinear = this.renderer.extensions.has("OES_texture_float_linear");
    const floats = (values) => {
      if (this.floatLinear) return { data: values, type: THREE.FloatType };
      const half = new Uint16Array(values.length);
      for (let i = 0; i < values.length; ++i) half[i] = THREE.DataUtils.toHalfFloat(values[i]);
      return { data: half, type: THREE.HalfFloatType };
    };
    const texture2d = (values, width, height, format) => {
      const f = floats(values);
      const t = new THREE.DataTexture(f.data, width, height, format, f.type);
      t.minFilter = t.magFilter = THREE.LinearFilter;
      t.wrapS = t.wrapT = THREE.ClampToEdgeWrapping;
      t.generateMipmaps = false;
      t.flipY = false;
      t.unpackAlignment = 1;
      t.needsUpdate = true;
      return t;
    };
    const columns = buildColumns(L, density, G.width_km);
    const above = floats(columns.above);

    // The transmittance table, RGBA, directions across and altitudes down.
    const table4 = new Float32Array(T.altitudes * T.directions * 4);
    for (let i = 0; i < T.altitudes * T.directions; ++i) {
      for (let c = 0; c < 3; ++c) table4[4 * i + c] = table[3 * i + c] / T.scale;
      table4[4 * i + 3] = 1;
    }
    const sky = (rgb) => {
      const n = rgb.length / 3, out = new Float32Array(n * 4);
      for (let i = 0; i < n; ++i) {
        for (let c = 0; c < 3; ++c) out[4 * i + c] = rgb[3 * i + c];
        out[4 * i + 3] = 1;
      }
      return texture2d(out, n, 1, THREE.RGBAFormat);
    };
    this.skyAir = sky(meta.skylight.rgb);
    this.skyNoAir = sky(meta.skylight.rgb_no_air);

    const u = {};
    const uniform = (name, value) => (u[name] = { value });
    uniform("density", texture3d(density, L.nx, L.ny, L.nz, THREE.UnsignedByteType, THREE.LinearFilter));
    uniform("above", texture3d(above.data, L.nx, L.ny, L.nz, above.type, THREE.LinearFilter));
    uniform("zonalRho", texture2d(columns.zonalRho, L.ny, L.nz, THREE.RedFormat));
    uniform("zonalAbove", texture2d(columns.zonalAbove, L.ny, L.nz, THREE.RedFormat));
    uniform("rhoOrigin", new THREE.Vector3(...L.origin));
    uniform("rhoVoxel", new THREE.Vector3(...L.voxel));
    uniform("rhoSize", new THREE.Vector3(L.nx, L.ny, L.nz));
    uniform("maxDensity", L.max_density);
    uniform("aboveScale", 0);
    uniform("widthKm", G.width_km);
    uniform("heightKm", G.height_km);
    uniform("topKm", 0);
    uniform("lonWest", G.lon_west);
    uniform("earthRadius", G.earth_radius_km);
    uniform("poleBlend", new THREE.Vector2(...G.pole_blend_deg));
    uniform("poleRing", G.pole_ring_deg);
    uniform("sunShiftMax", G.sun_shift_max_km);
    uniform("minSunCosine", G.min_sun_cosine);
    const M = meta.ground;
    let groundTexture = null;
    if (M.width > 0) {
      groundTexture = new THREE.DataTexture(groundBytes, M.width, M.height, THREE.RGBAFormat, THREE.UnsignedByteType);
      groundTexture.colorSpace = THREE.SRGBColorSpace;
      groundTexture.minFilter = groundTexture.magFilter = THREE.LinearFilter;
      groundTexture.wrapS = THREE.RepeatWrapping;  // the map wraps in longitude
      groundTexture.wrapT = THREE.ClampToEdgeWrapping;
      groundTexture.generateMipmaps = false;
      groundTexture.flipY = false;
      groundTexture.needsUpdate = true;
    }
    uniform("ground", groundTexture);
    uniform("hasGround", M.width > 0);
    uniform("groundMean", new THREE.Vector3(...M.mean));
    uniform("transmittance", texture2d(table4, T.directions, T.altitudes, THREE.RGBAFormat));
    uniform("transSize", new THREE.Vector2(T.directions, T.altitudes));
    uniform("skyTable", this.skyAir);
    uniform("skyRange", new THREE.Vector2(meta.skylight.from_deg, meta.skylight.step_deg));
    uniform("skyEntries", meta.skylight.rgb.length / 3);
    uniform("atmTop", A.top_km);
    uniform("rayleighScattering", new THREE.Vector3(...A.rayleigh_scattering));
    uniform("ozoneAbsorption", new THREE.Vector3(...A.ozone_absorption));
    uniform("rayleighScale", A.rayleigh_scale_km);
    uniform("mieScattering", A.mie_scattering);
    uniform("mieExtinction", A.mie_extinction);
    uniform("mieScale", A.mie_scale_km);
    uniform("mieG", A.mie_g);
    uniform("ozoneCentre", A.ozone_centre_km);
    uniform("ozoneHalfWidth", A.ozone_half_width_km);
    for (const n of ["eye", "forward", "right", "up", "sunDir"]) uniform(n, new THREE.Vector3());
    for (const n of ["tanHalfFovY", "extinction", "albedo", "g", "ambient", "exposureScale"]) uniform(n, 0);
    uniform("sunIrradiance", meta.constants.sun_irradiance);
    uniform("octaveA", meta.constants.octave_a);
    uniform("octaveC", meta.constants.octave_c);
    uniform("octaves", 1);
    uniform("useColumn", false);
    for (const n of ["msScale", "msAlbedo", "msG", "msKFree"]) uniform(n, 0);
    Object.assign(u, slabUniforms(meta.slab, this.floatLinear));
    uniform("atmosphere", true);
    uniform("imageSize", new THREE.Vector2());
    uniform("pixelScale", 1);
    this.uniforms = u;
    const material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3, vertexShader, fragmentShader: globeFragmentShader, uniforms: u,
      depthTest: false, depthWrite: false,
    });
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute([-1, -1, 0, 3, -1, 0, -1, 3, 0], 3));
    const mesh = new THREE.Mesh(geometry, material);
    mesh.frustumCulled = false;
    this.scene = new THREE.Scene();
    this.scene.add(mesh);
    this.camera3 = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
    this.lastFrameMs = 0;
    this.frames = 0;
    this.buildPanel();
  }

  // One model, no animation: nothing to load between frames (the flat Viewer's interface).
  async loadFrame() {}

  setOptions(o) {
    this.options = o;
    const d = this.meta.defaults;
    this.size = o.size || [d.width, d.height];
    this.camera = makeGlobeCamera(this.meta.globe.earth_radius_km, o.eyeLatLon, o.altitude, o.fov, ...this.size);
    this.updateControls();
  }

  prepare() {
    const o = this.options, L = this.meta.lattice, u = this.uniforms, k = this.camera;
    const ve = o.verticalExaggeration;
    u.rhoVoxel.value.set(L.voxel[0], L.voxel[1], L.voxel[2] * ve);
    u.aboveScale.value = (L.max_density / 255) * L.voxel[2] * ve;
    u.topKm.value = L.origin[2] + L.voxel[2] * ve * (L.nz - 1);
    u.extinction.value = o.extinction !== null ? o.extinction : this.meta.model.extinction / ve;
    u.sunDir.value.set(...ecefFromLatLon(o.sunLatLon[0], o.sunLatLon[1], 1));
    u.atmosphere.value = !o.noAtmosphere;
    u.skyTable.value = o.noAtmosphere ? this.skyNoAir : this.skyAir;
    u.albedo.value = o.albedo;
    u.g.value = o.g;
    u.octaves.value = o.octaves;
    // Multiple scattering by columns (globe.cpp): the constants that do not depend on the sun,
    // whose cosine the shader takes at each point.
    u.useColumn.value = o.octaves > 1 && o.multipleScattering === "column";
    const ms = columnScattering(o.g, o.albedo, 1);
    u.msScale.value = ms.scale; u.msAlbedo.value = ms.albedo; u.msG.value = ms.g; u.msKFree.value = ms.kFree;
    u.useSlab.value = slabApplies(this.meta.slab, o.g, o.albedo);
    u.ambient.value = o.ambient;
    u.exposureScale.value = Math.pow(2, o.exposure);
    u.eye.value.set(...k.eye); u.forward.value.set(...k.forward); u.right.value.set(...k.right); u.up.value.set(...k.up);
    u.tanHalfFovY.value = k.tanHalfFovY;
    u.imageSize.value.set(k.width, k.height);
  }

  // Draws one frame (scale > 1: a coarse preview) and waits for the GPU; returns milliseconds.
  draw(scale = 1) {
    return drawFrame(this, scale);
  }

  // One 1 x 1 draw, not waited for: the GPU process compiles the shader and takes the textures.
  drawStandIn() {
    this.prepare();
    this.renderer.setSize(1, 1, false);
    this.renderer.render(this.scene, this.camera3);
  }

  flags() { return toGlobeFlags(this.meta, this.options, this.size); }

  // The panel: the flat viewer's sun sliders and view buttons give way to the sun's latitude and
  // longitude (the sub-solar point) and a button that puts the sun over the eye.
  buildPanel() {
    for (const id of ["sunAzimuth", "sunElevation"]) $(id).closest("label").style.display = "none";
    const buttons = document.querySelector("[data-view]");
    if (buttons) buttons.parentElement.style.display = "none";
    const help = document.querySelector("#panel > div");
    if (help) help.textContent = "drag: turn the globe · wheel: zoom";
    const box = document.createElement("div");
    box.id = "globeControls";
    box.innerHTML =
      '<label>sun latitude <span id="sunLatValue"></span>°<input id="sunLat" type="range" min="-90" max="90" step="0.5"></label>' +
      '<label>sun longitude <span id="sunLonValue"></span>°<input id="sunLon" type="range" min="-180" max="180" step="1"></label>' +
      '<button id="sunAtEye">sun over the eye</button> <button id="wholeDisk">whole disk</button>';
    $("sunAzimuth").closest("label").before(box);
  }

  updateControls() {
    const o = this.options;
    $("sunLat").value = o.sunLatLon[0];
    $("sunLon").value = o.sunLatLon[1];
    $("exposure").value = o.exposure;
    $("exaggeration").value = o.verticalExaggeration;
    for (const id of ["sunLat", "sunLon", "exposure", "exaggeration"]) $(id + "Value").textContent = $(id).value;
    const f = this.flags();
    const ground = this.meta.ground.file ? ` --ground ${this.meta.ground.file}` : "";
    $("flags").value = `nephele render ${this.meta.title || "MODEL.json"} -o view.png ${f.command}${ground}`;
  }
}

// Drag turns the globe under the camera (the eye's latitude and longitude), the wheel brings the
// camera nearer or further (its altitude, the field of view held), the sliders move the sun.
export function attachGlobeControls(viewer, redraw) {
  const canvas = viewer.canvas;
  let drag = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointerup", () => {
    drag = null;
    redraw(1);
  });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    const o = viewer.options, c = viewer.camera;
    // Degrees of the surface under the centre of the view per pixel.
    const degPerPixel = (2 * o.altitude * c.tanHalfFovY) / viewer.size[1] / (viewer.meta.globe.earth_radius_km * DEG);
    const lat = Math.max(-89.5, Math.min(89.5, o.eyeLatLon[0] + dy * degPerPixel));
    let lon = o.eyeLatLon[1] - (dx * degPerPixel) / Math.max(0.2, Math.cos(lat * DEG));
    lon = ((((lon + 180) % 360) + 360) % 360) - 180;
    o.eyeLatLon = [lat, lon];
    viewer.setOptions(o);
    redraw(4);
  });
  let wheelDone = null;
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const o = viewer.options;
    if (!(o.fov > 0)) o.fov = Math.round(viewer.camera.fovDeg * 1000) / 1000;
    o.altitude = Math.max(100, Math.min(1e6, o.altitude * Math.exp(e.deltaY * 0.001)));
    viewer.setOptions(o);
    redraw(4);
    clearTimeout(wheelDone);
    wheelDone = setTimeout(() => redraw(1), 400);  // the full frame once the wheel rests
  }, { passive: false });
  const slider = (id, index) => {
    $(id).addEventListener("input", () => {
      const o = viewer.options;
      o.sunLatLon = [...o.sunLatLon];
      o.sunLatLon[index] = Number($(id).value);
      viewer.setOptions(o);
      redraw(4);
    });
    $(id).addEventListener("change", () => redraw(1));
  };
  slider("sunLat", 0);
  slider("sunLon", 1);
  $("sunAtEye").addEventListener("click", () => {
    viewer.options.sunLatLon = [...viewer.options.eyeLatLon];
    viewer.setOptions(viewer.options);
    redraw(1);
  });
  $("wholeDisk").addEventListener("click", () => {
    viewer.options.fov = 0;
    viewer.setOptions(viewer.options);
    redraw(1);
  });
}
