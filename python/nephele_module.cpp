// The Python module `nephele`: the library's fit, render, export and animation over NumPy
// arrays and xarray DataArrays (docs/python.md). Nothing is computed here: arrays become the
// library's Image and options structs, and its results become arrays. Long calls release the
// GIL and stop on Ctrl-C (KeyboardInterrupt); the library's Error and UsageError become
// ValueError, or OSError when the message is about a file (ErrorKind below).
#include "nephele/animate/animate.h"
#include "nephele/animate/coherent.h"
#include "nephele/core/model.h"
#include "nephele/core/mosaic.h"
#include "nephele/core/synthesis.h"
#include "nephele/fit/fit.h"
#include "nephele/io/background_file.h"
#include "nephele/io/georef.h"
#include "nephele/io/image_io.h"
#include "nephele/io/mosaic_files.h"
#include "nephele/io/vdb_export.h"
#include "nephele/render/ground.h"
#include "nephele/render/render.h"
#include "nephele/render/tonemap.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "nephele/util/flag_check.h"
#include "nephele/util/interrupt.h"
#include "nephele/util/limits.h"

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/global_control.h>
#include <nlohmann/json.hpp>

namespace py = pybind11;
using namespace nephele;

namespace {

// ---------------------------------------------------------------------------------------------
// Errors: the library's messages, as Python exceptions.

// A problem with a file (missing, unreadable, unwritable, a full disk) is an OSError; bad
// values and requests are ValueError. The library's messages say which: these are the words
// its file errors use (util/file_io.cpp, io/image_io.cpp).
bool isFileProblem(const std::string& m) {
    for (const char* words :
         {"file not found", "is a folder", "does not exist", "write failed", "cannot write", "cannot open",
          "Permission denied", "not writable", "cannot read pixels", "file is empty"})
        if (m.find(words) != std::string::npos) return true;
    return false;
}

[[noreturn]] void raiseKeyboardInterrupt() {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
}

// ---------------------------------------------------------------------------------------------
// Long calls: the GIL released, Ctrl-C turned into the library's interrupt flag.

struct sigaction gPythonSigint;

extern "C" void onSigint(int) { requestInterrupt(); }

bool onMainThread() {
    py::module_ threading = py::module_::import("threading");
    return threading.attr("current_thread")().is(threading.attr("main_thread")());
}

// Runs work with the GIL released. On the main thread, SIGINT raises the library's interrupt
// flag for the duration (Python's own handler cannot run while C++ works) and Python's handler
// is put back after; an interrupt then raises KeyboardInterrupt. Outputs are written atomically
// by the library, so an interrupted call leaves no partial file.
template <class F>
auto runLong(F&& work) -> decltype(work()) {
    const bool main = onMainThread();
    struct sigaction mine {};
    if (main) {
        mine.sa_handler = onSigint;
        sigemptyset(&mine.sa_mask);
        sigaction(SIGINT, &mine, &gPythonSigint);
    }
    struct Restore {
        bool main;
        ~Restore() {
            if (main) sigaction(SIGINT, &gPythonSigint, nullptr);
        }
    } restore{main};
    try {
        py::gil_scoped_release release;
        return work();
    } catch (const Interrupted&) {
        clearInterrupt();
        raiseKeyboardInterrupt();
    }
}

// threads (0 = all cores) and memory_budget (GiB), for one call.
struct RunScope {
    std::unique_ptr<tbb::global_control> threads;
    RunScope(int threadCount, double memoryBudgetGiB) {
        checkRunOptions(threadCount, memoryBudgetGiB);
        setMemoryBudget(uint64_t(memoryBudgetGiB * double(kGiB)));
        if (threadCount > 0)
            threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                            size_t(threadCount));
    }
};

// The library's progress hook (FitOptions::progress, AnimationOptions::progress) as a Python
// callback (none when it is None), called at most once every minInterval, with the GIL held;
// if it raises, the work stops and the exception propagates.
template <class Report>
std::function<void(const Report&)> progressCallback(py::object callback, std::function<py::dict(const Report&)> toDict,
                                                    std::chrono::milliseconds minInterval) {
    if (callback.is_none()) return {};
    // Held through a shared_ptr, so that the library may copy the hook without the GIL (copying
    // a py::object changes its reference count); the last owner lets go of it with the GIL.
    std::shared_ptr<py::object> held(new py::object(std::move(callback)), [](py::object* o) {
        py::gil_scoped_acquire gil;
        delete o;
    });
    auto last = std::make_shared<std::optional<std::chrono::steady_clock::time_point>>();
    return [held, toDict, last, minInterval](const Report& r) {
        auto now = std::chrono::steady_clock::now();
        if (*last && now - **last < minInterval) return;
        *last = now;
        py::gil_scoped_acquire gil;
        (*held)(toDict(r));
    };
}

// ---------------------------------------------------------------------------------------------
// Arrays in.

// A 2-D array as a packed raster of a sample type the reader knows: 8- and 16-bit integers and
// 32-bit integers and floats keep their type (and so the file rules of docs/input.md); other
// numbers become float64 (mapped from their range, as float files are).
struct PackedArray {
    py::array array;  // C-contiguous, native byte order
    RasterView view;
};

PackedArray packArray(py::handle obj, const char* what) {
    py::module_ np = py::module_::import("numpy");
    py::array a = np.attr("asarray")(obj);
    if (a.ndim() != 2)
        throw UsageError(fmt::format("{} must be a 2-D array (rows, columns), got {} dimensions", what, a.ndim()));
    if (a.shape(0) == 0 || a.shape(1) == 0 || a.shape(0) > INT32_MAX || a.shape(1) > INT32_MAX)
        throw UsageError(fmt::format("{} is {}x{} pixels", what, a.shape(1), a.shape(0)));
    const char kind = a.dtype().kind();
    const auto size = a.dtype().itemsize();
    SampleType type = SampleType::f64;
    std::string cast = "float64";
    if (kind == 'b' || (kind == 'u' && size == 1)) type = SampleType::u8, cast = "uint8";
    else if (kind == 'u' && size == 2) type = SampleType::u16, cast = "uint16";
    else if (kind == 'i' && size == 2) type = SampleType::i16, cast = "int16";
    else if (kind == 'u' && size == 4) type = SampleType::u32, cast = "uint32";
    else if (kind == 'i' && size == 4) type = SampleType::i32, cast = "int32";
    else if (kind == 'f' && size == 4) type = SampleType::f32, cast = "float32";
    else if (kind != 'f' && kind != 'i' && kind != 'u')
        throw UsageError(fmt::format("{} must hold numbers (integers or floats), got dtype {}", what,
                                     py::str(a.dtype()).cast<std::string>()));
    PackedArray p;
    p.array = np.attr("ascontiguousarray")(a, np.attr("dtype")(cast));
    p.view = {int(a.shape(1)), int(a.shape(0)), type, p.array.data()};
    return p;
}

