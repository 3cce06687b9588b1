#include "nephele/core/model.h"

#include "nephele/util/base64.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "nephele/util/limits.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <istream>
#include <ostream>
#include <sstream>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace nephele {

using nlohmann::json;

namespace {

constexpr const char* kDetailType = "column_factor";
constexpr const char* kDetailEncoding = "uint16le-base64";

json detailJson(const DetailField& d) {
    std::vector<uint8_t> bytes(d.factor.size() * 2);
    for (size_t i = 0; i < d.factor.size(); ++i) {
        const float code = std::clamp(std::round(d.factor[i] / kDetailStep), 0.0f, 65535.0f);
        const auto v = uint16_t(code);
        bytes[2 * i] = uint8_t(v & 0xff);
        bytes[2 * i + 1] = uint8_t(v >> 8);
    }
    return {{"type", kDetailType}, {"encoding", kDetailEncoding}, {"step", kDetailStep}, {"data", base64Encode(bytes)}};
}

// A float as the double of its shortest decimal that reads back as the same float, so that the
// file holds "1411.1871" rather than the float's exact binary value "1411.1871337890625": the
// Irma model's metaballs take a quarter less text (0.96 -> 0.72 MB), and read back bit for bit.
// (Checked: where the double's rounding back to float would not give f, f's own value.)
json floatJson(float f) {
    char text[32];
    const auto end = std::to_chars(text, text + sizeof text, f).ptr;
    double d = 0;
    std::from_chars(text, end, d);
    return float(d) == f ? d : double(f);
}

json toJson(const CloudModel& m) {
    json background = m.synthesis.backgroundValue ? json{{"value", *m.synthesis.backgroundValue}}
                                                  : json{{"image", m.synthesis.backgroundImage}};
    json balls = json::array();
    for (const Metaball& b : m.metaballs) {
        json ball{{"center", {floatJson(b.center[0]), floatJson(b.center[1]), floatJson(b.center[2])}},
                  {"radius", floatJson(b.radius)},
                  {"density", floatJson(b.density)}};
        if (b.id != 0) ball["id"] = b.id;
        balls.push_back(std::move(ball));
    }
    json out{
        {"format", kModelFormat},
        {"version", modelVersion(m)},
        {"width", m.width},
        {"height", m.height},
        {"pixel_size_km", m.pixelSizeKm},
        {"base_height", m.baseHeight},
        {"vertical_scale", m.verticalScale},
        {"synthesis", {{"kappa1", m.synthesis.kappa1}, {"gain", m.synthesis.gain}, {"background", background}}},
        {"source", {{"image", m.source.image}, {"method", m.source.method}, {"threshold", m.source.threshold}}},
        {"metaballs", balls},
    };
    if (m.projection.kind == MapProjection::Kind::equirectangular)
        out["projection"] = {{"type", "equirectangular"}, {"lon_west", m.projection.lonWestDeg}};
    if (m.projection.isGeostationary())
        out["projection"] = {
            {"type", "geostationary"},
            {"sub_lon", m.projection.subLonDeg},
            {"satellite_height_km", m.projection.satHeightKm},
            {"disk", {m.projection.diskCx, m.projection.diskCy, m.projection.diskRadiusPx}},
            {"sweep", m.projection.sweepX ? "x" : "y"},
        };
    if (!m.detail.empty()) out["detail"] = detailJson(m.detail);
    if (m.noise.active())
        out["detail_noise"] = {{"amount", m.noise.amount}, {"scale_km", m.noise.scaleKm}, {"seed", m.noise.seed}};
    return out;
}

// Typed access with messages that name the key.
struct Reader {
    const std::string& name;

