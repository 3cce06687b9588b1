#include "nephele/io/flow_file.h"

#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <istream>
#include <limits>
#include <numbers>
#include <sstream>
#include <utility>

#include <fmt/format.h>
#include <tinyxml2.h>
#include <nlohmann/json.hpp>

namespace nephele {

namespace {

Vec2 add(Vec2 a, Vec2 b) { return {a[0] + b[0], a[1] + b[1]}; }
Vec2 scale(Vec2 a, float s) { return {a[0] * s, a[1] * s}; }

Bezier line(Vec2 a, Vec2 b) {
    return {{a, add(a, scale({b[0] - a[0], b[1] - a[1]}, 1.0f / 3)),
             add(a, scale({b[0] - a[0], b[1] - a[1]}, 2.0f / 3)), b}};
}

// A 2-D affine map x' = a x + c y + e, y' = b x + d y + f (SVG's matrix order).
struct Affine {
    double a = 1, b = 0, c = 0, d = 1, e = 0, f = 0;
    Vec2 apply(Vec2 p) const { return {float(a * p[0] + c * p[1] + e), float(b * p[0] + d * p[1] + f)}; }
    Affine then(const Affine& o) const {  // o after this
        return {o.a * a + o.c * b, o.b * a + o.d * b,       o.a * c + o.c * d,
                o.b * c + o.d * d, o.a * e + o.c * f + o.e, o.b * e + o.d * f + o.f};
    }
};

std::vector<double> numbersIn(const std::string& s) {
    std::vector<double> out;
    const char* p = s.c_str();
    while (*p) {
        if (std::isdigit(static_cast<unsigned char>(*p)) || *p == '-' || *p == '+' || *p == '.') {
            char* end = nullptr;
            double v = std::strtod(p, &end);
            if (end == p) {
                ++p;
                continue;
            }
            out.push_back(v);
            p = end;
        } else {
            ++p;
        }
    }
    return out;
}

// SVG transform attribute: translate, scale, rotate (about the origin) and matrix, composed.
Affine parseTransform(const char* text, const std::string& name) {
    Affine m;
    if (!text) return m;
    std::string s = text;
    size_t pos = 0;
    while (pos < s.size()) {
        size_t open = s.find('(', pos);
        if (open == std::string::npos) break;
        size_t close = s.find(')', open);
        if (close == std::string::npos) throw fileError(name, fmt::format("bad transform '{}'", s));
        std::string fn = s.substr(pos, open - pos);
        fn.erase(std::remove_if(fn.begin(), fn.end(), [](unsigned char ch) { return std::isspace(ch) || ch == ','; }),
                 fn.end());
        std::vector<double> v = numbersIn(s.substr(open + 1, close - open - 1));
        Affine t;
        if (fn == "translate" && !v.empty()) {
            t.e = v[0];
            t.f = v.size() > 1 ? v[1] : 0;
        } else if (fn == "scale" && !v.empty()) {
            t.a = v[0];
            t.d = v.size() > 1 ? v[1] : v[0];
        } else if (fn == "rotate" && v.size() == 1) {
            double r = v[0] * std::numbers::pi / 180;
            t = {std::cos(r), std::sin(r), -std::sin(r), std::cos(r), 0, 0};
        } else if (fn == "matrix" && v.size() == 6) {
            t = {v[0], v[1], v[2], v[3], v[4], v[5]};
        } else {
            throw fileError(name, fmt::format("unsupported SVG transform '{}'", s.substr(pos, close - pos + 1)));
        }
        m = t.then(m);  // the rightmost transform applies first
        pos = close + 1;
    }
    return m;
}

void collectPaths(const tinyxml2::XMLElement* e, const Affine& parent, const std::string& name,
                  std::vector<std::pair<std::string, Affine>>& out) {
    for (; e; e = e->NextSiblingElement()) {
        Affine m = parseTransform(e->Attribute("transform"), name).then(parent);
        std::string tag = e->Name();
        if (auto colon = tag.find(':'); colon != std::string::npos) tag = tag.substr(colon + 1);
        if (tag == "path") {
            const char* d = e->Attribute("d");
            if (d) out.emplace_back(d, m);
        } else if (tag == "defs" || tag == "clipPath" || tag == "mask") {
            continue;
        }
        collectPaths(e->FirstChildElement(), m, name, out);
    }
}

}  // namespace

std::vector<FlowCurve> readFlowJson(std::istream& in, const std::string& name) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        std::string what = e.what();
        size_t pos = what.find("] ");
        throw fileError(name, "not valid JSON: " + (pos == std::string::npos ? what : what.substr(pos + 2)));
    }
    if (!j.is_object() || !j.contains("format") || !j["format"].is_string() ||
        j["format"].get<std::string>() != "nephele.flow")
        throw fileError(name, "not a nephele flow file: expected \"format\": \"nephele.flow\"");
    if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() != 1)
        throw fileError(name, "flow file version must be 1");
    if (!j.contains("curves") || !j["curves"].is_array() || j["curves"].empty())
        throw fileError(name, "'curves' must be a non-empty array of curves");
    std::vector<FlowCurve> out;
    for (size_t c = 0; c < j["curves"].size(); ++c) {
        const auto& pts = j["curves"][c];
        if (!pts.is_array() || pts.size() < 4 || (pts.size() - 1) % 3 != 0)
            throw fileError(name, fmt::format("curves[{}] must hold 3n + 1 points (n >= 1 cubic segments)", c));
        std::vector<Vec2> p;
        for (size_t k = 0; k < pts.size(); ++k) {
            const auto& xy = pts[k];
            if (!xy.is_array() || xy.size() != 2 || !xy[0].is_number() || !xy[1].is_number())
                throw fileError(name, fmt::format("curves[{}][{}] must be [x, y]", c, k));
            double x = xy[0].get<double>(), y = xy[1].get<double>();
            if (!std::isfinite(float(x)) || !std::isfinite(float(y)))
                throw fileError(name, fmt::format("curves[{}][{}] is not finite", c, k));
            p.push_back({float(x), float(y)});
        }
        std::vector<Bezier> segments;
        for (size_t s = 0; s + 3 < p.size(); s += 3) segments.push_back({{p[s], p[s + 1], p[s + 2], p[s + 3]}});
        out.emplace_back(std::move(segments));  // one curve of Eq. 9-10
    }
    return out;
}