// A DataArray's data with rows along y (or latitude), and what its coordinates say.
struct ArrayInput {
    py::object values;  // a 2-D array-like
    std::string name;
    std::string units;  // the DataArray's units attribute (brightness temperatures)
    GeoInfo geo;
    std::optional<MapProjection> projection;  // a global 2:1 latitude/longitude grid
    std::vector<double> rowLatDeg;            // each row's latitude, when the coordinates say (the tropopause)
};

bool isDataArray(py::handle obj) {
    return py::hasattr(obj, "dims") && py::hasattr(obj, "coords") && py::hasattr(obj, "attrs") &&
           py::hasattr(obj, "transpose");
}

std::vector<double> doubles(py::handle obj) {
    py::array_t<double, py::array::c_style | py::array::forcecast> a(
        py::module_::import("numpy").attr("asarray")(obj, "float64"));
    return std::vector<double>(a.data(), a.data() + a.size());
}

std::string attrString(py::handle obj, const char* key) {
    py::object attrs = obj.attr("attrs");
    if (!attrs.contains(key)) return "";
    return py::str(attrs[key]).cast<std::string>();
}

// Metres a unit of x/y coordinates is (CF units; none: metres, as satpy and CF's projection
// coordinates have them).
double metresPerUnit(const std::string& units, const std::string& name) {
    if (units.empty() || units == "m" || units == "metre" || units == "meter" || units == "metres" || units == "meters")
        return 1.0;
    if (units == "km" || units == "kilometre" || units == "kilometer" || units == "kilometres" || units == "kilometers")
        return 1000.0;
    throw UsageError(
        fmt::format("{}: coordinate units '{}' are not metres or kilometres: give pixel_size_km", name, units));
}

ArrayInput fromDataArray(py::object da) {
    ArrayInput in;
    in.name = da.attr("name").is_none() ? "DataArray" : py::str(da.attr("name")).cast<std::string>();
    std::vector<std::string> dims = da.attr("dims").cast<std::vector<std::string>>();
    if (dims.size() != 2)
        throw UsageError(fmt::format("{}: a DataArray to fit must have 2 dimensions, got {}", in.name, dims.size()));
    py::object coords = da.attr("coords");
    auto has = [&](const char* c) { return coords.contains(c); };
    // Rows along y or latitude: transpose (x, y) and (lon, lat) arrays.
    for (auto [yName, xName] : {std::pair{"y", "x"}, std::pair{"lat", "lon"}, std::pair{"latitude", "longitude"}})
        if (dims[0] == xName && dims[1] == yName) {
            da = da.attr("transpose")(yName, xName);
            dims = {yName, xName};
        }
    in.values = da.attr("values");
    in.units = attrString(da, "units");
    py::array values = py::module_::import("numpy").attr("asarray")(in.values);
    if (values.ndim() != 2) return in;
    const int H = int(values.shape(0)), W = int(values.shape(1));
    auto along = [&](const char* c, const std::string& dim) -> std::optional<std::vector<double>> {
        if (!has(c)) return std::nullopt;
        py::object v = coords[c];
        std::vector<std::string> d = v.attr("dims").cast<std::vector<std::string>>();
        if (d.size() != 1 || d[0] != dim) return std::nullopt;
        return doubles(v.attr("values"));
    };
    auto spacing = [](const std::vector<double>& v) {
        return v.size() > 1 ? std::abs(v.back() - v.front()) / double(v.size() - 1) : 0.0;
    };
    // x/y: projected coordinates (a linear unit), as a projected GeoTIFF's geotransform.
    if (auto x = along("x", dims[1]), y = along("y", dims[0]); x && y && W > 1 && H > 1) {
        std::string units = attrString(coords["x"], "units");
        in.geo = geoFromLinearSpacing(
            spacing(*x), spacing(*y), metresPerUnit(units, in.name),
            units.empty() ? "DataArray coordinates x/y (metres: no units attribute)" : "DataArray coordinates x/y");
        return in;
    }
    for (auto [latName, lonName] : {std::pair{"lat", "lon"}, std::pair{"latitude", "longitude"}}) {
        if (!has(latName) || !has(lonName)) continue;
        // 1-D latitude and longitude: a regular grid in degrees, as a geographic GeoTIFF's.
        auto lat = along(latName, dims[0]), lon = along(lonName, dims[1]);
        if (lat && lon && W > 1 && H > 1) {
            const double sx = spacing(*lon), sy = spacing(*lat);
            in.geo = geoFromDegreeSpacing(sx, sy, 0.5 * (lat->front() + lat->back()),
                                          fmt::format("DataArray coordinates {}/{}", latName, lonName));
            in.rowLatDeg = *lat;
            // A whole-Earth grid: 2:1, 360 degrees of longitude and 180 of latitude.
            const bool global =
                std::abs(W - 2 * H) <= 1 && std::abs(sx * W - 360) < 0.5 * sx && std::abs(sy * H - 180) < 0.5 * sy;
            if (global) {
                if (lat->front() < lat->back())
                    throw UsageError(
                        fmt::format("{}: a whole-Earth latitude/longitude grid must run from 90 N at the top; flip it "
                                    "(da.isel({}=slice(None, None, -1)))",
                                    in.name, latName));
                MapProjection p;
                p.kind = MapProjection::Kind::equirectangular;
                p.lonWestDeg = std::min(lon->front(), lon->back()) - 0.5 * sx;
                in.projection = p;
            }
            return in;
        }
        // 2-D latitude and longitude per pixel, as CF variables beside a NetCDF variable.
        py::object la = coords[latName], lo = coords[lonName];
        if (la.attr("dims").cast<std::vector<std::string>>() == dims &&
            lo.attr("dims").cast<std::vector<std::string>>() == dims) {
            const std::vector<double> latGrid = doubles(la.attr("values"));
            in.geo = geoFromLatLonGrids(latGrid, doubles(lo.attr("values")), W, H,
                                        fmt::format("DataArray coordinates {}/{}", latName, lonName));
            in.rowLatDeg = rowLatitudesFromGrid(latGrid, W, H);
            return in;
        }
    }
    return in;
}

// Brightness temperatures as the reader's PhysicalBand: values as they are, NaN and Inf masked.
PhysicalBand physicalBand(py::handle obj, const std::string& units, const char* what) {
    PackedArray p = packArray(obj, what);
    py::array_t<double, py::array::c_style | py::array::forcecast> a(p.array);
    PhysicalBand b;
    b.width = p.view.width;
    b.height = p.view.height;
    b.values.assign(a.data(), a.data() + a.size());
    b.valid.resize(b.values.size());
    for (size_t i = 0; i < b.values.size(); ++i) b.valid[i] = std::isfinite(b.values[i]) ? 1 : 0;
    b.units = units;
    return b;
}

// ---------------------------------------------------------------------------------------------
// The model.