    const json& get(const json& obj, const char* key, const std::string& where) const {
        if (!obj.is_object() || !obj.contains(key))
            throw fileError(name, fmt::format("missing key '{}{}'", where, key));
        return obj.at(key);
    }
    double number(const json& obj, const char* key, const std::string& where = "") const {
        const json& v = get(obj, key, where);
        if (!v.is_number())
            throw fileError(name, fmt::format("'{}{}' must be a number, found {}", where, key, v.type_name()));
        double d = v.get<double>();
        if (!std::isfinite(d)) throw fileError(name, fmt::format("'{}{}' must be finite", where, key));
        return d;
    }
    int integer(const json& obj, const char* key) const {
        const json& v = get(obj, key, "");
        if (!v.is_number_integer()) throw fileError(name, fmt::format("'{}' must be an integer", key));
        const bool fits = v.is_number_unsigned() ? v.get<uint64_t>() <= uint64_t(INT32_MAX)
                                                 : v.get<int64_t>() >= INT32_MIN && v.get<int64_t>() <= INT32_MAX;
        if (!fits) throw fileError(name, fmt::format("'{}' is {}, out of range", key, v.dump()));
        return v.get<int>();
    }
};

DetailField readDetail(const Reader& r, const json& d, const CloudModel& m) {
    const std::string& name = r.name;
    const json& type = r.get(d, "type", "detail.");
    if (type != kDetailType)
        throw fileError(name, fmt::format("'detail.type' is {}; expected \"{}\"", type.dump(), kDetailType));
    const json& encoding = r.get(d, "encoding", "detail.");
    if (encoding != kDetailEncoding)
        throw fileError(name,
                        fmt::format("'detail.encoding' is {}; expected \"{}\"", encoding.dump(), kDetailEncoding));
    const double step = r.number(d, "step", "detail.");
    if (!(step > 0 && step * 65535.0 <= 1024.0))
        throw fileError(name, fmt::format("'detail.step' is {}; it must be > 0 and at most 1024 / 65535", step));
    const json& data = r.get(d, "data", "detail.");
    if (!data.is_string()) throw fileError(name, "'detail.data' must be a base64 string");
    const std::string& text = data.get_ref<const std::string&>();
    const size_t pixels = size_t(m.width) * size_t(m.height);
    // Checked before decoding: a short or long field is a corrupt file, whatever it decodes to.
    if (text.size() != (pixels * 2 + 2) / 3 * 4)
        throw fileError(name, fmt::format("'detail.data' holds {} base64 characters; a {}x{} model needs {}",
                                          text.size(), m.width, m.height, (pixels * 2 + 2) / 3 * 4));
    std::optional<std::vector<uint8_t>> bytes = base64Decode(text);
    if (!bytes) throw fileError(name, "'detail.data' is not valid base64");
    DetailField out;
    out.factor.resize(pixels);
    // As quantiseDetail computes it (code times the single-precision step), so a model read back
    // holds the very factors the fit measured.
    const float stepF = float(step);
    for (size_t i = 0; i < pixels; ++i)
        out.factor[i] = float(uint16_t((*bytes)[2 * i] | (*bytes)[2 * i + 1] << 8)) * stepF;
    return out;
}

DetailNoise readDetailNoise(const Reader& r, const json& d) {
    const std::string& name = r.name;
    DetailNoise out;
    out.amount = float(r.number(d, "amount", "detail_noise."));
    if (!(out.amount >= 0 && out.amount <= 1))
        throw fileError(name, fmt::format("'detail_noise.amount' is {}; it must be in [0, 1]", out.amount));
    out.scaleKm = float(r.number(d, "scale_km", "detail_noise."));
    if (!(out.scaleKm >= 0 && out.scaleKm <= 1000))
        throw fileError(
            name, fmt::format("'detail_noise.scale_km' is {}; it must be in [0, 1000] (0: half a pixel)", out.scaleKm));
    const json& seed = r.get(d, "seed", "detail_noise.");
    if (!seed.is_number_unsigned() || seed.get<uint64_t>() > UINT32_MAX)
        throw fileError(
            name, fmt::format("'detail_noise.seed' is {}; it must be an integer in [0, 4294967295]", seed.dump()));
    out.seed = uint32_t(seed.get<uint64_t>());
    return out;
}

CloudModel fromJson(const json& j, const std::string& name) {
    Reader r{name};
    if (!j.is_object()) throw fileError(name, "not a nephele model: the top level is not a JSON object");
    const json& format = r.get(j, "format", "");
    if (!format.is_string() || format.get<std::string>() != kModelFormat)
        throw fileError(
            name, fmt::format("not a nephele model: 'format' is {}, expected \"{}\"", format.dump(), kModelFormat));
    int version = r.integer(j, "version");
    if (version < 1 || version > kModelVersion)
        throw fileError(name, fmt::format("model version {} is not supported (this nephele reads versions 1 to {})",
                                          version, kModelVersion));

    CloudModel m;
    m.width = r.integer(j, "width");
    m.height = r.integer(j, "height");
    if (m.width <= 0 || m.height <= 0)
        throw fileError(name, fmt::format("image size {}x{} is not positive", m.width, m.height));
    if (int64_t(m.width) * m.height > kMaxModelPixels)
        throw fileError(
            name, fmt::format("image size {}x{} is over the limit of {} pixels", m.width, m.height, kMaxModelPixels));
    m.pixelSizeKm = r.number(j, "pixel_size_km");
    // The Earth's circumference is 40,075 km: a pixel cannot be wider.
    if (!(m.pixelSizeKm > 0 && m.pixelSizeKm <= 40075))
        throw fileError(name, fmt::format("'pixel_size_km' is {}; it must be > 0 and at most 40075", m.pixelSizeKm));
    const float extent = float(std::max(m.width, m.height));
    m.baseHeight = float(r.number(j, "base_height"));
    if (std::abs(m.baseHeight) > extent)
        throw fileError(name,
                        fmt::format("'base_height' is {} pixels, beyond the image's size of {}", m.baseHeight, extent));
    m.verticalScale = float(r.number(j, "vertical_scale"));
    if (!(m.verticalScale > 0 && m.verticalScale <= 100))
        throw fileError(name, fmt::format("'vertical_scale' is {}; it must be > 0 and at most 100", m.verticalScale));

    const json& syn = r.get(j, "synthesis", "");
    m.synthesis.kappa1 = float(r.number(syn, "kappa1", "synthesis."));
    m.synthesis.gain = float(r.number(syn, "gain", "synthesis."));
    if (!std::isfinite(m.synthesis.kappa1) || !std::isfinite(m.synthesis.gain))
        throw fileError(name, "'synthesis.kappa1' and 'synthesis.gain' must be finite single-precision numbers");
    const json& bg = r.get(syn, "background", "synthesis.");
    if (bg.is_object() && bg.contains("value")) {
        m.synthesis.backgroundValue = float(r.number(bg, "value", "synthesis.background."));
    } else if (bg.is_object() && bg.contains("image") && bg.at("image").is_string() &&
               !bg.at("image").get<std::string>().empty()) {
        m.synthesis.backgroundImage = bg.at("image").get<std::string>();
    } else {
        throw fileError(name, "'synthesis.background' must be {\"value\": v} or {\"image\": \"path\"}");
    }

    if (j.contains("source") && j.at("source").is_object()) {
        const json& s = j.at("source");
        if (s.contains("image") && s.at("image").is_string()) m.source.image = s.at("image").get<std::string>();
        if (s.contains("method") && s.at("method").is_string()) m.source.method = s.at("method").get<std::string>();
        if (s.contains("threshold") && s.at("threshold").is_number())
            m.source.threshold = s.at("threshold").get<float>();
    }

    if (j.contains("projection")) {
        const json& p = j.at("projection");
        const json& type = r.get(p, "type", "projection.");
        if (type == "equirectangular") {
            m.projection.kind = MapProjection::Kind::equirectangular;
            m.projection.lonWestDeg = r.number(p, "lon_west", "projection.");
            if (std::abs(m.projection.lonWestDeg) > 360)
                throw fileError(name, "'projection.lon_west' must be within -360 .. 360 degrees");
            if (std::abs(m.width - 2 * m.height) > 1)
                throw fileError(name, fmt::format("an equirectangular model is a 2:1 whole-Earth map; {}x{} is not",
                                                  m.width, m.height));
        } else if (type == "geostationary") {
            // A satellite's full disk (docs/geostationary.md); the metaballs are in its pixels.
            MapProjection& g = m.projection;
            g.kind = MapProjection::Kind::geostationary;
            g.subLonDeg = r.number(p, "sub_lon", "projection.");
            g.satHeightKm = r.number(p, "satellite_height_km", "projection.");
            const json& disk = r.get(p, "disk", "projection.");
            if (!disk.is_array() || disk.size() != 3 || !disk[0].is_number() || !disk[1].is_number() ||
                !disk[2].is_number())
                throw fileError(name, "'projection.disk' must be [cx, cy, radius] in pixels");
            g.diskCx = disk[0].get<double>();
            g.diskCy = disk[1].get<double>();
            g.diskRadiusPx = disk[2].get<double>();
            if (p.contains("sweep")) {  // optional: y (Meteosat, Himawari) when absent
                const json& sweep = p.at("sweep");
                if (sweep != "x" && sweep != "y")
                    throw fileError(name,
                                    fmt::format("'projection.sweep' is {}; expected \"x\" or \"y\"", sweep.dump()));
                g.sweepX = sweep == "x";
            }
            if (std::abs(g.subLonDeg) > 360)
                throw fileError(name, "'projection.sub_lon' must be within -360 .. 360 degrees");
            if (!(g.satHeightKm >= 100 && g.satHeightKm <= 1e6))
                throw fileError(
                    name, fmt::format("'projection.satellite_height_km' must be 100 .. 1e6 km, got {}", g.satHeightKm));
            if (!(std::isfinite(g.diskCx) && std::isfinite(g.diskCy) && g.diskRadiusPx >= 1 && g.diskRadiusPx < 1e6 &&
                  std::abs(g.diskCx) < 1e7 && std::abs(g.diskCy) < 1e7))
                throw fileError(name, "'projection.disk' must be finite pixels with a radius of at least 1");
        } else if (type != "planar") {
            throw fileError(name, fmt::format("'projection.type' is {}; expected \"planar\", \"equirectangular\" or "
                                              "\"geostationary\"",
                                              type.dump()));
        }
    }

    const json& balls = r.get(j, "metaballs", "");
    if (!balls.is_array()) throw fileError(name, "'metaballs' must be an array");
    m.metaballs.reserve(balls.size());
    for (size_t i = 0; i < balls.size(); ++i) {
        const json& b = balls[i];
        std::string where = fmt::format("metaballs[{}].", i);
        const json& c = r.get(b, "center", where);
        if (!c.is_array() || c.size() != 3 || !c[0].is_number() || !c[1].is_number() || !c[2].is_number())
            throw fileError(name, fmt::format("'{}center' must be an array of 3 numbers", where));
        Metaball ball;
        for (int k = 0; k < 3; ++k) {
            double v = c[k].get<double>();
            if (!std::isfinite(v)) throw fileError(name, fmt::format("'{}center' must be finite", where));
            ball.center[k] = float(v);
        }
        // Metaballs live over the image: their centres within one image size of it, their radii
        // at most its size. Anything else is a corrupt file, not a cloud.
        const float lo[3] = {-float(m.width), -float(m.height), -extent};
        const float hi[3] = {2.0f * float(m.width), 2.0f * float(m.height), extent};
        for (int k = 0; k < 3; ++k)
            if (!(ball.center[k] >= lo[k] && ball.center[k] <= hi[k]))
                throw fileError(name, fmt::format("'{}center' [{}, {}, {}] is far outside the {}x{} image", where,
                                                  ball.center[0], ball.center[1], ball.center[2], m.width, m.height));
        ball.radius = float(r.number(b, "radius", where));
        ball.density = float(r.number(b, "density", where));
        if (!(ball.radius > 0 && ball.radius <= extent))
            throw fileError(name, fmt::format("'{}radius' is {}; it must be > 0 and at most the image's size {}", where,
                                              ball.radius, extent));
        if (!(ball.density >= 0 && std::isfinite(ball.density)))
            throw fileError(name, fmt::format("'{}density' is {}; it must be finite and >= 0", where, ball.density));
        if (b.contains("id")) {
            if (version < 3)
                throw fileError(name,
                                fmt::format("'{}id' needs model version 3; this file says version {}", where, version));
            const json& id = b.at("id");
            const bool inRange = id.is_number_unsigned()  ? id.get<uint64_t>() >= 1 && id.get<uint64_t>() <= UINT32_MAX
                                 : id.is_number_integer() ? id.get<int64_t>() >= 1 && id.get<int64_t>() <= UINT32_MAX
                                                          : false;
            if (!inRange)
                throw fileError(name, fmt::format("'{}id' is {}; it must be an integer from 1 to {}", where, id.dump(),
                                                  UINT32_MAX));
            ball.id = id.get<uint32_t>();
        }
        m.metaballs.push_back(ball);
    }
    // Ids name one metaball each.
    {
        std::vector<std::pair<uint32_t, size_t>> ids;
        for (size_t i = 0; i < m.metaballs.size(); ++i)
            if (m.metaballs[i].id != 0) ids.push_back({m.metaballs[i].id, i});
        std::sort(ids.begin(), ids.end());
        for (size_t k = 1; k < ids.size(); ++k)
            if (ids[k].first == ids[k - 1].first)
                throw fileError(name, fmt::format("'metaballs[{}].id' {} is also metaballs[{}]'s: ids must be unique",
                                                  ids[k].second, ids[k].first, ids[k - 1].second));
    }

    if (j.contains("detail")) {
        if (version < 2) throw fileError(name, "'detail' needs model version 2; this file says version 1");
        m.detail = readDetail(r, j.at("detail"), m);
    }
    if (j.contains("detail_noise")) {
        if (version < 2) throw fileError(name, "'detail_noise' needs model version 2; this file says version 1");
        m.noise = readDetailNoise(r, j.at("detail_noise"));
    }
    return m;
}

}  // namespace