std::vector<FlowCurve> readFlowJson(const std::string& path) {
    std::string text = readFile(path);
    std::istringstream in(text);
    return readFlowJson(in, path);
}

std::vector<Bezier> parseSvgPath(const std::string& d) {
    std::vector<Bezier> out;
    size_t i = 0;
    auto skip = [&] {
        while (i < d.size() && (std::isspace(static_cast<unsigned char>(d[i])) || d[i] == ',')) ++i;
    };
    auto number = [&]() -> float {
        skip();
        const char* start = d.c_str() + i;
        char* end = nullptr;
        double v = std::strtod(start, &end);
        if (end == start || !std::isfinite(v)) throw Error(fmt::format("bad number in SVG path at offset {}", i));
        i += size_t(end - start);
        return float(v);
    };
    auto hasNumber = [&] {
        skip();
        return i < d.size() &&
               (std::isdigit(static_cast<unsigned char>(d[i])) || d[i] == '-' || d[i] == '+' || d[i] == '.');
    };
    Vec2 cur{0, 0}, start{0, 0}, lastCtrl{0, 0};
    char cmd = 0, prev = 0;
    while (true) {
        skip();
        if (i >= d.size()) break;
        if (std::isalpha(static_cast<unsigned char>(d[i]))) {
            cmd = d[i++];
        } else if (!cmd) {
            throw Error("SVG path must start with a command (M)");
        }
        bool rel = std::islower(static_cast<unsigned char>(cmd));
        char up = char(std::toupper(static_cast<unsigned char>(cmd)));
        auto pt = [&] {
            float x = number(), y = number();
            return rel ? Vec2{cur[0] + x, cur[1] + y} : Vec2{x, y};
        };
        switch (up) {
            case 'M':
                cur = start = pt();
                cmd = rel ? 'l' : 'L';  // further pairs are lines
                break;
            case 'L': {
                Vec2 p = pt();
                out.push_back(line(cur, p));
                cur = p;
                break;
            }
            case 'H': {
                float x = number();
                Vec2 p{rel ? cur[0] + x : x, cur[1]};
                out.push_back(line(cur, p));
                cur = p;
                break;
            }
            case 'V': {
                float y = number();
                Vec2 p{cur[0], rel ? cur[1] + y : y};
                out.push_back(line(cur, p));
                cur = p;
                break;
            }
            case 'C': {
                Vec2 a = pt(), b = pt(), p = pt();
                out.push_back({{cur, a, b, p}});
                lastCtrl = b;
                cur = p;
                break;
            }
            case 'S': {
                char pu = char(std::toupper(static_cast<unsigned char>(prev)));
                Vec2 a = (pu == 'C' || pu == 'S') ? Vec2{2 * cur[0] - lastCtrl[0], 2 * cur[1] - lastCtrl[1]} : cur;
                Vec2 b = pt(), p = pt();
                out.push_back({{cur, a, b, p}});
                lastCtrl = b;
                cur = p;
                break;
            }
            case 'Z':
                if (cur != start) out.push_back(line(cur, start));
                cur = start;
                break;
            default:
                throw Error(fmt::format("SVG path command '{}' is not supported (use M, L, H, V, C, S, Z)", cmd));
        }
        prev = up == 'M' ? 'M' : cmd;
        if (up == 'Z') cmd = 0;
        if (up != 'Z' && !hasNumber() && i < d.size() && !std::isalpha(static_cast<unsigned char>(d[i])))
            throw Error(fmt::format("unexpected '{}' in SVG path", d[i]));
    }
    return out;
}

