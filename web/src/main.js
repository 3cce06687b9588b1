// main.js: the page of `nephele view` (docs/viewer.md): reads scene.js (written by the library),
// ray-marches the clouds with three.js's WebGL2 renderer, and offers orbit/zoom/pan, the sun,
// exposure, vertical exaggeration, view presets, the camera as `nephele render` flags, the URL
// fragment, an animation's time slider and play button, and a page API for tests:
// window.nephele.setView(flags) -> Promise (frame drawn).
import * as THREE from "three";
import { vertexShader, fragmentShader } from "./shader.js";
import * as cam from "./camera.js";
import { buildSunDepth, buildColumnTotals, buildMacroGrid, columnScattering, sunlightColour, skylightColour } from "./physics.js";
import { parseFlags, toFlags } from "./flags.js";
import { slabUniforms, slabApplies } from "./slab.js";
import { texture3d } from "./textures.js";
import { GlobeViewer, attachGlobeControls, parseGlobeFlags } from "./globe.js";
import { drawFrame } from "./frame.js";

const $ = (id) => document.getElementById(id);

function showMessage(text) {
  const m = $("message");
  m.textContent = text;
  m.hidden = false;
}
function showError(text) {
  showMessage(text);
  $("message").className = "error";
}

async function inflate(base64) {
  let bytes;
  if (Uint8Array.fromBase64) {
    bytes = Uint8Array.fromBase64(base64);
  } else {
    const binary = atob(base64);
    bytes = new Uint8Array(binary.length);
    for (let i = 0; i < binary.length; ++i) bytes[i] = binary.charCodeAt(i);
  }
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}


// Frame i's density bytes (times its density_scale / 255), checked against its lattice.
async function frameDensity(scene, i) {
  const L = scene.meta.frames[i].lattice;
  const density = await inflate(scene.density[i]);
  if (density.length !== L.nx * L.ny * L.nz)
    throw new Error(`scene.js: frame ${i}'s density volume has ${density.length} values, not ${L.nx} x ${L.ny} x ${L.nz}`);
  return density;
}