struct Model {
    CloudModel model;
    std::optional<Image> background;  // Ib when it is an image (else the model's constant)
    std::string path;                 // the file it was read from, if any
    std::vector<FileRole> inputs;     // the files it came from (for refuseOverwrite)
    std::optional<nlohmann::json> report;
    std::optional<Image> target;  // the image fitted (a fit's Model), for an animation's flicker measure
    uint32_t nextId = 0;          // coherent fits: one past every id of the run so far (0: unknown)

    Image backgroundImage() const {
        if (background) return *background;
        return makeImage(model.width, model.height, model.synthesis.backgroundValue.value_or(0.0f));
    }
    std::vector<FileRole> reads() const {
        std::vector<FileRole> r = inputs;
        if (!path.empty()) {
            r.push_back({path, "model"});
            r.push_back({backgroundImagePath(model, path), "model's background image"});
        }
        return r;
    }
};

py::object toPython(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

py::dtype metaballDtype() {
    py::list fields;
    fields.append(py::make_tuple("center", "<f4", py::make_tuple(3)));
    fields.append(py::make_tuple("radius", "<f4"));
    fields.append(py::make_tuple("density", "<f4"));
    fields.append(py::make_tuple("id", "<u4"));
    return py::module_::import("numpy").attr("dtype")(fields);
}

static_assert(sizeof(Metaball) == 6 * sizeof(float), "the structured dtype packs 5 floats and a uint32 id");

py::array floatImage(int width, int height, const std::vector<float>& pixels) {
    py::array_t<float> out({height, width});
    std::memcpy(out.mutable_data(), pixels.data(), pixels.size() * sizeof(float));
    return out;
}

py::array rgbArray(const RgbImage& img) {
    py::array_t<float> out({img.height, img.width, 3});
    std::memcpy(out.mutable_data(), img.rgb.data(), img.rgb.size() * sizeof(float));
    return out;
}

// Render keywords (the flags of `nephele render`, snake_case) into the library's request.
RenderRequest renderRequest(const py::kwargs& kw) {
    RenderRequest r;
    RenderOptions& o = r.options;
    auto str = [](py::handle v) { return py::str(v).cast<std::string>(); };
    // A tuple of numbers as the words the CLI reads ("X,Y,Z", "WxH", "LAT,LON"): 17 digits
    // give the same float as the number.
    auto joined = [&](py::handle v, const char* sep) {
        if (py::isinstance<py::str>(v)) return str(v);
        std::string s;
        for (py::handle e : v) s += (s.empty() ? "" : sep) + fmt::format("{:.17g}", e.cast<double>());
        return s;
    };
    for (auto [key, value] : kw) {
        const std::string k = str(key);
        if (value.is_none()) continue;
        if (k == "view") r.view = str(value);
        else if (k == "eye") r.eye = joined(value, ",");
        else if (k == "target") r.target = joined(value, ",");
        else if (k == "size") {
            if (py::isinstance<py::str>(value)) r.size = str(value);
            else {
                auto wh = value.cast<std::vector<long long>>();
                r.size = wh.size() == 2 ? fmt::format("{}x{}", wh[0], wh[1]) : joined(value, "x");
            }
        } else if (k == "phase")
            r.phase = py::isinstance<py::str>(value) ? str(value) : fmt::format("hg:{:.17g}", value.cast<double>());
        else if (k == "eye_latlon") r.eyeLatLon = joined(value, ",");
        else if (k == "sun_latlon") r.sunLatLon = joined(value, ",");
        else if (k == "voxel_size") r.voxelKm = value.cast<float>();
        else if (k == "fov") r.fov = value.cast<float>();
        else if (k == "no_atmosphere") r.noAtmosphere = value.cast<bool>();
        else if (k == "altitude") o.globe.altitudeKm = value.cast<double>();
        else if (k == "elevation") o.obliqueElevationDeg = value.cast<float>();
        else if (k == "azimuth") o.obliqueAzimuthDeg = value.cast<float>();
        else if (k == "sun_azimuth") o.sunAzimuthDeg = value.cast<float>();
        else if (k == "sun_elevation") o.sunElevationDeg = value.cast<float>();
        else if (k == "extinction") o.extinction = value.cast<float>();
        else if (k == "albedo") o.albedo = value.cast<float>();
        else if (k == "octaves") o.octaves = value.cast<int>();
        else if (k == "multiple_scattering") r.multipleScattering = str(value);
        else if (k == "ambient") o.ambient = value.cast<float>();
        else if (k == "step") o.stepVoxels = value.cast<float>();
        else if (k == "exposure") o.exposureEv = value.cast<float>();
        else if (k == "vertical_exaggeration") o.verticalExaggeration = value.cast<float>();
        else if (k == "detail_noise") o.noise.amount = value.cast<float>();
        else if (k == "detail_noise_scale") o.noise.scaleKm = value.cast<float>();
        else if (k == "detail_noise_seed") o.noise.seed = value.cast<uint32_t>();
        else throw py::type_error(fmt::format("unexpected keyword argument '{}'", k));
    }
    return r;
}

const char* kRenderKeywords =
    "view, eye, target, fov, size, elevation, azimuth, sun_azimuth, sun_elevation, ground, extinction, phase, "
    "albedo, octaves, multiple_scattering, ambient, step, exposure, vertical_exaggeration, voxel_size, eye_latlon, "
    "sun_latlon, altitude, detail_noise, detail_noise_scale, detail_noise_seed, "
    "no_atmosphere";

// The ground of render(ground=...): the model's background, "none" (black, as the CLI's --ground
// none: the clouds alone, as in the path-traced light check) or an image file.
RgbImage renderGround(const Model& m, const std::string& ground) {
    if (ground == "none") return {};
    return ground.empty() ? modelGround(m.model, [&] { return m.backgroundImage(); }) : loadGround(ground);
}

// ---------------------------------------------------------------------------------------------
// fit

struct FitCall {
    FitOptions options;
    FitInputSpec spec;
    py::object image, mask, ir, progress, init;
    int threads = 0;
    double memoryBudget = double(kDefaultMemoryBudget) / double(kGiB);
    std::optional<std::string> name, projection;
    std::optional<double> lonWest;
    std::optional<std::string> btUnits;
    std::vector<std::string> backgroundImages;  // background "auto": the sequence composited
};

std::unique_ptr<Model> runFit(FitCall& c) {
    RunScope scope(c.threads, c.memoryBudget);
    if (c.projection) {
        if (*c.projection == "planar") c.spec.projection.kind = MapProjection::Kind::planar;
        else if (*c.projection == "equirectangular") c.spec.projection.kind = MapProjection::Kind::equirectangular;
        else if (*c.projection == "geostationary") c.spec.projection.kind = MapProjection::Kind::geostationary;
        else
            throw UsageError(
                fmt::format("--projection must be planar, equirectangular or geostationary, got '{}'", *c.projection));
    }
    if (c.btUnits) {
        if (*c.btUnits == "C") c.spec.infrared.units = TemperatureUnit::celsius;
        else if (*c.btUnits == "K") c.spec.infrared.units = TemperatureUnit::kelvin;
        else throw UsageError(fmt::format("--bt-units must be C or K, got '{}'", *c.btUnits));
    }
    // The image: a file name (as `nephele fit IMAGE`), a DataArray or an array.
    const bool imageIsPath =
        py::isinstance<py::str>(c.image) || py::isinstance(c.image, py::module_::import("pathlib").attr("PurePath"));
    ArrayInput in;
    if (imageIsPath) {
        in.name = py::str(c.image).cast<std::string>();
    } else if (isDataArray(c.image)) {
        in = fromDataArray(c.image);
        if (in.projection && !c.projection) {
            c.spec.projection = *in.projection;
            if (c.lonWest) c.spec.projection.lonWestDeg = *c.lonWest;
        }
    } else {
        in.values = c.image;
        in.name = "array";
    }
    if (c.lonWest && !(in.projection && !c.projection)) c.spec.projection.lonWestDeg = *c.lonWest;
    c.spec.image = c.name ? *c.name : in.name;
    const bool irIsPath = !c.ir.is_none() && py::isinstance<py::str>(c.ir);
    if (irIsPath) c.spec.ir = c.ir.cast<std::string>();
    else if (!c.ir.is_none()) c.spec.ir = "ir";  // an array of temperatures: named in messages
    const bool maskIsPath = !c.mask.is_none() && py::isinstance<py::str>(c.mask);
    if (maskIsPath) c.spec.mask = c.mask.cast<std::string>();
    else if (!c.mask.is_none()) c.spec.mask = "mask";
    checkFitInputSpec(c.spec);
    checkFitOptions(c.options);
    // background "auto": the composite of the sequence's images, read as this image is.
    std::optional<Image> composite;
    if (c.spec.background == kBackgroundAuto) {
        if (c.backgroundImages.empty())
            throw UsageError(
                "background='auto' composites the images of a sequence: give them as background_images=[...] "
                "(nephele.animate does), or background=FILE, background_value=V or the default");
        composite = runLong([&] { return sequenceComposite(c.backgroundImages, c.spec); });
        c.spec.background.clear();
    } else if (!c.backgroundImages.empty()) {
        throw UsageError("background_images go with background='auto'");
    }

    std::vector<FileRole> inputs;
    FitInputs inputsRead;
    if (imageIsPath && (c.ir.is_none() || irIsPath) && (c.mask.is_none() || maskIsPath)) {
        c.spec.image = in.name;
        if (c.name) throw UsageError("name goes with an array image; a file is named by its path");
        inputsRead = runLong([&] { return loadFitInputs(c.spec); });
        inputs = fitInputFiles(c.spec);
    } else {
        if (imageIsPath) throw UsageError("a file image goes with mask and ir files, not arrays");
        // Arrays: the same reader rules through memory, then what loadFitInputs does after reading.
        std::optional<PhysicalBand> band;
        Image target;
        if (c.spec.heights == HeightsMode::ir) {
            if (irIsPath) band = loadPhysicalBand(c.spec.ir, c.spec.load);
            else if (!c.ir.is_none()) band = physicalBand(c.ir, "", "ir");
            else band = physicalBand(in.values, in.units, "image");
            band->geo = in.geo;
        }
        if (!(c.spec.heights == HeightsMode::ir && c.ir.is_none())) {
            PackedArray p = packArray(in.values, "image");
            target = runLong([&] { return loadImageFromRaster(p.view, c.spec.image, c.spec.load); });
            target.geo = in.geo;
        }
        std::optional<Image> mask;
        if (maskIsPath) mask = loadImage(c.spec.mask, c.spec.load);
        else if (!c.mask.is_none()) {
            PackedArray m = packArray(c.mask, "mask");
            py::array_t<double, py::array::c_style | py::array::forcecast> v(m.array);
            Image mi = makeImage(m.view.width, m.view.height);
            for (size_t i = 0; i < mi.size(); ++i) mi.pixels[i] = v.data()[i] != 0 ? 1.0f : 0.0f;
            mask = std::move(mi);
        }
        inputsRead = runLong([&] {
            return fitInputsFromImages(std::move(target), std::move(band), std::move(mask), c.spec, in.rowLatDeg);
        });
        inputs = {{maskIsPath ? c.spec.mask : "", "mask"},
                  {irIsPath ? c.spec.ir : "", "infrared image (ir)"},
                  {c.spec.background == kBackgroundLocal ? "" : c.spec.background, "background"},
                  {c.spec.surfaceMap, "surface map (surface_map)"}};
    }
    if (composite) {
        if (composite->width != inputsRead.target.width || composite->height != inputsRead.target.height)
            throw fileError(c.spec.image, fmt::format("is {}x{}, the background_images {}x{}", inputsRead.target.width,
                                                      inputsRead.target.height, composite->width, composite->height));
        inputsRead.background = std::move(*composite);
        inputsRead.backgroundName = sequenceCompositeName(c.backgroundImages);
        for (const std::string& image : c.backgroundImages)
            if (!isModelFile(image)) inputs.push_back({fileOfImageName(image), "background image (auto)"});
    }
    c.options.progress = progressCallback<FitProgress>(
        c.progress,
        [](const FitProgress& p) {
            py::dict d;
            d["metaballs"] = p.metaballs;
            d["mse"] = p.mse;
            d["seconds"] = p.seconds;
            return d;
        },
        std::chrono::milliseconds(100));  // ten times a second: a fit reports after each metaball
    // init: a coherent fit from this Model (or model file), the frame before (fit --init).
    std::optional<Model> init;
    if (!c.init.is_none()) {
        py::object obj = c.init;
        if (!py::isinstance<Model>(obj)) obj = py::module_::import("nephele").attr("load")(py::str(obj));
        // A Model without ids gets them (1, 2, ... in order, as the first fit of a coherent run),
        // so that it and this fit match by identity in an animation.
        Model& given = obj.cast<Model&>();
        const uint32_t next = assignMissingIds(given.model.metaballs);
        given.nextId = std::max(given.nextId, next);
        init = given;
        FitOptions withStart = c.options;
        withStart.start = FitStart{};
        checkFitOptions(withStart);
        for (const FileRole& r : init->reads()) inputs.push_back({r.path, r.role + " (init)"});
    }
    FitResult result = runLong([&] {
        if (!init) return fitMetaballs(inputsRead, c.options);
        return fitFromModel(init->model, init->path.empty() ? std::string("init") : init->path, init->backgroundImage(),
                            inputsRead, c.options, std::max<uint32_t>(1, init->nextId));
    });
    auto m = std::make_unique<Model>();
    if (init) {
        m->nextId = std::max<uint32_t>(1, init->nextId);
        for (const Metaball& b : result.model.metaballs) m->nextId = std::max(m->nextId, b.id + 1);
    }
    m->target = inputsRead.target;
    m->report = fitReport(result, inputsRead);
    m->model = std::move(result.model);
    m->background = inputsRead.background;
    m->inputs = inputs;
    return m;
}

// ---------------------------------------------------------------------------------------------
// animate

// A generator of frames: the library's AnimationFrames, one render a step.
struct FrameIterator {
    std::shared_ptr<AnimationFrames> frames;
    int next = 0;
    int threads = 0;
    double memoryBudget = 8;
};

}  // namespace