std::vector<Metaball> wrappedMetaballs(const CloudModel& model) {
    std::vector<Metaball> out = model.metaballs;
    if (!model.projection.wraps()) return out;
    const float w = float(model.width);
    for (const Metaball& m : model.metaballs) {
        if (m.center[0] - m.radius < 0)
            out.push_back({{m.center[0] + w, m.center[1], m.center[2]}, m.radius, m.density});
        if (m.center[0] + m.radius > w)
            out.push_back({{m.center[0] - w, m.center[1], m.center[2]}, m.radius, m.density});
    }
    return out;
}

float quantiseDetail(float d) {
    if (std::isnan(d)) return 1.0f;
    return std::round(std::clamp(d, 0.0f, kDetailMaxFactor) / kDetailStep) * kDetailStep;
}

int modelVersion(const CloudModel& model) {
    for (const Metaball& b : model.metaballs)
        if (b.id != 0) return 3;
    return model.detail.empty() && !model.noise.active() ? 1 : 2;
}

float noiseScaleKm(const DetailNoise& noise, double pixelSizeKm) {
    return noise.scaleKm > 0 ? noise.scaleKm : float(0.5 * pixelSizeKm);
}

float detailAt(const CloudModel& model, float x, float y) {
    if (model.detail.empty()) return 1.0f;
    const int w = model.width, h = model.height;
    // Beyond the image nothing was observed: the metaballs' tails there stay as they are.
    if (!(y >= 0.0f && y <= float(h)) || (!model.projection.wraps() && !(x >= 0.0f && x <= float(w)))) return 1.0f;
    const float fx = x - 0.5f, fy = std::clamp(y - 0.5f, 0.0f, float(h - 1));
    const int j0 = std::min(int(fy), h - 1), j1 = std::min(j0 + 1, h - 1);
    const float ty = fy - float(j0);
    int i0, i1;
    float tx;
    if (model.projection.wraps()) {
        const float fl = std::floor(fx);
        tx = fx - fl;
        i0 = int(fl) % w;
        if (i0 < 0) i0 += w;
        i1 = (i0 + 1) % w;
    } else {
        const float cx = std::clamp(fx, 0.0f, float(w - 1));
        i0 = std::min(int(cx), w - 1);
        i1 = std::min(i0 + 1, w - 1);
        tx = cx - float(i0);
    }
    const float* d = model.detail.factor.data();
    const size_t r0 = size_t(j0) * size_t(w), r1 = size_t(j1) * size_t(w);
    const float a = d[r0 + size_t(i0)] + tx * (d[r0 + size_t(i1)] - d[r0 + size_t(i0)]);
    const float b = d[r1 + size_t(i0)] + tx * (d[r1 + size_t(i1)] - d[r1 + size_t(i0)]);
    return a + ty * (b - a);
}