class Viewer {
  // first: the frame shown first (an index into meta.frames), density its bytes.
  constructor(renderer, scene, first, density, groundBytes) {
    this.meta = scene.meta;
    this.sceneData = scene;
    const meta = this.meta;
    this.canvas = $("view");
    this.renderer = renderer;
    this.renderer.setPixelRatio(1);
    this.gl = this.renderer.getContext();
    this.floatLinear = this.renderer.extensions.has("OES_texture_float_linear");
    const u = {};
    const uniform = (name, value) => (u[name] = { value });
    for (const n of ["density", "macroGrid"]) uniform(n, null);
    uniform("maxDensity", 0);
    for (const n of ["macroSize", "rhoOrigin", "rhoVoxel", "rhoSize"]) uniform(n, new THREE.Vector3());
    this.uniforms = u;
    this.showFrame(first, density);
    for (const n of ["sunOrigin", "sunSize", "colOrigin", "colSize", "eye", "forward", "right", "up", "sunDir", "sunColour"])
      uniform(n, new THREE.Vector3());
    uniform("sunDepth", null);
    uniform("columnDepth", null);
    Object.assign(u, slabUniforms(meta.slab, this.floatLinear));
    uniform("shear", new THREE.Vector2());
    const G = meta.ground;
    let groundTexture = null;
    if (G.width > 0) {
      groundTexture = new THREE.DataTexture(groundBytes, G.width, G.height, THREE.RGBAFormat, THREE.UnsignedByteType);
      groundTexture.colorSpace = THREE.SRGBColorSpace;
      groundTexture.minFilter = groundTexture.magFilter = THREE.LinearFilter;
      groundTexture.generateMipmaps = false;
      groundTexture.flipY = false;
      groundTexture.needsUpdate = true;
    }
    uniform("ground", groundTexture);
    uniform("hasGround", G.width > 0);
    uniform("fieldKm", new THREE.Vector2(...meta.model.field_km));
    uniform("groundMean", new THREE.Vector3(...G.mean));
    uniform("skyColour", new THREE.Vector3(...meta.constants.sky_colour));
    uniform("sunIrradiance", meta.constants.sun_irradiance);
    uniform("octaveA", meta.constants.octave_a);
    uniform("octaveC", meta.constants.octave_c);
    for (const n of ["tanHalfFovY", "halfWidth", "halfHeight", "extinction", "albedo", "g", "ambient", "stepVoxels",
      "msScale", "msAlbedo", "msG", "msMu0", "msKFree", "exposureScale"])
      uniform(n, 0);
    uniform("pixelScale", 1);
    uniform("imageSize", new THREE.Vector2());
    uniform("orthographic", false);
    uniform("hasSun", false);
    uniform("useColumn", false);
    uniform("octaves", 1);
    const material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3, vertexShader, fragmentShader, uniforms: u, depthTest: false, depthWrite: false,
    });
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute([-1, -1, 0, 3, -1, 0, -1, 3, 0], 3));
    const mesh = new THREE.Mesh(geometry, material);
    mesh.frustumCulled = false;
    this.scene = new THREE.Scene();
    this.scene.add(mesh);
    this.camera3 = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
    this.sunKey = this.columnKey = null;
    this.lastFrameMs = 0;
    this.frames = 0;
  }

  // Frame i (0: the first of meta.frames) with its density bytes: the volume, its empty-space
  // blocks and its lattice; the sun's lattices are rebuilt at the next draw.
  showFrame(i, density) {
    const u = this.uniforms, L = this.meta.frames[i].lattice;
    this.frameIndex = i;
    this.frame = this.meta.frames[i];
    this.lattice = L;
    this.density = density;  // bytes: times density_scale / 255
    const macro = buildMacroGrid(L, density, this.meta.constants.macro_block);
    for (const n of ["density", "macroGrid"]) if (u[n].value) u[n].value.dispose();
    u.density.value = texture3d(density, L.nx, L.ny, L.nz, THREE.UnsignedByteType, THREE.LinearFilter);
    u.macroGrid.value = texture3d(macro.values, macro.bx, macro.by, macro.bz, THREE.UnsignedByteType, THREE.NearestFilter);
    u.maxDensity.value = L.density_scale;
    u.macroSize.value.set(macro.bx, macro.by, macro.bz);
    u.rhoOrigin.value.set(...L.origin);
    u.rhoVoxel.value.set(...L.voxel);
    u.rhoSize.value.set(L.nx, L.ny, L.nz);
    this.sunKey = this.columnKey = null;
  }

  // The frame the options ask for (an animation's frame number), its volume decoded if another.
  async loadFrame() {
    const i = this.options.frame - this.meta.first_frame;
    if (i === this.frameIndex) return;
    const density = await frameDensity(this.sceneData, i);
    this.showFrame(i, density);
    this.setOptions(this.options);
  }

  // The options: a flags object or fragment string, over render's defaults.
  setOptions(o) {
    this.options = o;
    const m = this.meta.model;
    const size = o.size || (o.view === "satellite" ? [m.width, m.height] : [this.meta.defaults.width, this.meta.defaults.height]);
    this.size = size;
    const ve = o.verticalExaggeration, top = Math.max(this.frame.top_km * ve, 0.1);
    const [W, H] = m.field_km;
    if (o.view === "satellite") this.camera = cam.makeSatelliteCamera(W, H, size[0], size[1], top);
    else if (o.view === "oblique")
      this.camera = cam.makeObliqueCamera(W, H, top, o.elevation, o.azimuth, o.fov, size[0], size[1]);
    else this.camera = cam.makeLookAtCamera(o.eye, o.target, o.fov, size[0], size[1]);
    this.updateControls();
  }

  // The physics for the current options: per-sun lattices (recomputed only when they change).
  prepare() {
    const o = this.options, L = this.lattice, u = this.uniforms;
    const ve = o.verticalExaggeration;
    const lattice = { ...L, voxel: [L.voxel[0], L.voxel[1], L.voxel[2] * ve] };
    const c = o.extinction !== null ? o.extinction : this.meta.model.extinction / ve;
    const sun = cam.sunDirection(o.sunAzimuth, o.sunElevation);
    const hasSun = sun[2] > 1e-3;
    const useColumn = hasSun && o.octaves > 1 && o.multipleScattering === "column";
    u.rhoVoxel.value.set(...lattice.voxel);
    const floatType = THREE.FloatType;
    const upload = (depth) => {
      const S = depth.lattice;
      let data = depth.values, type = floatType;
      if (!this.floatLinear) {
        data = new Uint16Array(depth.values.length);
        for (let i = 0; i < data.length; ++i) data[i] = THREE.DataUtils.toHalfFloat(depth.values[i]);
        type = THREE.HalfFloatType;
      }
      return texture3d(data, S.nx, S.ny, S.nz, type, THREE.LinearFilter);
    };
    const sunKey = hasSun ? [sun.join(), ve, c].join("|") : "none";
    if (hasSun && sunKey !== this.sunKey) {
      const d = buildSunDepth(lattice, this.density, L.density_scale / 255, sun, c);
      if (u.sunDepth.value) u.sunDepth.value.dispose();
      u.sunDepth.value = upload(d);
      u.sunOrigin.value.set(...d.lattice.origin);
      u.sunSize.value.set(d.lattice.nx, d.lattice.ny, d.lattice.nz);
      u.shear.value.set(d.shearX, d.shearY);
    }
    this.sunKey = sunKey;
    const columnKey = [ve, c].join("|");
    if (useColumn && columnKey !== this.columnKey) {
      const d = buildColumnTotals(lattice, this.density, L.density_scale / 255, c);
      if (u.columnDepth.value) u.columnDepth.value.dispose();
      u.columnDepth.value = upload(d);
      u.colOrigin.value.set(...d.lattice.origin);
      u.colSize.value.set(d.lattice.nx, d.lattice.ny, d.lattice.nz);
      this.columnKey = columnKey;
    }
    if (!u.sunDepth.value) u.sunDepth.value = texture3d(new Float32Array(8), 2, 2, 2, floatType, THREE.NearestFilter);
    if (!u.columnDepth.value) u.columnDepth.value = u.sunDepth.value;
    const throughAir = !o.noAtmosphere;
    u.sunDir.value.set(...sun);
    u.sunColour.value.set(...sunlightColour(this.meta, o.sunElevation, throughAir));
    u.hasSun.value = hasSun;
    u.useColumn.value = useColumn;
    u.extinction.value = c;
    u.albedo.value = o.albedo;
    u.g.value = o.g;
    u.octaves.value = o.octaves;
    u.skyColour.value.set(...skylightColour(this.meta, o.sunElevation, throughAir));
    u.ambient.value = o.ambient;
    u.stepVoxels.value = this.meta.defaults.step_voxels;
    const ms = columnScattering(o.g, o.albedo, sun[2]);
    u.msScale.value = ms.scale; u.msAlbedo.value = ms.albedo; u.msG.value = ms.g; u.msMu0.value = ms.mu0;
    u.msKFree.value = ms.kFree;
    u.useSlab.value = slabApplies(this.meta.slab, o.g, o.albedo);
    u.exposureScale.value = Math.pow(2, o.exposure);
    const k = this.camera;
    u.orthographic.value = k.projection === "orthographic";
    u.eye.value.set(...k.eye); u.forward.value.set(...k.forward); u.right.value.set(...k.right); u.up.value.set(...k.up);
    u.tanHalfFovY.value = k.tanHalfFovY; u.halfWidth.value = k.halfWidth; u.halfHeight.value = k.halfHeight;
    u.imageSize.value.set(k.width, k.height);
  }

  // Draws one frame (scale > 1: a coarse preview) and waits for the GPU; returns milliseconds.
  draw(scale = 1) {
    return drawFrame(this, scale);
  }

  drawStandIn() {
    const u = this.uniforms;
    const standIn = texture3d(new Float32Array(8), 2, 2, 2, THREE.FloatType, THREE.LinearFilter);
    u.sunDepth.value = u.columnDepth.value = standIn;
    this.renderer.setSize(1, 1, false);
    this.renderer.render(this.scene, this.camera3);
    u.sunDepth.value = u.columnDepth.value = null;
    standIn.dispose();
  }

  flags() { return toFlags(this.meta, this.options, this.size); }

  updateControls() {
    const o = this.options;
    $("sunAzimuth").value = o.sunAzimuth;
    $("sunElevation").value = o.sunElevation;
    $("exposure").value = o.exposure;
    $("exaggeration").value = o.verticalExaggeration;
    for (const id of ["sunAzimuth", "sunElevation", "exposure", "exaggeration"]) $(id + "Value").textContent = $(id).value;
    if (this.meta.animation) {
      $("frame").value = o.frame;
      $("frameValue").textContent = o.frame;
    }
    const f = this.flags();
    $("flags").value = `nephele render ${this.frame.file || "MODEL.json"} -o view.png ${f.command}`;
  }
}

