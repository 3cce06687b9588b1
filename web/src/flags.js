// flags.js: `nephele render`'s flags by name, in the page's URL fragment
// (index.html#view=satellite&sun-elevation=20&size=640x360) and back as a command line; for an
// animation also `frame` (frame=5: the frame of `nephele animate`, whose model
// DIR/frame_0005.json the command line renders).

// What a fragment may hold: each flag's parser. Values are checked as render_options.cpp does.
export function number(name, lo, hi) {
  return (text) => {
    const v = Number(text);
    if (text === "" || !Number.isFinite(v)) throw new Error(`${name} must be a number, got '${text}'`);
    if ((lo !== undefined && v < lo) || (hi !== undefined && v > hi))
      throw new Error(`${name} must be in [${lo}, ${hi}], got ${text}`);
    return v;
  };
}
function vec3(name) {
  return (text) => {
    const v = text.split(",").map(Number);
    if (v.length !== 3 || !v.every(Number.isFinite)) throw new Error(`${name} must be X,Y,Z in km, got '${text}'`);
    return v;
  };
}
export const PARSERS = {
  view: (t) => {
    if (t === "globe") throw new Error("--view globe needs a whole-Earth model (fit with --projection equirectangular): this one is a flat field");
    if (t !== "satellite" && t !== "oblique") throw new Error(`--view must be satellite or oblique, got '${t}'`);
    return t;
  },
  eye: vec3("--eye"),
  target: vec3("--target"),
  fov: number("--fov", 1, 170),
  size: (t) => {
    const m = /^(\d+)x(\d+)$/.exec(t);
    if (!m || +m[1] < 1 || +m[2] < 1 || +m[1] > 16384 || +m[2] > 16384)
      throw new Error(`--size must be WxH with 1..16384 each, got '${t}'`);
    return [+m[1], +m[2]];
  },
  elevation: number("--elevation", 1, 90),
  azimuth: number("--azimuth"),
  "sun-azimuth": number("--sun-azimuth"),
  "sun-elevation": number("--sun-elevation", -90, 90),
  extinction: number("--extinction", 0),
  phase: (t) => {
    const m = /^hg:(.+)$/.exec(t);
    const g = m ? Number(m[1]) : NaN;
    if (!(g > -1 && g < 1)) throw new Error(`--phase must be hg:G with -1 < G < 1, got '${t}'`);
    return g;
  },
  albedo: number("--albedo", 0, 1),
  octaves: (t) => {
    const v = number("--octaves", 1, 16)(t);
    if (!Number.isInteger(v)) throw new Error(`--octaves must be a whole number, got ${t}`);
    return v;
  },
  "multiple-scattering": (t) => {
    if (t === "faces") throw new Error("--multiple-scattering faces is not drawn by the viewer (it is nephele render's default): column or octaves");
    if (t !== "column" && t !== "octaves") throw new Error(`--multiple-scattering must be column or octaves, got '${t}'`);
    return t;
  },
  ambient: number("--ambient", 0, 10),
  exposure: number("--exposure"),
  "vertical-exaggeration": number("--vertical-exaggeration", 0.1, 100),
  "no-atmosphere": (t) => t === "" || t === "1" || t === "true",
};

// The page draws `column` where nephele's default is `faces` (the lit faces are not in its
// shaders); its flags line then names `column`.
export const drawnMultipleScattering = (name) => (name === "faces" ? "column" : name);

// The render options of `nephele render MODEL` with no flags (the library's defaults, meta.defaults).
export function defaultOptions(meta) {
  const d = meta.defaults;
  return {
    view: d.view, eye: null, target: null, fov: d.fov, size: null,
    elevation: d.elevation, azimuth: d.azimuth, sunAzimuth: d.sun_azimuth, sunElevation: d.sun_elevation,
    extinction: null, g: d.g, albedo: d.albedo, octaves: d.octaves,
    multipleScattering: drawnMultipleScattering(d.multiple_scattering),
    ambient: d.ambient, exposure: d.exposure, verticalExaggeration: d.vertical_exaggeration, noAtmosphere: false,
    frame: meta.first_frame,
  };
}

// The frame flag of an animation: a whole number among its frames.
function parseFrame(meta, t) {
  const first = meta.first_frame, last = first + meta.frames.length - 1;
  if (!meta.animation) throw new Error("frame: this folder shows one model, not an animation (nephele view ANIMATION_DIR)");
  const v = Number(t);
  if (t === "" || !Number.isInteger(v) || v < first || v > last)
    throw new Error(`frame must be a whole number in [${first}, ${last}], got '${t}'`);
  return v;
}