void writeModel(std::ostream& out, const CloudModel& model) { out << toJson(model).dump(1) << '\n'; }

void writeModel(const std::string& path, const CloudModel& model) {
    writeFileAtomic(path, toJson(model).dump(1) + '\n');  // the text once, not copied through a stream
}

namespace {

// The model in JSON text or a stream (json::parse takes either), with its parse errors named.
template <typename Source>
CloudModel parseModel(Source&& source, const std::string& name) {
    json j;
    try {
        j = json::parse(std::forward<Source>(source));
    } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers such as 1e999
        std::string what = e.what();
        // nlohmann prefixes "[json.exception.parse_error.101] parse error at ..."; keep the rest.
        size_t pos = what.find("] ");
        throw fileError(name, "not valid JSON: " + (pos == std::string::npos ? what : what.substr(pos + 2)));
    }
    return fromJson(j, name);
}

}  // namespace

CloudModel readModel(std::istream& in, const std::string& name) { return parseModel(in, name); }

CloudModel readModel(const std::string& path) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    // The parsed JSON tree takes about 6 times the text (measured on fitted models, README).
    if (!ec) requireMemory(fmt::format("reading {} ({})", path, formatBytes(size)), uint64_t(size) * 6 + (1 << 20));
    std::string text = readFile(path);
    if (text.empty()) throw fileError(path, "file is empty");
    return parseModel(text, path);  // from the text: no second copy in a stream
}

}  // namespace nephele