// Orbit (drag), pan (shift-drag or right-drag), zoom (wheel) around the look-at target.
function attachControls(viewer, redraw) {
  const canvas = viewer.canvas;
  let drag = null;
  const toLookAt = () => {
    const o = viewer.options;
    if (o.view !== "lookat") {
      let c = viewer.camera;
      if (o.view === "satellite") {
        const m = viewer.meta.model;
        c = cam.makeObliqueCamera(m.field_km[0], m.field_km[1], Math.max(viewer.frame.top_km * o.verticalExaggeration, 0.1), 89,
          0, o.fov, viewer.size[0], viewer.size[1]);
      }
      o.target = c.target ? [...c.target] : cam.add(c.eye, cam.mul(c.forward, 1000));
      o.eye = [...c.eye];
      o.view = "lookat";
      o.size = viewer.size;
    }
  };
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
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
    toLookAt();
    const o = viewer.options;
    const d = cam.sub(o.eye, o.target), r = cam.length(d);
    if (drag.pan) {
      const c = viewer.camera, kmPerPixel = (2 * r * c.tanHalfFovY) / viewer.size[1];
      const flat = (v) => cam.normalize([v[0], v[1], 0]);
      const shift = cam.add(cam.mul(c.right, -dx * kmPerPixel), cam.mul(flat(Math.abs(c.up[2]) > 0.99 ? c.up : cam.cross(c.right, [0, 0, -1])), dy * kmPerPixel));
      o.eye = cam.add(o.eye, shift);
      o.target = cam.add(o.target, shift);
    } else {
      let el = Math.asin(Math.max(-1, Math.min(1, d[2] / r))) / (Math.PI / 180);
      let az = Math.atan2(d[0], -d[1]) / (Math.PI / 180);
      az -= dx * 0.3;
      el = Math.max(1, Math.min(89.5, el + dy * 0.3));
      o.eye = cam.add(o.target, cam.mul(cam.sunDirection(az, el), r));
    }
    viewer.setOptions(o);
    redraw(4);
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    toLookAt();
    const o = viewer.options;
    const d = cam.sub(o.eye, o.target);
    o.eye = cam.add(o.target, cam.mul(d, Math.exp(e.deltaY * 0.001)));
    viewer.setOptions(o);
    redraw(4);
  }, { passive: false });
}