const KEYS = {
  view: "view", eye: "eye", target: "target", fov: "fov", size: "size", elevation: "elevation",
  azimuth: "azimuth", "sun-azimuth": "sunAzimuth", "sun-elevation": "sunElevation", extinction: "extinction",
  phase: "g", albedo: "albedo", octaves: "octaves", "multiple-scattering": "multipleScattering",
  ambient: "ambient", exposure: "exposure", "vertical-exaggeration": "verticalExaggeration",
  "no-atmosphere": "noAtmosphere",
};

// The [name, text] pairs of flags ({name: text} or a fragment "a=1&b=2").
export function flagEntries(flags) {
  if (typeof flags !== "string") return Object.entries(flags || {}).map(([k, v]) => [k, String(v)]);
  const text = flags.replace(/^#/, "");
  return text === "" ? [] : text.split("&").map((kv) => {
    const i = kv.indexOf("=");
    const k = decodeURIComponent(i < 0 ? kv : kv.slice(0, i)), v = i < 0 ? "" : decodeURIComponent(kv.slice(i + 1));
    return [k, v];
  });
}

// Options from flags ({name: text} or a fragment "a=1&b=2"), over the defaults. Throws Error
// naming the flag for a bad value or an unknown flag.
export function parseFlags(meta, flags) {
  const o = defaultOptions(meta);
  for (const [rawKey, value] of flagEntries(flags)) {
    const key = rawKey.replace(/^--/, "");
    if (key === "frame") {
      o.frame = parseFrame(meta, value);
      continue;
    }
    if (!(key in PARSERS)) throw new Error(`unknown flag --${key} (the viewer takes: ${Object.keys(PARSERS).concat(meta.animation ? ["frame"] : []).join(", ")})`);
    o[KEYS[key]] = PARSERS[key](value);
  }
  if (o.eye) {
    o.view = "lookat";
    if (!o.target) o.target = [meta.model.field_km[0] / 2, meta.model.field_km[1] / 2, 0];
  }
  return o;
}

const fmt = (v) => String(Math.round(v * 1000) / 1000);

// The flags of the light and the look both views share (`nephele render`'s names), where o
// differs from the defaults d: [name, value] pairs.
export function shadingFlags(o, d) {
  const f = [];
  if (o.exposure !== d.exposure) f.push(["exposure", fmt(o.exposure)]);
  if (o.verticalExaggeration !== d.verticalExaggeration) f.push(["vertical-exaggeration", fmt(o.verticalExaggeration)]);
  if (o.extinction !== null) f.push(["extinction", String(o.extinction)]);
  if (o.g !== d.g) f.push(["phase", `hg:${o.g}`]);
  if (o.albedo !== d.albedo) f.push(["albedo", String(o.albedo)]);
  if (o.octaves !== d.octaves) f.push(["octaves", String(o.octaves)]);
  return f;
}

// The options as `nephele render` flags (each value that differs from the default, the camera and
// the sun always; of an animation the command gives the extinction always, the sequence's, as
// each frame model's own differs), and as a URL fragment (with the frame first).
export function toFlags(meta, o, size) {
  const d = defaultOptions(meta);
  const f = [];
  if (o.view === "lookat") {
    f.push(["eye", o.eye.map(fmt).join(",")], ["target", o.target.map(fmt).join(",")]);
    if (o.fov !== d.fov) f.push(["fov", fmt(o.fov)]);
  } else {
    f.push(["view", o.view]);
    if (o.view === "oblique") {
      f.push(["elevation", fmt(o.elevation)], ["azimuth", fmt(o.azimuth)]);
      if (o.fov !== d.fov) f.push(["fov", fmt(o.fov)]);
    }
  }
  f.push(["size", `${size[0]}x${size[1]}`]);
  f.push(["sun-azimuth", fmt(o.sunAzimuth)], ["sun-elevation", fmt(o.sunElevation)]);
  f.push(...shadingFlags(o, d));
  // Against nephele's default, which the page may not draw (drawnMultipleScattering).
  if (o.multipleScattering !== meta.defaults.multiple_scattering) f.push(["multiple-scattering", o.multipleScattering]);
  if (o.ambient !== d.ambient) f.push(["ambient", String(o.ambient)]);
  if (o.noAtmosphere) f.push(["no-atmosphere", ""]);
  const sequence = meta.animation && o.extinction === null
    ? [["extinction", String(Math.fround(meta.model.extinction / o.verticalExaggeration))]] : [];
  const command = f.concat(sequence).map(([k, v]) => (v === "" ? `--${k}` : `--${k} ${v}`)).join(" ");
  const frame = meta.animation ? [["frame", String(o.frame)]] : [];
  const fragment = frame.concat(f).map(([k, v]) => (v === "" ? k : `${k}=${v}`)).join("&");
  return { command, fragment };
}