PYBIND11_MODULE(nephele, m) {
    m.doc() =
        "nephele: volumetric metaball clouds from satellite images (Dobashi et al. 1999), over NumPy arrays and "
        "xarray DataArrays. See docs/python.md.";
    m.attr("__version__") = NEPHELE_VERSION;
    spdlog::set_level(spdlog::level::warn);

    // Error -> ValueError or OSError, UsageError -> ValueError, Interrupted -> KeyboardInterrupt.
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const Error& e) {
            const std::string msg = e.what();
            PyErr_SetString(isFileProblem(msg) ? PyExc_OSError : PyExc_ValueError, msg.c_str());
        } catch (const UsageError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const Interrupted&) {
            clearInterrupt();
            PyErr_SetNone(PyExc_KeyboardInterrupt);
        }
    });

    py::class_<Model>(m, "Model",
                      "A fitted cloud model: metaballs in source-image pixels (DESIGN.md, 'The model file').")
        .def_property_readonly("width", [](const Model& s) { return s.model.width; })
        .def_property_readonly("height", [](const Model& s) { return s.model.height; })
        .def_property_readonly("pixel_size_km", [](const Model& s) { return s.model.pixelSizeKm; })
        .def_property_readonly("base_height", [](const Model& s) { return s.model.baseHeight; })
        .def_property_readonly("vertical_scale", [](const Model& s) { return s.model.verticalScale; })
        .def_property_readonly("projection",
                               [](const Model& s) {
                                   return s.model.projection.isGeostationary() ? "geostationary"
                                          : s.model.projection.wraps()         ? "equirectangular"
                                                                               : "planar";
                               })
        .def_property_readonly(
            "metaballs",
            [](py::object self) {
                Model& s = self.cast<Model&>();
                // A view of the model's own metaballs (no copy), kept alive by the model.
                return py::array(metaballDtype(), {py::ssize_t(s.model.metaballs.size())},
                                 {py::ssize_t(sizeof(Metaball))}, s.model.metaballs.data(), self);
            },
            "The metaballs as a structured array (center[3], radius, density: float32; id: uint32, 0 where "
            "the metaball has none, as in independent fits), a view of the model's own: writing to it "
            "changes the model.")
        .def_property_readonly(
            "report", [](const Model& s) { return s.report ? toPython(*s.report) : py::object(py::none()); },
            "The fit's report (nephele fit --report), a dict; None for a model read from a file.")
        .def("__len__", [](const Model& s) { return s.model.metaballs.size(); })
        .def("__repr__",
             [](const Model& s) {
                 return fmt::format("<nephele.Model {}x{} px, {} metaballs, {:g} km/px>", s.model.width, s.model.height,
                                    s.model.metaballs.size(), s.model.pixelSizeKm);
             })
        .def(
            "synthesize",
            [](const Model& s, bool detail) {
                Image bg = s.backgroundImage();
                std::vector<float> out = runLong(
                    [&] { return detail ? synthesizeWithDetail(s.model, bg.pixels) : synthesize(s.model, bg.pixels); });
                return floatImage(s.model.width, s.model.height, out);
            },
            py::kw_only(), py::arg("detail") = true,
            "The synthesized image of Eq. 6, float32 (height, width): of the whole model, its detail field "
            "included (model version 2), or with detail=False of the metaballs alone.")
        .def_property_readonly(
            "detail",
            [](const Model& s) -> py::object {
                if (s.model.detail.empty()) return py::none();
                return floatImage(s.model.width, s.model.height, s.model.detail.factor);
            },
            "The detail field D (float32, height x width; model version 2): the factor on the metaball density "
            "of each pixel's column; None for a model of pure metaballs.")
        .def(
            "render",
            [](const Model& s, const std::string& ground, const std::string& output, int threads, double memoryBudget,
               const py::kwargs& kw) {
                RunScope scope(threads, memoryBudget);
                RenderRequest request = renderRequest(kw);
                if (!output.empty()) {
                    if (!hasExtension(output, ".png") && !hasExtension(output, ".exr"))
                        throw UsageError("-o must name a .png (tone-mapped) or .exr (linear) file");
                    std::vector<FileRole> reads = s.reads();
                    if (ground != "none") reads.push_back({ground, "ground (--ground)"});
                    refuseOverwrite(reads, {{output, "image"}});
                    checkOutputPath(output);
                }
                RenderOptions o = toRenderOptions(request, s.model);
                RenderResult r = runLong([&] {
                    RgbImage g = renderGround(s, ground);
                    RenderResult rr;
                    try {
                        rr = renderModel(s.model, g, o);
                    } catch (const Error& e) {
                        if (s.path.empty()) throw;
                        throw fileError(s.path, e.what());
                    }
                    if (!output.empty()) writeRender(output, rr.radiance, o.exposureEv);
                    return rr;
                });
                return rgbArray(r.radiance);
            },
            py::kw_only(), py::arg("ground") = "", py::arg("output") = "", py::arg("threads") = 0,
            py::arg("memory_budget") = double(kDefaultMemoryBudget) / double(kGiB),
            (std::string("Renders the clouds (Eq. 3-5): float32 (height, width, 3) linear radiance. Keywords are "
                         "nephele render's flags: ") +
             kRenderKeywords +
             "; output=PATH.exr|.png also writes the file as the CLI does. The ground defaults to the model's "
             "background.")
                .c_str())
        .def(
            "to_json",
            [](Model& s, const std::string& path) {
                std::vector<FileRole> outputs{{path, "model"}};
                if (s.background) outputs.push_back({backgroundFileFor(path), "model's background image"});
                refuseOverwrite(s.reads(), outputs);
                checkOutputPath(path);
                runLong([&] {
                    writeModelFiles(path, s.model, s.background);
                    return 0;
                });
            },
            py::arg("path"),
            "Writes the model file (JSON, and NAME.background.png beside it when Ib is an image), atomically.")
        .def(
            "export_vdb",
            [](const Model& s, const std::string& path, std::optional<float> voxelSize,
               std::optional<float> extinction) {
                if (!hasExtension(path, ".vdb")) throw UsageError("-o must name a .vdb file");
                refuseOverwrite(s.reads(), {{path, "volume"}});
                VdbExportOptions o;
                o.voxelKm = voxelSize;
                o.extinction = extinction;
                checkVdbExportOptions(o);
                VdbExportStats st = runLong([&] { return exportVdb(s.model, path, o); });
                py::dict d;
                d["active_voxels"] = st.activeVoxels;
                d["voxel_km"] = st.voxelKm;
                d["voxel_z_km"] = st.voxelZKm;
                d["max_density"] = st.maxDensity;
                d["extinction"] = st.extinction;
                d["max_extinction"] = st.maxExtinction;
                d["mass_kept"] = st.massKept;
                return d;
            },
            py::arg("path"), py::kw_only(), py::arg("voxel_size") = py::none(), py::arg("extinction") = py::none(),
            "Writes the extinction field (Eq. 1's density times extinction, 1/km; default: the renderer's default "
            "extinction) as an OpenVDB volume (nephele export); voxel_size gives cubic voxels (km, as OpenVDB's "
            "vdb_render needs); returns its statistics (mass_kept: the fraction of Eq. 1's integral the voxels keep).");

    m.def(
        "mosaic",
        [](py::sequence items, int width, double seam) {
            // Models or model files, as nephele mosaic takes them.
            std::vector<std::unique_ptr<Model>> read;
            std::vector<const Model*> models;
            for (py::handle item : items) {
                if (py::isinstance<Model>(item)) {
                    models.push_back(&item.cast<const Model&>());
                    continue;
                }
                const std::string path = py::str(item).cast<std::string>();
                auto s = std::make_unique<Model>();
                runLong([&] {
                    s->model = readModel(path);
                    s->background = loadBackground(s->model, path);
                    return 0;
                });
                s->path = path;
                models.push_back(s.get());
                read.push_back(std::move(s));
            }
            MosaicOptions o;
            o.width = width;
            o.seamDeg = seam;
            checkMosaicOptions(o);
            std::vector<Image> backgrounds;
            backgrounds.reserve(models.size());
            for (const Model* s : models) backgrounds.push_back(s->backgroundImage());
            std::vector<MosaicDisk> disks;
            for (size_t k = 0; k < models.size(); ++k)
                disks.push_back({&models[k]->model, &backgrounds[k],
                                 models[k]->path.empty() ? fmt::format("model {}", k + 1) : models[k]->path});
            MosaicResult r = runLong([&] { return mosaicDisks(disks, o); });
            auto out = std::make_unique<Model>();
            out->report = mosaicReport(r, o);
            out->model = std::move(r.model);
            out->background = std::move(r.background);
            for (const Model* s : models) {
                const std::vector<FileRole> f = s->reads();
                out->inputs.insert(out->inputs.end(), f.begin(), f.end());
            }
            return out;
        },
        py::arg("models"), py::kw_only(), py::arg("width") = MosaicOptions{}.width,
        py::arg("seam") = MosaicOptions{}.seamDeg,
        "Makes one whole-Earth Model of geostationary Models or model files (nephele mosaic): each point from the "
        "satellite that sees it most directly, seams blended over seam degrees of zenith angle; width 0: the finest "
        "disk's pixel size. Its report gives each disk's metaballs kept and the share of the Earth it leads.");

    m.def(
        "load",
        [](const std::string& path) {
            auto s = std::make_unique<Model>();
            runLong([&] {
                s->model = readModel(path);
                if (!s->model.synthesis.backgroundValue) s->background = loadBackground(s->model, path);
                return 0;
            });
            s->path = path;
            return s;
        },
        py::arg("path"), "Reads a model file written by nephele fit or Model.to_json.");

    m.def(
        "fit",
        [](py::object image, py::object mask, std::optional<double> pixelSizeKm, const std::string& method,
           std::optional<std::string> background, std::optional<float> backgroundValue, std::optional<float> threshold,
           double tolerance, int maxMetaballs, float maxRadius, std::optional<float> densityStep,
           std::optional<float> baseHeight, std::optional<float> verticalScale, int64_t maxPixels,
           const std::string& heights, py::object ir, std::optional<std::string> btUnits,
           std::optional<double> surfaceTemperature, double lapseRate, std::optional<double> tropopauseKm,
           bool noTropopauseCap, std::optional<std::string> projection, std::optional<double> lonWest, int threads,
           double memoryBudget, std::optional<std::string> name, const std::string& detail, py::object progress,
           py::object init, float detailNoise, float detailNoiseScale, uint32_t detailNoiseSeed,
           std::optional<std::string> colourTable, double colourTolerance, std::optional<double> subLon,
           std::optional<double> satHeight, std::optional<std::array<double, 3>> disk, std::optional<std::string> sweep,
           std::optional<std::array<double, 4>> mapBounds, std::vector<std::string> backgroundImages,
           std::optional<std::string> surfaceMap) {
            FitCall c;
            if (surfaceMap) c.spec.surfaceMap = *surfaceMap;
            c.backgroundImages = std::move(backgroundImages);
            // The colour table and the geostationary view, as nephele fit's flags of those names.
            if (colourTable) c.spec.colourTable = *colourTable;
            c.spec.colourTolerance = colourTolerance;
            c.spec.subLonDeg = subLon;
            if (satHeight) c.spec.projection.satHeightKm = *satHeight;
            c.spec.disk = disk;
            c.spec.sweep = sweep;
            c.spec.mapBounds = mapBounds;
            c.init = init;
            c.image = image;
            c.mask = mask;
            c.ir = ir;
            c.progress = progress;
            c.spec.pixelSizeKm = pixelSizeKm;
            c.options.method = parseFitMethod(method);
            if (background) c.spec.background = *background;
            if (background && backgroundValue) throw UsageError("--background-value excludes --background");
            c.options.backgroundValue = backgroundValue;
            c.options.threshold = threshold;
            c.options.detail = parseDetailMode(detail);
            c.options.noise = {detailNoise, detailNoiseScale, detailNoiseSeed};
            c.options.tolerance = tolerance;
            c.options.maxMetaballs = maxMetaballs;
            c.options.maxRadius = maxRadius;
            c.options.densityStep = densityStep;
            c.options.baseHeight = baseHeight;
            c.options.verticalScale = verticalScale;
            c.spec.load.maxPixels = maxPixels;
            if (heights == "ir") c.spec.heights = HeightsMode::ir;
            else if (heights != "base")
                throw UsageError(fmt::format("--heights must be base or ir, got '{}'", heights));
            c.btUnits = btUnits;
            c.spec.infrared.surfaceC = surfaceTemperature;
            c.spec.infrared.lapseRateKPerKm = lapseRate;
            c.spec.tropopause.km = tropopauseKm;
            c.spec.tropopause.cap = !noTropopauseCap;
            c.projection = projection;
            c.lonWest = lonWest;
            c.threads = threads;
            c.memoryBudget = memoryBudget;
            c.name = name;
            return runFit(c);
        },
        py::arg("image"), py::kw_only(), py::arg("mask") = py::none(), py::arg("pixel_size_km") = py::none(),
        py::arg("method") = toString(FitOptions{}.method), py::arg("background") = py::none(),
        py::arg("background_value") = py::none(), py::arg("threshold") = py::none(),
        py::arg("tolerance") = FitOptions{}.tolerance, py::arg("max_metaballs") = FitOptions{}.maxMetaballs,
        py::arg("max_radius") = FitOptions{}.maxRadius, py::arg("density_step") = py::none(),
        py::arg("base_height") = py::none(), py::arg("vertical_scale") = py::none(),
        py::arg("max_pixels") = LoadOptions{}.maxPixels, py::arg("heights") = "base", py::arg("ir") = py::none(),
        py::arg("bt_units") = py::none(), py::arg("surface_temperature") = py::none(),
        py::arg("lapse_rate") = InfraredOptions{}.lapseRateKPerKm, py::arg("tropopause_km") = py::none(),
        py::arg("no_tropopause_cap") = false, py::arg("projection") = py::none(), py::arg("lon_west") = py::none(),
        py::arg("threads") = 0, py::arg("memory_budget") = double(kDefaultMemoryBudget) / double(kGiB),
        py::arg("name") = py::none(), py::arg("detail") = toString(FitOptions{}.detail),
        py::arg("progress") = py::none(), py::arg("init") = py::none(),
        py::arg("detail_noise") = FitOptions{}.noise.amount, py::arg("detail_noise_scale") = FitOptions{}.noise.scaleKm,
        py::arg("detail_noise_seed") = FitOptions{}.noise.seed, py::arg("colour_table") = py::none(),
        py::arg("colour_tolerance") = FitInputSpec{}.colourTolerance, py::arg("sub_lon") = py::none(),
        py::arg("sat_height") = py::none(), py::arg("disk") = py::none(), py::arg("sweep") = py::none(),
        py::arg("map_bounds") = py::none(), py::arg("background_images") = std::vector<std::string>{},
        py::arg("surface_map") = py::none(),
        R"(Fits metaballs to one image (nephele fit; Sect. 2-3 of Dobashi et al. 1999) and returns a Model.

image: a 2-D array (any dtype, strides or order; NaN and Inf masked), an xarray DataArray
(x/y or lat/lon coordinates give the pixel size; a global 2:1 lat/lon grid the equirectangular
projection), or a file name as nephele fit takes it. Values follow the file reader's rules
(docs/input.md): uint8 v/255, uint16 v/65535, int16 (v+32768)/65535, other numbers mapped
linearly from their valid range to [0, 1].
mask: an array (non-zero = ignored, as --mask) or a file. The other keywords are nephele fit's
flags in snake_case with the same defaults (pixel_size_km is --pixel-size); name is the image's
name in messages and the model (default: the DataArray's name, else "array"); progress(dict)
is called at most ten times a second with metaballs, mse and seconds. init: a Model or model
file of the frame before (nephele fit --init): a coherent fit, its metaballs moved along the
flow and refined, keeping their ids (Model.metaballs["id"]); a Model without ids is given ids
1, 2, ... in its order first (so the two match by identity in nephele.animate).
projection="geostationary" fits a satellite's full disk along its lines of sight (sub_lon,
sat_height, disk=(cx, cy, r) in pixels, sweep "x" or "y", map_bounds=(west, south, east,
north) for a map of the disk: the flags of those names);
colour_table ("geoips-infrared" or a CSV file) and colour_tolerance invert a colour-enhanced
image, given as a file (docs/geostationary.md).
background="auto" with background_images=[files]: Ib is the per-pixel 10th percentile of those
images of the sequence (each read as the image is), as nephele animate --background auto fits
each of its images; nephele.animate passes its image files.)");

    m.def(
        "animate",
        [](py::sequence items, const std::string& flow, float flowInfluence, float matchDistance, int framesPerInterval,
           py::object frames, double intervalHours, std::string ground, std::optional<std::string> outDir, bool force,
           std::optional<std::string> video, double fps, py::object progress, int threads, double memoryBudget,
           bool independent, std::vector<std::string> times, bool writeModels, bool writeVdb,
           const py::kwargs& kw) -> py::object {
            // Fit keywords go to fit (for arrays and image files); the rest are render flags.
            py::kwargs fitKw, renderKw;
            static const std::vector<std::string> fitKeys{"mask",
                                                          "colour_table",
                                                          "colour_tolerance",
                                                          "sub_lon",
                                                          "sat_height",
                                                          "disk",
                                                          "sweep",
                                                          "map_bounds",
                                                          "pixel_size_km",
                                                          "method",
                                                          "background",
                                                          "background_value",
                                                          "background_images",
                                                          "surface_map",
                                                          "threshold",
                                                          "detail",
                                                          "tolerance",
                                                          "max_metaballs",
                                                          "max_radius",
                                                          "density_step",
                                                          "base_height",
                                                          "vertical_scale",
                                                          "max_pixels",
                                                          "heights",
                                                          "bt_units",
                                                          "surface_temperature",
                                                          "lapse_rate",
                                                          "tropopause_km",
                                                          "no_tropopause_cap",
                                                          "projection",
                                                          "lon_west",
                                                          "detail_noise",
                                                          "detail_noise_scale",
                                                          "detail_noise_seed"};
            for (auto [k, v] : kw) {
                std::string key = py::str(k).cast<std::string>();
                if (std::find(fitKeys.begin(), fitKeys.end(), key) != fitKeys.end()) fitKw[k] = v;
                else renderKw[k] = v;
            }
            // background="auto": every fit's Ib is the composite of the sequence's image files, as
            // nephele animate --background auto.
            if (fitKw.contains("background") && py::isinstance<py::str>(fitKw["background"]) &&
                fitKw["background"].cast<std::string>() == kBackgroundAuto && !fitKw.contains("background_images")) {
                std::vector<std::string> files;
                for (py::handle item : items) {
                    if (py::isinstance<Model>(item)) continue;
                    if (!py::isinstance<py::str>(item))
                        throw UsageError(
                            "background='auto' composites the sequence's image files; an array has no file: give "
                            "background=FILE (nephele background makes one) or fit the arrays first");
                    files.push_back(item.cast<std::string>());
                }
                fitKw["background_images"] = files;
            }
            RunScope scope(threads, memoryBudget);
            AnimationOptions ao;
            ao.flow = flow;
            ao.influence = flowInfluence;
            ao.matchDistance = matchDistance;
            ao.framesPerInterval = framesPerInterval;
            ao.intervalHours = intervalHours;
            ao.fps = fps;
            ao.force = force;
            ao.times = std::move(times);
            ao.models = writeModels;
            ao.vdb = writeVdb;
            if (!frames.is_none()) {
                auto ab = frames.cast<std::pair<int, int>>();
                ao.firstFrame = ab.first;
                ao.lastFrame = ab.second;
            }
            if (!outDir && (force || video || writeModels || writeVdb))
                throw UsageError(
                    "force, video, models and vdb go with out_dir (the frames written as nephele animate -o DIR)");
            if (outDir) ao.outDir = *outDir;
            if (video) ao.video = *video;
            checkAnimationOptions(ao);
            RenderRequest request = renderRequest(renderKw);
            checkRenderRequest(request);
            if (outDir) createOutputFolder(ao.outDir);

            // The models: given, read from model files, or fitted (arrays and image files).
            py::object fit = py::module_::import("nephele").attr("fit");
            std::vector<CloudModel> models;
            std::vector<std::string> names;
            std::vector<Image> backgrounds;
            std::vector<FileRole> reads;
            std::vector<FileRole> modelWrites;  // out_dir: image files fitted, as nephele animate writes them
            std::vector<py::object> fitted;
            int i = 0;
            bool anyFitted = false;
            py::object previous = py::none();
            for (py::handle item : items) {
                py::object obj = py::reinterpret_borrow<py::object>(item);
                const bool isPath = py::isinstance<py::str>(obj);
                if (!py::isinstance<Model>(obj)) {
                    if (isPath && isModelFile(obj.cast<std::string>())) {
                        obj = py::module_::import("nephele").attr("load")(obj);
                    } else if (independent) {
                        obj = fit(obj, **fitKw);
                    } else if (!previous.is_none()) {
                        obj = fit(obj, **fitKw, py::arg("init") = previous);  // coherent, as nephele animate
                    } else {
                        // The first fit of a coherent run: ids 1, 2, ... in order, as nephele animate gives them.
                        obj = fit(obj, **fitKw);
                        Model& first = obj.cast<Model&>();
                        first.nextId = assignMissingIds(first.model.metaballs);
                    }
                    anyFitted = true;
                }
                previous = obj;
                const Model& s = obj.cast<const Model&>();
                models.push_back(s.model);
                names.push_back(!s.path.empty() ? s.path
                                : isPath        ? item.cast<std::string>()
                                                : fmt::format("input {}", i));
                backgrounds.push_back(s.backgroundImage());
                for (const FileRole& r : s.reads()) reads.push_back({r.path, r.role + " of " + names.back()});
                if (outDir && isPath && s.path.empty())
                    modelWrites.push_back({sequenceModelPath(ao.outDir, names.back()), "model of " + names.back()});
                fitted.push_back(obj);
                ++i;
            }
            if (models.empty())
                throw Error("an animation needs at least two images or models, or one and a moving sun (--sun-path)");
            if (anyFitted) ao.fits = independent ? "independent" : "coherent";
            // The flicker measure, when every model was fitted here (their images are known).
            if (std::all_of(fitted.begin(), fitted.end(),
                            [](const py::object& o) { return o.cast<const Model&>().target.has_value(); }))
                for (const py::object& o : fitted) ao.sources.push_back(*o.cast<const Model&>().target);
            ao.render = toRenderOptions(request, models.front());
            Model first;
            first.model = models.front();
            first.background = backgrounds.front();
            RgbImage g = renderGround(first, ground);
            ao.progress = progressCallback<AnimationProgress>(
                progress,
                [](const AnimationProgress& p) {
                    py::dict d;
                    d["frame"] = p.frame;
                    d["done"] = p.done;
                    d["total"] = p.total;
                    d["seconds"] = p.seconds;
                    return d;
                },
                std::chrono::milliseconds(0));

            if (outDir) {
                // The files nephele animate -o DIR writes, by the library's renderAnimation: the fitted
                // image files' models DIR/NAME.model.json, the frames, animation.json and the video.
                if (ground != "none") reads.push_back({ground, "ground"});
                std::vector<FileRole> writes = animationOutputFiles(ao, names);
                writes.insert(writes.end(), modelWrites.begin(), modelWrites.end());
                refuseOverwrite(reads, writes);
                for (size_t k = 0, w = 0; k < fitted.size(); ++k) {
                    Model& s = fitted[k].cast<Model&>();
                    if (!(py::isinstance<py::str>(items[k]) && s.path.empty())) continue;
                    runLong([&] {
                        writeModelFiles(modelWrites[w++].path, s.model, s.background);
                        return 0;
                    });
                }
                runLong([&] { return renderAnimation(models, names, backgrounds, reads, g, ao); });
                return toPython(
                    nlohmann::json::parse(readFile((std::filesystem::path(ao.outDir) / "animation.json").string())));
            }
            auto af = runLong([&] {
                return std::make_shared<AnimationFrames>(std::move(models), std::move(names), std::move(backgrounds),
                                                         std::move(g), ao);
            });
            return py::cast(FrameIterator{af, af->firstFrame(), threads, memoryBudget});
        },
        py::arg("models_or_arrays"), py::kw_only(), py::arg("flow") = "auto",
        py::arg("flow_influence") = AnimationOptions{}.influence,
        py::arg("match_distance") = AnimationOptions{}.matchDistance,
        py::arg("frames_per_interval") = AnimationOptions{}.framesPerInterval, py::arg("frames") = py::none(),
        py::arg("interval_hours") = AnimationOptions{}.intervalHours, py::arg("ground") = "",
        py::arg("out_dir") = py::none(), py::arg("force") = false, py::arg("video") = py::none(),
        py::arg("fps") = AnimationOptions{}.fps, py::arg("progress") = py::none(), py::arg("threads") = 0,
        py::arg("memory_budget") = double(kDefaultMemoryBudget) / double(kGiB), py::arg("independent") = false,
        py::arg("times") = std::vector<std::string>{}, py::arg("models") = false, py::arg("vdb") = false,
        R"(An animation (nephele animate, Sect. 4) through a sequence of Models, model files, image
files or arrays (fitted with the fit keywords given). flow: FILE.json, FILE.svg or "auto"
(optical flow); frames=(A, B) as --frames A:B; the other keywords are nephele animate's flags
in snake_case and the render flags of Model.render.
Without out_dir: an iterator of frames, one float32 (height, width, 3) linear radiance array
a step. With out_dir=DIR: writes what nephele animate -o DIR writes (DIR/NAME.model.json for
each image file fitted, DIR/frame_NNNN.png, DIR/animation.json; video=FILE.mp4; models=True
and vdb=True each frame's model and volume as --models and --vdb; frames already there are
kept unless force) and returns animation.json as a dict. times=["YYYYMMDD_HHMMZ", ...] as
--times: one stamp an input, for names without them.
progress(dict) is called after each frame with frame, done, total (the frames of the range)
and seconds (that frame's render); an exception it raises stops the animation.)");

    py::class_<FrameIterator>(m, "Frames", "An iterator over an animation's frames (nephele.animate).")
        .def("__iter__", [](FrameIterator& it) -> FrameIterator& { return it; })
        .def("__len__", [](const FrameIterator& it) { return it.frames->lastFrame() - it.frames->firstFrame() + 1; })
        .def_property_readonly("first_frame", [](const FrameIterator& it) { return it.frames->firstFrame(); })
        .def("__next__", [](FrameIterator& it) {
            if (it.next > it.frames->lastFrame()) throw py::stop_iteration();
            RunScope scope(it.threads, it.memoryBudget);
            const int f = it.next++;
            RenderResult r = runLong([&] { return it.frames->render(f); });
            return rgbArray(r.radiance);
        });
}