async function main() {
  const scene = window.nepheleScene;
  if (!scene || typeof scene !== "object" || !scene.meta)
    throw new Error("scene.js is missing or is not a nephele viewer scene: write this folder with `nephele view MODEL.json -o DIR`");
  const meta = scene.meta;
  if (meta.format !== "nephele.viewer" || meta.version !== 2)
    throw new Error(`scene.js is not a nephele viewer scene of version 2 (format '${meta.format}', version ${meta.version}): ` +
      "write this folder again with this nephele's `nephele view`");
  if (!meta.globe && (!Array.isArray(meta.frames) || !Array.isArray(scene.density) ||
      scene.density.length !== meta.frames.length || meta.frames.length < 1))
    throw new Error("scene.js: its frames and their density volumes do not match");
  const timings = (window.nephele.timings = { scriptsMs: performance.now() });
  // The WebGL context first: the GPU process starts while the volume is decoded.
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ canvas: $("view"), antialias: false, preserveDrawingBuffer: true });
  } catch (e) {
    throw new Error(`no WebGL2 here (${e.message}): the viewer needs it`);
  }
  timings.contextMs = performance.now();
  // The fragment's frame (else the first) is the one decoded first.
  let first = 0;
  if (meta.animation) {
    try {
      first = parseFlags(meta, location.hash).frame - meta.first_frame;
    } catch (e) {
      first = 0;  // the message comes with the view below
    }
  }
  // The globe has one volume (a string); a flat scene one a frame (frameDensity checks its size).
  const density = meta.globe ? await inflate(scene.density) : await frameDensity(scene, first);
  timings.inflatedMs = performance.now();
  if (meta.globe && density.length !== meta.lattice.nx * meta.lattice.ny * meta.lattice.nz)
    throw new Error(`scene.js: the density volume has ${density.length} values, not ` +
      `${meta.lattice.nx} x ${meta.lattice.ny} x ${meta.lattice.nz}`);
  const ground = meta.ground.width > 0 ? await inflate(scene.ground) : null;
  if (ground && ground.length !== meta.ground.width * meta.ground.height * 4)
    throw new Error("scene.js: the ground image has the wrong size");
  timings.decodedMs = performance.now();
  // A whole-Earth model is drawn on the globe (globe.js), through the same interface.
  const viewer = meta.globe ? await GlobeViewer.create(renderer, scene, density, ground, inflate)
    : new Viewer(renderer, scene, first, density, ground);
  const parse = meta.globe ? parseGlobeFlags : parseFlags;
  timings.setupMs = performance.now();
  document.title = `nephele view: ${meta.title}`;
  $("title").textContent = meta.title;

  let pending = null;
  const redraw = (scale) => {
    if (pending) cancelAnimationFrame(pending);
    pending = requestAnimationFrame(() => {
      pending = null;
      viewer.draw(scale);
      if (scale === 1) history.replaceState(null, "", `#${viewer.flags().fragment}`);
    });
  };
  const apply = (flags) => {
    viewer.setOptions(parse(meta, flags));
    $("message").hidden = true;
  };
  try {
    apply(location.hash);
  } catch (e) {
    showError(`${e.message}; showing the default view`);
    viewer.setOptions(parse(meta, ""));
  }
  await viewer.loadFrame();
  (meta.globe ? attachGlobeControls : attachControls)(viewer, redraw);
  const slider = (id, key) =>
    $(id).addEventListener("input", () => {
      viewer.options[key] = Number($(id).value);
      viewer.setOptions(viewer.options);
      redraw(4);
    });
  slider("sunAzimuth", "sunAzimuth");
  slider("sunElevation", "sunElevation");
  slider("exposure", "exposure");
  slider("exaggeration", "verticalExaggeration");
  for (const id of ["sunAzimuth", "sunElevation", "exposure", "exaggeration"]) $(id).addEventListener("change", () => redraw(1));
  for (const b of document.querySelectorAll("[data-view]"))
    b.addEventListener("click", () => {
      const o = viewer.options;
      o.view = b.dataset.view;
      o.size = null;
      viewer.setOptions(o);
      redraw(1);
    });
  // An animation's time slider and play button: each frame's volume is decoded when shown (a
  // frame change rebuilds the sun's lattices); playing draws at half the resolution, and the
  // full frame when it stops. Frame changes run one after another (frameWork); frame(o) picks
  // the frame when its turn comes, so a pause or a view asked for meanwhile wins.
  let frameWork = Promise.resolve(), playing = false, playLoop = Promise.resolve();
  const showFrame = (frame, scale) =>
    (frameWork = frameWork.then(async () => {
      const f = frame(viewer.options);
      if (f === null) return;
      viewer.options.frame = f;
      await viewer.loadFrame();
      viewer.updateControls();
      viewer.draw(scale);
      if (scale === 1) history.replaceState(null, "", `#${viewer.flags().fragment}`);
    }).catch((e) => showError(`nephele view: ${e.message}`)));
  const setPlaying = (on) => {
    playing = on;
    $("play").textContent = on ? "pause" : "play";
  };
  if (meta.animation) {
    const last = meta.first_frame + meta.frames.length - 1;
    $("time").hidden = false;
    $("frame").min = meta.first_frame;
    $("frame").max = last;
    viewer.updateControls();
    const slid = () => Number($("frame").value);
    $("frame").addEventListener("input", () => {
      setPlaying(false);
      showFrame(slid, 4);
    });
    $("frame").addEventListener("change", () => showFrame(slid, 1));
    $("play").addEventListener("click", () => {
      if (playing) {
        setPlaying(false);
        return;
      }
      setPlaying(true);
      playLoop = (async () => {
        while (playing) {
          await showFrame((o) => (!playing ? null : o.frame >= last ? meta.first_frame : o.frame + 1), 2);
          await new Promise((r) => requestAnimationFrame(r));
        }
        await showFrame((o) => o.frame, 1);
      })();
    });
  }
  window.addEventListener("hashchange", () => {
    if (location.hash.slice(1) === viewer.flags().fragment) return;
    try {
      setPlaying(false);
      apply(location.hash);
      showFrame((o) => o.frame, 1);
    } catch (e) {
      showError(e.message);
    }
  });

  // The page API (tests, scripts): setView takes render's flags by name over the defaults.
  window.nephele.setView = (flags) =>
    new Promise((resolve, reject) => {
      try {
        setPlaying(false);
        apply(flags);
      } catch (e) {
        showError(e.message);
        reject(e);
        return;
      }
      frameWork = frameWork.then(() => viewer.loadFrame()).then(() => requestAnimationFrame(() => {
        try {
          const ms = viewer.draw(1);
          viewer.updateControls();
          requestAnimationFrame(() => resolve({ ms, flags: viewer.flags(), size: viewer.size, frame: viewer.options.frame }));
        } catch (e) {
          reject(e);
        }
      }), reject);
    });
  window.nephele.flags = () => viewer.flags();
  // Resolves when the frames asked for (the time slider, play once paused, the fragment) are drawn.
  window.nephele.idle = async () => {
    await playLoop;
    await frameWork;
  };
  // Mean milliseconds of n full frames of the current view (the sun's lattices already built).
  window.nephele.timeFrames = (n) => {
    viewer.draw(1);
    const start = performance.now();
    for (let i = 0; i < n; ++i) viewer.draw(1);
    return (performance.now() - start) / n;
  };
  window.nephele.info = () => ({
    lattice: (({ nx, ny, nz }) => [nx, ny, nz])(viewer.lattice || meta.lattice), frames: meta.frames ? meta.frames.length : 1,
    floatLinear: viewer.floatLinear, lastFrameMs: viewer.lastFrameMs,
    renderer: (() => {
      const ext = viewer.gl.getExtension("WEBGL_debug_renderer_info");
      return viewer.gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : viewer.gl.RENDERER);
    })(),
  });
  // The GPU process compiles the shader and takes the textures while the sun's lattices are
  // computed here: one 1 x 1 draw with stand-ins, not waited for.
  viewer.drawStandIn();
  viewer.prepare();
  timings.sunMs = performance.now();
  viewer.draw(8);  // a quick picture first (ready), then the full frame (window.nephele.full)
  timings.previewMs = performance.now();
  window.nephele.full = new Promise((resolve) =>
    requestAnimationFrame(() => {
      viewer.draw(1);
      timings.frameMs = performance.now();
      resolve(true);
    }));
}

window.nephele = {};
window.nephele.ready = main().then(
  () => true,
  (e) => {
    showError(`nephele view: ${e.message}`);
    console.warn(e);
    return false;
  });
