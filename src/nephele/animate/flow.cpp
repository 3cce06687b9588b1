#include "nephele/animate/flow.h"

#include "nephele/util/bilinear.h"

#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <istream>
#include <limits>
#include <sstream>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/video/tracking.hpp>
#include <tinyxml2.h>

namespace nephele {

namespace {

Vec2 add(Vec2 a, Vec2 b) { return {a[0] + b[0], a[1] + b[1]}; }
Vec2 scale(Vec2 a, float s) { return {a[0] * s, a[1] * s}; }

Bezier line(Vec2 a, Vec2 b) {
    return {{a, add(a, scale({b[0] - a[0], b[1] - a[1]}, 1.0f / 3)), add(a, scale({b[0] - a[0], b[1] - a[1]}, 2.0f / 3)), b}};
}

// A 2-D affine map x' = a x + c y + e, y' = b x + d y + f (SVG's matrix order).
struct Affine {
    double a = 1, b = 0, c = 0, d = 1, e = 0, f = 0;
    Vec2 apply(Vec2 p) const { return {float(a * p[0] + c * p[1] + e), float(b * p[0] + d * p[1] + f)}; }
    Affine then(const Affine& o) const {  // o after this
        return {o.a * a + o.c * b, o.b * a + o.d * b, o.a * c + o.c * d, o.b * c + o.d * d, o.a * e + o.c * f + o.e,
                o.b * e + o.d * f + o.f};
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
        fn.erase(std::remove_if(fn.begin(), fn.end(), [](unsigned char ch) { return std::isspace(ch) || ch == ','; }), fn.end());
        std::vector<double> v = numbersIn(s.substr(open + 1, close - open - 1));
        Affine t;
        if (fn == "translate" && !v.empty()) {
            t.e = v[0];
            t.f = v.size() > 1 ? v[1] : 0;
        } else if (fn == "scale" && !v.empty()) {
            t.a = v[0];
            t.d = v.size() > 1 ? v[1] : v[0];
        } else if (fn == "rotate" && v.size() == 1) {
            double r = v[0] * 3.14159265358979 / 180;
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

Vec2 Bezier::at(float t) const {
    float u = 1 - t;
    float b0 = u * u * u, b1 = 3 * u * u * t, b2 = 3 * u * t * t, b3 = t * t * t;
    return {b0 * p[0][0] + b1 * p[1][0] + b2 * p[2][0] + b3 * p[3][0], b0 * p[0][1] + b1 * p[1][1] + b2 * p[2][1] + b3 * p[3][1]};
}

Vec2 Bezier::tangent(float t) const {
    float u = 1 - t;
    float d0 = 3 * u * u, d1 = 6 * u * t, d2 = 3 * t * t;
    return {d0 * (p[1][0] - p[0][0]) + d1 * (p[2][0] - p[1][0]) + d2 * (p[3][0] - p[2][0]),
            d0 * (p[1][1] - p[0][1]) + d1 * (p[2][1] - p[1][1]) + d2 * (p[3][1] - p[2][1])};
}

float Bezier::length() const {
    constexpr int kIntervals = 64;  // even, for Simpson's rule
    auto speed = [&](int i) {
        Vec2 d = tangent(float(i) / kIntervals);
        return std::hypot(double(d[0]), double(d[1]));
    };
    double sum = speed(0) + speed(kIntervals);
    for (int i = 1; i < kIntervals; ++i) sum += (i % 2 ? 4.0 : 2.0) * speed(i);
    return float(sum / (3.0 * kIntervals));
}

FlowCurve::FlowCurve(const Bezier& segment) : FlowCurve(std::vector<Bezier>{segment}) {}

FlowCurve::FlowCurve(std::vector<Bezier> segments) : segments_(std::move(segments)) {
    double total = 0;
    for (const Bezier& b : segments_) {
        lengths_.push_back(b.length());
        total += lengths_.back();
    }
    length_ = float(total);
}

Vec2 FlowCurve::velocity(size_t k, float t) const {
    if (!(lengths_[k] > 0)) return {0, 0};
    return scale(segments_[k].tangent(t), length_ / lengths_[k]);
}

ClosestPoint closestPoint(const FlowCurve& curve, Vec2 q) {
    ClosestPoint best;
    best.distance = std::numeric_limits<float>::infinity();
    size_t bestK = 0;
    for (size_t k = 0; k < curve.segments().size(); ++k) {
        ClosestPoint cp = closestPoint(curve.segments()[k], q);
        if (cp.distance < best.distance) best = cp, bestK = k;  // the first segment on a tie (a joint)
    }
    if (!curve.segments().empty()) best.tangent = curve.velocity(bestK, best.t);
    return best;
}

ClosestPoint closestPoint(const Bezier& c, Vec2 q) {
    auto dist2 = [&](float t) {
        Vec2 b = c.at(t);
        return (b[0] - q[0]) * (b[0] - q[0]) + (b[1] - q[1]) * (b[1] - q[1]);
    };
    // Coarse sampling, then Newton steps on f(t) = |B(t) - q|^2 from the best sample.
    constexpr int kSamples = 32;
    float best = 0, bestD = dist2(0);
    for (int i = 1; i <= kSamples; ++i) {
        float t = float(i) / kSamples, d = dist2(t);
        if (d < bestD) bestD = d, best = t;
    }
    float t = best;
    for (int it = 0; it < 8; ++it) {
        Vec2 b = c.at(t), d1 = c.tangent(t);
        float u = 1 - t;
        Vec2 d2{6 * u * (c.p[2][0] - 2 * c.p[1][0] + c.p[0][0]) + 6 * t * (c.p[3][0] - 2 * c.p[2][0] + c.p[1][0]),
                6 * u * (c.p[2][1] - 2 * c.p[1][1] + c.p[0][1]) + 6 * t * (c.p[3][1] - 2 * c.p[2][1] + c.p[1][1])};
        float g = (b[0] - q[0]) * d1[0] + (b[1] - q[1]) * d1[1];
        float h = d1[0] * d1[0] + d1[1] * d1[1] + (b[0] - q[0]) * d2[0] + (b[1] - q[1]) * d2[1];
        if (h <= 0) break;
        float next = std::clamp(t - g / h, 0.0f, 1.0f);
        if (dist2(next) > dist2(t)) break;
        t = next;
    }
    ClosestPoint out;
    out.t = t;
    out.point = c.at(t);
    out.distance = std::sqrt(dist2(t));
    out.tangent = c.tangent(t);
    return out;
}

Vec2 curveFlow(const std::vector<FlowCurve>& curves, float D, Vec2 q) {
    double sumA = 0, vx = 0, vy = 0;
    for (const FlowCurve& c : curves) {
        ClosestPoint cp = closestPoint(c, q);
        if (cp.distance > D) continue;
        double a = 1.0 - double(cp.distance / D) * double(cp.distance / D);  // Eq. 9
        sumA += a;
        vx += a * cp.tangent[0];
        vy += a * cp.tangent[1];
    }
    if (sumA <= 0) return {0, 0};
    return {float(vx / sumA), float(vy / sumA)};  // Eq. 10: w_k = a_k / sum a_j
}

std::vector<FlowCurve> readFlowJson(std::istream& in, const std::string& name) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        std::string what = e.what();
        size_t pos = what.find("] ");
        throw fileError(name, "not valid JSON: " + (pos == std::string::npos ? what : what.substr(pos + 2)));
    }
    if (!j.is_object() || !j.contains("format") || !j["format"].is_string() || j["format"].get<std::string>() != "nephele.flow")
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
            if (!std::isfinite(float(x)) || !std::isfinite(float(y))) throw fileError(name, fmt::format("curves[{}][{}] is not finite", c, k));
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
        return i < d.size() && (std::isdigit(static_cast<unsigned char>(d[i])) || d[i] == '-' || d[i] == '+' || d[i] == '.');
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
            default: throw Error(fmt::format("SVG path command '{}' is not supported (use M, L, H, V, C, S, Z)", cmd));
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
    if (!svg || std::string(svg->Name()).find("svg") == std::string::npos) throw fileError(name, "not an SVG file (no <svg> root)");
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

Vec2 Flow::at(Vec2 q) const {
    if (!isDense()) return curveFlow(curves, influence, q);
    // Bilinear on pixel centres, clamped at the borders (in x, wrapped on a map that wraps).
    const BilinearTaps t = bilinearTaps(width, height, q[0] - 0.5f, q[1] - 0.5f, wraps);
    auto v = [&](int x, int y) { return dense[size_t(y) * size_t(width) + size_t(x)]; };
    Vec2 out;
    for (int c = 0; c < 2; ++c) out[c] = bilinear(t, v(t.x0, t.y0)[c], v(t.x1, t.y0)[c], v(t.x0, t.y1)[c], v(t.x1, t.y1)[c]);
    return out;
}

float wrapX(float x, int width) {
    if (width <= 0) return x;
    const float w = float(width);
    float r = std::fmod(x, w);
    if (r < 0) r += w;
    return r < w ? r : 0.0f;  // fmod of a tiny negative x can round up to w
}

float wrapDx(float d, int width) {
    if (width <= 0) return d;
    const float w = float(width);
    d = std::fmod(d, w);
    return d > 0.5f * w ? d - w : d < -0.5f * w ? d + w : d;
}

Flow opticalFlow(const Image& a, const Image& b, bool wraps) {
    if (a.width != b.width || a.height != b.height)
        throw Error(fmt::format("images of different sizes ({}x{} and {}x{}) have no common flow", a.width, a.height, b.width, b.height));
    if (wraps) {
        // Widen both maps by an eighth of their width on each side (DIS's coarsest level sees
        // motion of tens of pixels), compute, and keep the middle.
        const int pad = std::min(a.width, std::max(16, a.width / 8));
        Flow wide = opticalFlow(wrapColumns(a, pad), wrapColumns(b, pad), false);
        Flow out;
        out.width = a.width;
        out.height = a.height;
        out.wraps = true;
        out.dense.resize(size_t(a.width) * size_t(a.height));
        for (int y = 0; y < a.height; ++y)
            std::copy_n(wide.dense.begin() + std::ptrdiff_t(size_t(y) * size_t(wide.width) + size_t(pad)), a.width,
                        out.dense.begin() + std::ptrdiff_t(size_t(y) * size_t(a.width)));
        return out;
    }
    cv::setNumThreads(1);  // the same flow for any thread count
    auto to8 = [](const Image& img) {
        cv::Mat m(img.height, img.width, CV_8U), mask(img.height, img.width, CV_8U);
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) {
                size_t i = size_t(y) * size_t(img.width) + size_t(x);
                m.at<uint8_t>(y, x) = uint8_t(std::lround(std::clamp(img.pixels[i], 0.0f, 1.0f) * 255));
                mask.at<uint8_t>(y, x) = img.valid[i] ? 0 : 255;
            }
        // Fill masked pixels (overlays) from their surroundings, so they do not pin the flow.
        cv::Mat filled;
        if (cv::countNonZero(mask) > 0) cv::inpaint(m, mask, filled, 3, cv::INPAINT_TELEA);
        else filled = m;
        return filled;
    };
    cv::Mat i0 = to8(a), i1 = to8(b), flow;
    cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    dis->calc(i0, i1, flow);
    Flow out;
    out.width = a.width;
    out.height = a.height;
    out.dense.resize(size_t(a.width) * size_t(a.height));
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) {
            cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
            out.dense[size_t(y) * size_t(a.width) + size_t(x)] = {f[0], f[1]};
        }
    return out;
}

Vec2 advect(const Flow& flow, Vec2 q, float fraction, int steps) {
    int n = std::max(1, int(std::ceil(std::abs(fraction) * float(steps))));
    float h = fraction / float(n);
    for (int i = 0; i < n; ++i) {
        Vec2 k1 = flow.at(q);
        Vec2 mid{q[0] + 0.5f * h * k1[0], q[1] + 0.5f * h * k1[1]};
        Vec2 k2 = flow.at(mid);
        q = {q[0] + h * k2[0], q[1] + h * k2[1]};
    }
    return q;
}

}  // namespace nephele