std::vector<FlowCurve> readFlowSvgText(const std::string& text, const std::string& name, int W, int H) {
    tinyxml2::XMLDocument doc;
    if (doc.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS)
        throw fileError(name, std::string("not valid XML: ") + (doc.ErrorStr() ? doc.ErrorStr() : "parse error"));
    const tinyxml2::XMLElement* svg = doc.RootElement();
    if (!svg || std::string(svg->Name()).find("svg") == std::string::npos)
        throw fileError(name, "not an SVG file (no <svg> root)");
    // The drawing's coordinates to image pixels: the viewBox (or width/height) spans the image.
    Affine toImage;
    if (const char* vb = svg->Attribute("viewBox")) {
        std::vector<double> v = numbersIn(vb);
        if (v.size() != 4 || v[2] <= 0 || v[3] <= 0) throw fileError(name, fmt::format("bad viewBox '{}'", vb));
        toImage = {W / v[2], 0, 0, H / v[3], -v[0] * W / v[2], -v[1] * H / v[3]};
    } else if (svg->Attribute("width") && svg->Attribute("height")) {
        std::vector<double> w = numbersIn(svg->Attribute("width")), h = numbersIn(svg->Attribute("height"));
        if (w.size() == 1 && h.size() == 1 && w[0] > 0 && h[0] > 0) toImage = {W / w[0], 0, 0, H / h[0], 0, 0};
    }
    std::vector<std::pair<std::string, Affine>> paths;
    collectPaths(svg->FirstChildElement(), toImage, name, paths);
    if (paths.empty()) throw fileError(name, "the SVG has no <path> element to read flow curves from");
    std::vector<FlowCurve> out;
    for (size_t k = 0; k < paths.size(); ++k) {
        std::vector<Bezier> segs;
        try {
            segs = parseSvgPath(paths[k].first);
        } catch (const Error& e) {
            throw fileError(name, fmt::format("path {}: {}", k + 1, e.what()));
        }
        for (Bezier& b : segs)
            for (Vec2& p : b.p) p = paths[k].second.apply(p);
        // One curve for each connected piece of the path (a move M elsewhere starts another).
        std::vector<Bezier> piece;
        for (const Bezier& b : segs) {
            if (!piece.empty() && piece.back().p[3] != b.p[0]) out.emplace_back(std::exchange(piece, {}));
            piece.push_back(b);
        }
        if (!piece.empty()) out.emplace_back(std::move(piece));
    }
    if (out.empty()) throw fileError(name, "the SVG's paths hold no segment");
    return out;
}

std::vector<FlowCurve> readFlowSvg(const std::string& path, int W, int H) {
    return readFlowSvgText(readFile(path), path, W, H);
}

std::vector<FlowCurve> readFlowFile(const std::string& path, int width, int height) {
    return hasExtension(path, ".svg") ? readFlowSvg(path, width, height) : readFlowJson(path);
}

}  // namespace nephele
