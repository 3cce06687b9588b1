#include "nephele/animate/animate.h"

#include "nephele/animate/optical_flow.h"
#include "nephele/io/flow_file.h"

#include "nephele/io/background_file.h"
#include "nephele/io/image_io.h"
#include "nephele/io/png.h"
#include "nephele/io/vdb_export.h"
#include "nephele/render/shading.h"
#include "nephele/render/tonemap.h"

#include "nephele/core/image.h"
#include "nephele/core/synthesis.h"
#include "nephele/core/volume.h"
#include "nephele/render/globe.h"
#include "nephele/util/error.h"
#include "nephele/util/file_io.h"
#include "nephele/util/flag_check.h"
#include "nephele/util/interrupt.h"

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>

#include <chrono>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <tbb/parallel_for.h>

namespace nephele {

Match matchMetaballs(const std::vector<Vec2>& advectedA, const std::vector<Metaball>& b, float maxDistance,
                     int wrapWidth, std::span<const Metaball> a) {
    Match m;
    m.bOfA.assign(advectedA.size(), -1);
    m.aOfB.assign(b.size(), -1);
    // Identities first: an id names one metaball of each model (the model reader checks it).
    if (!a.empty()) {
        if (a.size() != advectedA.size()) throw Error("matchMetaballs: a and advectedA differ in length");
        std::unordered_map<uint32_t, int> ofId;
        for (size_t j = 0; j < b.size(); ++j)
            if (b[j].id != 0) ofId.emplace(b[j].id, int(j));
        for (size_t i = 0; i < a.size(); ++i) {
            if (a[i].id == 0) continue;
            auto it = ofId.find(a[i].id);
            if (it == ofId.end() || m.aOfB[size_t(it->second)] >= 0) continue;
            m.bOfA[i] = it->second;
            m.aOfB[size_t(it->second)] = int(i);
            ++m.moved;
            ++m.byId;
        }
    }
    // B's centres bucketed in cells of at least maxDistance, so a query looks at 3 x 3 cells. On a
    // map that wraps, the cells tile the width exactly and the columns of cells wrap too.
    const bool wraps = wrapWidth > 0;
    float cell = std::max(1.0f, maxDistance);
    float minX = 0, minY = 0;
    int nx = 1, ny = 1;
    if (wraps) {
        nx = std::max(1, int(std::floor(float(wrapWidth) / cell)));
        cell = float(wrapWidth) / float(nx);
    } else {
        for (const Metaball& mb : b) minX = std::min(minX, mb.center[0]);
    }
    for (const Metaball& mb : b) minY = std::min(minY, mb.center[1]);
    auto column = [&](float x) {
        if (wraps) return std::min(nx - 1, int(wrapX(x, wrapWidth) / cell));
        return int(std::floor((x - minX) / cell));
    };
    for (const Metaball& mb : b) {
        if (!wraps) nx = std::max(nx, column(mb.center[0]) + 1);
        ny = std::max(ny, int((mb.center[1] - minY) / cell) + 1);
    }
    std::vector<std::vector<int>> cells(size_t(nx) * size_t(ny));
    for (size_t j = 0; j < b.size(); ++j)
        cells[size_t(int((b[j].center[1] - minY) / cell)) * size_t(nx) + size_t(column(b[j].center[0]))].push_back(
            int(j));
    for (size_t i = 0; i < advectedA.size(); ++i) {
        if (m.bOfA[i] >= 0) continue;  // matched by identity
        const Vec2 q = advectedA[i];
        const int cx = column(q[0]), cy = int(std::floor((q[1] - minY) / cell));
        int best = -1;
        float bestD = maxDistance;
        auto look = [&](int x, int y) {
            for (int j : cells[size_t(y) * size_t(nx) + size_t(x)]) {
                if (m.aOfB[size_t(j)] >= 0) continue;
                float d = std::hypot(wrapDx(b[size_t(j)].center[0] - q[0], wrapWidth), b[size_t(j)].center[1] - q[1]);
                if (d < bestD || (d == bestD && best >= 0 && j < best)) bestD = d, best = j;
            }
        };
        for (int y = std::max(0, cy - 1); y <= std::min(ny - 1, cy + 1); ++y) {
            if (wraps) {
                // Each column once, even when fewer than three span the map.
                const int first = cx - 1, count = std::min(3, nx);
                for (int k = 0; k < count; ++k) look(((first + k) % nx + nx) % nx, y);
            } else {
                for (int x = std::max(0, cx - 1); x <= std::min(nx - 1, cx + 1); ++x) look(x, y);
            }
        }
        if (best >= 0) {
            m.bOfA[i] = best;
            m.aOfB[size_t(best)] = int(i);
            ++m.moved;
        } else {
            ++m.faded;
        }
    }
    for (int i : m.aOfB) m.appeared += i < 0;
    return m;
}

Interval planInterval(const CloudModel& a, const CloudModel& b, Flow flow, float matchDistance) {
    Interval iv;
    iv.a = &a;
    iv.b = &b;
    iv.flow = std::move(flow);
    iv.advectedA.resize(a.metaballs.size());
    const int wrapWidth = a.wrapWidth();
    tbb::parallel_for(size_t(0), a.metaballs.size(), [&](size_t i) {
        const Metaball& m = a.metaballs[i];
        Vec2 p = advect(iv.flow, {m.center[0], m.center[1]}, 1.0f);
        iv.advectedA[i] = {wrapX(p[0], wrapWidth), p[1]};
    });
    iv.match = matchMetaballs(iv.advectedA, b.metaballs, matchDistance, wrapWidth, a.metaballs);
    return iv;
}

namespace {

// Calls out(k, pa, pb) for every pixel k = j w + i of a w x h frame at fraction s of the
// interval: pa its centre moved back by s (where it was at A), pb moved on by 1 - s (where it
// will be at B). The moved positions are traced on every kStep-th pixel centre and interpolated
// between (the flow is smooth on that scale; tracing all pixels costs 16 times more).
template <class Out>
void alongFlow(const Interval& iv, float s, int w, int h, Out&& out) {
    constexpr int kStep = 4;
    const int gw = (w - 1) / kStep + 2, gh = (h - 1) / kStep + 2;
    std::vector<Vec2> back(size_t(gw) * size_t(gh)), on(back.size());
    tbb::parallel_for(0, gh, [&](int gj) {
        for (int gi = 0; gi < gw; ++gi) {
            const Vec2 q{float(gi * kStep) + 0.5f, float(gj * kStep) + 0.5f};
            back[size_t(gj) * size_t(gw) + size_t(gi)] = advect(iv.flow, q, -s);
            on[size_t(gj) * size_t(gw) + size_t(gi)] = advect(iv.flow, q, 1.0f - s);
        }
    });
    tbb::parallel_for(0, h, [&](int j) {
        const int gj = j / kStep;
        const float ty = float(j - gj * kStep) / float(kStep);
        for (int i = 0; i < w; ++i) {
            const int gi = i / kStep;
            const float tx = float(i - gi * kStep) / float(kStep);
            auto lerp = [&](const std::vector<Vec2>& g) {
                const size_t k = size_t(gj) * size_t(gw) + size_t(gi), k2 = k + size_t(gw);
                Vec2 p;
                for (size_t c = 0; c < 2; ++c) {
                    const float a = g[k][c] + tx * (g[k + 1][c] - g[k][c]);
                    const float b = g[k2][c] + tx * (g[k2 + 1][c] - g[k2][c]);
                    p[c] = a + ty * (b - a);
                }
                return p;
            };
            out(size_t(j) * size_t(w) + size_t(i), lerp(back), lerp(on));
        }
    });
}

// The detail fields (model version 2) carried along the flow and cross-faded as the metaballs
// fade: D_s(x) = (1 - s) D_A(x moved back by s) + s D_B(x moved on by 1 - s); a model without
// detail counts as D = 1.
DetailField interpolateDetail(const Interval& iv, float s) {
    const CloudModel& A = *iv.a;
    const CloudModel& B = *iv.b;
    DetailField out;
    out.factor.resize(size_t(A.width) * size_t(A.height));
    alongFlow(iv, s, A.width, A.height, [&](size_t k, Vec2 pa, Vec2 pb) {
        out.factor[k] = (1.0f - s) * detailAt(A, pa[0], pa[1]) + s * detailAt(B, pb[0], pb[1]);
    });
    return out;
}

}  // namespace

CloudModel interpolateModel(const Interval& iv, float s) {
    const CloudModel& A = *iv.a;
    const CloudModel& B = *iv.b;
    if (s <= 0.0f) return A;
    CloudModel out = s >= 1.0f ? B : A;
    if (s < 1.0f) {
        // The model-level shape fields go from A's to B's as the metaballs do, so that nothing
        // jumps at s = 1 (the frame's size, pixel size and projection are the sequence's own).
        out.verticalScale = A.verticalScale + s * (B.verticalScale - A.verticalScale);
        out.baseHeight = A.baseHeight + s * (B.baseHeight - A.baseHeight);
    }
    std::vector<Metaball> balls(A.metaballs.size());
    std::vector<uint8_t> keep(A.metaballs.size(), 1);
    // On a map that wraps, differences in x go the short way round and centres stay on the map.
    const int wrapWidth = A.wrapWidth();
    tbb::parallel_for(size_t(0), A.metaballs.size(), [&](size_t i) {
        const Metaball& a = A.metaballs[i];
        const int j = iv.match.bOfA[i];
        Metaball m = a;
        if (j >= 0) {
            // Case 1: along the flow, corrected linearly so that it ends exactly on B's metaball.
            const Metaball& b = B.metaballs[size_t(j)];
            if (s >= 1.0f) {
                m = b;
            } else {
                Vec2 p = advect(iv.flow, {a.center[0], a.center[1]}, s);
                m.center[0] = wrapX(p[0] + s * wrapDx(b.center[0] - iv.advectedA[i][0], wrapWidth), wrapWidth);
                m.center[1] = p[1] + s * (b.center[1] - iv.advectedA[i][1]);
                m.center[2] = a.center[2] + s * (b.center[2] - a.center[2]);
                m.radius = a.radius + s * (b.radius - a.radius);
                m.density = a.density + s * (b.density - a.density);
            }
        } else {
            // Case 2: advected while fading out.
            Vec2 p = advect(iv.flow, {a.center[0], a.center[1]}, s);
            m.center[0] = wrapX(p[0], wrapWidth);
            m.center[1] = p[1];
            m.density = a.density * (1.0f - s);
            keep[i] = m.density > 0;
        }
        balls[i] = m;
    });
    out.metaballs.clear();
    for (size_t i = 0; i < balls.size(); ++i)
        if (keep[i]) out.metaballs.push_back(balls[i]);
    // Case 3: B's unmatched metaballs, advected backwards from B, fading in.
    for (size_t j = 0; j < B.metaballs.size(); ++j) {
        if (iv.match.aOfB[j] >= 0) continue;
        Metaball m = B.metaballs[j];
        if (s < 1.0f) {
            Vec2 p = advect(iv.flow, {m.center[0], m.center[1]}, -(1.0f - s));
            m.center[0] = wrapX(p[0], wrapWidth);
            m.center[1] = p[1];
            m.density *= s;
        }
        out.metaballs.push_back(m);
    }
    if (s < 1.0f && (!A.detail.empty() || !B.detail.empty())) out.detail = interpolateDetail(iv, s);
    return out;
}

Image interpolateImages(const Interval& iv, const Image& a, const Image& b, float s) {
    if (a.width != b.width || a.height != b.height) throw Error("interpolateImages: two images of one size");
    const int w = a.width, h = a.height;
    const bool wraps = iv.flow.wraps;
    Image out = makeImage(w, h);
    for (size_t k = 0; k < out.valid.size(); ++k) out.valid[k] = a.valid[k] && b.valid[k];
    auto sample = [&](const Image& img, Vec2 p) {
        const BilinearTaps t = bilinearTaps(w, h, p[0] - 0.5f, p[1] - 0.5f, wraps);
        auto v = [&](int x, int y) { return img.pixels[size_t(y) * size_t(w) + size_t(x)]; };
        return bilinear(t, v(t.x0, t.y0), v(t.x1, t.y0), v(t.x0, t.y1), v(t.x1, t.y1));
    };
    alongFlow(iv, s, w, h,
              [&](size_t k, Vec2 pa, Vec2 pb) { out.pixels[k] = (1.0f - s) * sample(a, pa) + s * sample(b, pb); });
    return out;
}

std::optional<double> hoursBetweenNames(const std::string& a, const std::string& b) {
    // The last YYYYMMDD_HHMMZ in the file's name, as hours since the epoch.
    auto stamp = [](const std::string& name) -> std::optional<double> {
        const std::string base = std::filesystem::path(name).filename().string();
        auto digits = [&](size_t at, size_t n) {
            for (size_t k = 0; k < n; ++k)
                if (at + k >= base.size() || !std::isdigit(static_cast<unsigned char>(base[at + k]))) return false;
            return true;
        };
        for (size_t i = base.size(); i-- > 0;) {
            if (i + 14 > base.size() || !digits(i, 8) || base[i + 8] != '_' || !digits(i + 9, 4) || base[i + 13] != 'Z')
                continue;
            std::tm t{};
            t.tm_year = std::stoi(base.substr(i, 4)) - 1900;
            t.tm_mon = std::stoi(base.substr(i + 4, 2)) - 1;
            t.tm_mday = std::stoi(base.substr(i + 6, 2));
            t.tm_hour = std::stoi(base.substr(i + 9, 2));
            t.tm_min = std::stoi(base.substr(i + 11, 2));
            return double(timegm(&t)) / 3600.0;
        }
        return std::nullopt;
    };
    auto ta = stamp(a), tb = stamp(b);
    if (!ta || !tb) return std::nullopt;
    return *tb - *ta;
}

void writeVideo(const std::string& frameDir, int firstFrame, double fps, const std::string& output) {
    if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0)
        throw fileError(output, "ffmpeg is not installed (apt-get install ffmpeg): cannot write the video");
    checkOutputPath(output);
    auto quote = [](const std::string& s) {
        std::string q = "'";
        for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
        return q + "'";
    };
    writeFileAtomicWith(output, ".mp4", [&](const std::string& tmp) {
        std::string cmd = fmt::format(
            "ffmpeg -y -loglevel error -framerate {} -start_number {} -i {} -c:v libx264 "
            "-pix_fmt yuv420p -movflags +faststart {} </dev/null",
            fps, firstFrame, quote(frameDir + "/frame_%04d.png"), quote(tmp));
        if (std::system(cmd.c_str()) != 0) throw fileError(output, "ffmpeg failed to encode the frames");
    });
}

namespace {

// The lower median of the intervals' hours (of two, the shorter); 0 for none.
double medianHours(std::vector<double> hours) {
    if (hours.empty()) return 0;
    const size_t mid = (hours.size() - 1) / 2;
    std::nth_element(hours.begin(), hours.begin() + std::ptrdiff_t(mid), hours.end());
    return hours[mid];
}

}  // namespace

std::string framePath(const std::string& outDir, int frame, const std::string& extension) {
    return (std::filesystem::path(outDir) / fmt::format("frame_{:04d}{}", frame, extension)).string();
}

AnimationFolder readAnimationFolder(const std::string& dir) {
    namespace fs = std::filesystem;
    const std::string report = (fs::path(dir) / "animation.json").string();
    if (!fs::exists(report))
        throw fileError(report,
                        "not found: the folder is not an animation (write one with nephele animate ... -o DIR "
                        "--models)");
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(readFile(report));
    } catch (const nlohmann::json::exception& e) {
        throw fileError(report, fmt::format("not valid JSON ({})", e.what()));
    }
    // nephele's animation report: "format" (written since the viewer reads it) or, in older
    // reports, the keys nephele animate writes.
    const auto isInt = [&](const nlohmann::json& o, const char* key) {
        return o.is_object() && o.contains(key) && o[key].is_number_integer();
    };
    const bool formatOk = !j.is_object() || !j.contains("format") || j["format"] == "nephele.animation";
    if (!formatOk || !isInt(j, "frames_per_interval") || !j.contains("frames") || !isInt(j["frames"], "first") ||
        !isInt(j["frames"], "last") || !isInt(j["frames"], "total"))
        throw fileError(report,
                        "not a nephele animation report (nephele animate writes it, with \"format\": "
                        "\"nephele.animation\" and its frames)");
    AnimationFolder folder;
    folder.dir = dir;
    folder.firstFrame = j["frames"]["first"];
    folder.lastFrame = j["frames"]["last"];
    const int total = j["frames"]["total"];
    if (folder.firstFrame < 0 || folder.lastFrame < folder.firstFrame || folder.lastFrame >= total ||
        folder.lastFrame - folder.firstFrame >= 100000)
        throw fileError(
            report, fmt::format("frames {}:{} of {} is not a frame range", folder.firstFrame, folder.lastFrame, total));
    for (int f = folder.firstFrame; f <= folder.lastFrame; ++f) {
        const std::string model = framePath(dir, f, ".json");
        if (!fs::is_regular_file(model))
            throw fileError(model, fmt::format("not found: the animation's frame {} has no model (the viewer needs "
                                               "each frame's; write them with nephele animate --models)",
                                               f));
        folder.frameModels.push_back(model);
    }
    for (const std::string& model : folder.frameModels) {
        checkInterrupt();
        folder.models.push_back(readModel(model));
    }
    return folder;
}

ViewerExportStats exportAnimationViewer(const AnimationFolder& folder, const RgbImage& ground,
                                        const std::string& outDir, ViewerExportOptions options) {
    options.frameFiles = folder.frameModels;
    options.firstFrame = folder.firstFrame;
    return exportViewer(folder.models, ground, outDir, options);
}

std::vector<FileRole> animationOutputFiles(const AnimationOptions& a, const std::vector<std::string>& names) {
    const int total = frameSchedule(names, a).total();
    const int first = std::max(0, a.firstFrame), last = a.lastFrame < 0 ? total - 1 : std::min(a.lastFrame, total - 1);
    std::vector<FileRole> out;
    for (int f = first; f <= last; ++f) {
        out.push_back({framePath(a.outDir, f), fmt::format("frame {}", f)});
        if (a.models) {
            out.push_back({framePath(a.outDir, f, ".json"), fmt::format("model of frame {}", f)});
            out.push_back({framePath(a.outDir, f, ".background.png"), fmt::format("background of frame {}", f)});
        }
        if (a.vdb) out.push_back({framePath(a.outDir, f, ".vdb"), fmt::format("volume of frame {}", f)});
    }
    out.push_back({(std::filesystem::path(a.outDir) / "animation.json").string(), "animation report"});
    out.push_back({a.video, "video"});
    return out;
}

namespace {

// The files an animation of model files reads: the flow file, the inputs named (images or
// model files) and the models' background images.
std::vector<FileRole> sequenceReads(const std::vector<CloudModel>& models, const std::vector<std::string>& names,
                                    const std::vector<std::string>& modelPaths) {
    std::vector<FileRole> reads;
    for (size_t i = 0; i < models.size(); ++i) {
        if (i < names.size()) reads.push_back({fileOfImageName(names[i]), "input"});
        if (i < modelPaths.size()) {
            reads.push_back({modelPaths[i], "model"});
            reads.push_back({backgroundImagePath(models[i], modelPaths[i]), "model's background image"});
        }
    }
    return reads;
}

// The checks before any work: the options' ranges, a sequence of one frame and one projection,
// and (reads given: the frames go to files) no output that is one of the files read.
void checkSequence(const std::vector<CloudModel>& models, const std::vector<std::string>& names,
                   const AnimationOptions& a, std::optional<std::vector<FileRole>> reads) {
    checkAnimationOptions(a);
    if (models.empty() || (models.size() < 2 && !a.sunPath))
        throw Error("an animation needs at least two images or models, or one and a moving sun (--sun-path)");
    if (reads) {
        reads->push_back({a.flow == "auto" ? "" : a.flow, "flow file"});
        refuseOverwrite(*reads, animationOutputFiles(a, names));
    }
    if (a.sunPath && a.render.view != View::globe) throw Error("a moving sun (--sun-path) goes with the globe view");
    if (!a.times.empty()) {
        if (a.times.size() != models.size())
            throw UsageError(fmt::format("--times gives {} time stamps for {} inputs: give one for each",
                                         a.times.size(), models.size()));
    }
    for (size_t i = 1; i < models.size(); ++i)
        if (models[i].width != models[0].width || models[i].height != models[0].height)
            throw fileError(
                names[i], fmt::format("is {}x{} pixels but {} is {}x{}: a sequence must share one frame",
                                      models[i].width, models[i].height, names[0], models[0].width, models[0].height));
        else if (models[i].projection != models[0].projection)
            throw fileError(
                names[i], fmt::format("has another map projection than {}: a sequence must share one frame", names[0]));
        else if (models[i].pixelSizeKm != models[0].pixelSizeKm)
            throw fileError(names[i],
                            fmt::format("has {:g} km pixels but {} has {:g} km: a sequence must share one frame "
                                        "(fit every image with the same --pixel-size)",
                                        models[i].pixelSizeKm, names[0], models[0].pixelSizeKm));
}

// Sect. 4.1-4.2, interval by interval: the flow (curves or optical flow) and the match.
// background(i): Ib of models[i] (for the optical flow between the synthesized images);
// schedule: the sequence's frames, each interval's count reported.
std::vector<Interval> planIntervals(const std::vector<CloudModel>& models, const std::vector<std::string>& names,
                                    const std::function<Image(size_t)>& background, const AnimationOptions& a,
                                    const FrameSchedule& schedule, AnimationReport& report) {
    const int W = models.front().width, H = models.front().height;
    std::vector<FlowCurve> curves;
    if (a.flow != "auto") {
        curves = readFlowFile(a.flow, W, H);
        for (const FlowCurve& c : curves)
            for (const Bezier& b : c.segments())
                for (const Vec2& p : b.p)
                    if (p[0] < -W || p[0] > 2 * W || p[1] < -H || p[1] > 2 * H)
                        throw fileError(
                            a.flow, fmt::format("a curve point ({:.1f}, {:.1f}) lies far outside the {}x{} image", p[0],
                                                p[1], W, H));
    }
    const std::vector<double> hours = intervalHours(names, a);
    std::vector<Interval> intervals;
    for (size_t i = 0; i + 1 < models.size(); ++i) {
        Flow flow;
        if (a.flow == "auto") {
            // Optical flow between the synthesized images (Eq. 6): no overlays, same for images and models.
            Image sa = makeImage(W, H), sb = makeImage(W, H);
            sa.pixels = synthesize(models[i], background(i).pixels);
            sb.pixels = synthesize(models[i + 1], background(i + 1).pixels);
            flow = opticalFlow(sa, sb, models[i].projection.wraps());
        } else {
            flow.curves = curves;
            flow.influence = a.influence;
        }
        intervals.push_back(planInterval(models[i], models[i + 1], std::move(flow), a.matchDistance));
        report.intervals.push_back({names[i], names[i + 1], hours[i], false, 0, intervals.back().match});
    }
    // Gaps: an interval over 1.5 times the median (a missing frame). The flow and the match
    // span it as any interval, its frames are in proportion to its hours; it is reported.
    const double median = medianHours(hours);
    for (size_t i = 0; i < report.intervals.size(); ++i) {
        report.intervals[i].gap = median > 0 && hours[i] > 1.5 * median;
        report.intervals[i].frames = schedule.frames[i];
    }

    return intervals;
}

// One camera (framing the highest clouds of the sequence), extinction and lattice spacing for
// every frame, so that frames do not flicker and any frame range renders the same.
RenderOptions sequenceRenderOptions(const std::vector<CloudModel>& models, const AnimationOptions& a) {
    RenderOptions ro = a.render;
    const CloudModel* tallest = &models.front();
    for (const CloudModel& m : models)
        if (cloudTopKm(m) > cloudTopKm(*tallest)) tallest = &m;
    if (!ro.camera) ro.camera = renderCamera(*tallest, ro);
    if (!ro.extinction) ro.extinction = defaultExtinction(models.front());
    if (ro.view == View::globe) ro.volume = globeVolumeOptions(models.front(), ro.volume);
    Spacing sp = latticeSpacing(models.front(), ro.volume);
    ro.volume.voxelKm = sp.horizontal;
    ro.volume.voxelZKm = sp.vertical;

    return ro;
}

// Frame f of the sequence: its model (interpolated along its interval) and, with a moving sun,
// its sun; rendered with ro, the sequence's options.
CloudModel frameModel(const std::vector<CloudModel>& models, const std::vector<Interval>& intervals,
                      const FrameSchedule& schedule, int f) {
    if (models.size() < 2) return models.front();
    const FrameTime ft = schedule.at(f);
    return interpolateModel(intervals[size_t(ft.interval)], ft.s);
}

RenderResult renderFrame(const std::vector<CloudModel>& models, const std::vector<Interval>& intervals,
                         const FrameSchedule& schedule, const RgbImage& ground, RenderOptions ro,
                         const AnimationOptions& a, int f, const CloudModel* model = nullptr,
                         RenderCache* cache = nullptr) {
    const int total = schedule.total();
    const CloudModel own = model ? CloudModel() : frameModel(models, intervals, schedule, f);
    const CloudModel& fm = model ? *model : own;
    if (a.sunPath) {
        const double s = total > 1 ? double(f) / double(total - 1) : 0.0;
        ro.globe.sunLatDeg = a.sunPath->first.latDeg + s * (a.sunPath->second.latDeg - a.sunPath->first.latDeg);
        ro.globe.sunLonDeg = a.sunPath->first.lonDeg + s * (a.sunPath->second.lonDeg - a.sunPath->first.lonDeg);
    }
    return renderModel(fm, ground, ro, cache);
}

double medianOf(std::vector<double> v) {
    if (v.empty()) return 0;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
}

// The flicker measure's images of frame f in the source's image plane: the frame model's Eq. 6
// (detail included, over the interpolated background) and the source images interpolated along
// the flow.
struct FlickerFrame {
    std::vector<float> model;
    Image source;
};

FlickerFrame flickerFrame(const std::vector<Interval>& intervals, const FrameSchedule& schedule,
                          const std::vector<Image>& backgrounds, const AnimationOptions& a, const CloudModel& m,
                          int f) {
    const FrameTime ft = schedule.at(f);
    const size_t i = size_t(ft.interval);
    const Interval& iv = intervals[i];
    FlickerFrame out;
    std::vector<float> bg(backgrounds[i].pixels.size());
    for (size_t k = 0; k < bg.size(); ++k)
        bg[k] = (1.0f - ft.s) * backgrounds[i].pixels[k] + ft.s * backgrounds[i + 1].pixels[k];
    out.model = synthesizeWithDetail(m, bg);
    out.source = interpolateImages(iv, a.sources[i], a.sources[i + 1], ft.s);
    return out;
}

// The median over the flicker's pixels of |x1 - x0| for the model's and the source's images:
// the valid pixels where either frame of either holds cloud (above threshold), so that the
// clear sky, still in both, does not set the median.
std::pair<double, double> flickerChange(const FlickerFrame& p, const FlickerFrame& q, float threshold) {
    std::vector<double> dm, ds;
    for (size_t k = 0; k < p.model.size(); ++k) {
        if (!p.source.valid[k] || !q.source.valid[k]) continue;
        if (std::max({p.model[k], q.model[k], p.source.pixels[k], q.source.pixels[k]}) <= threshold) continue;
        dm.push_back(std::abs(double(q.model[k]) - double(p.model[k])));
        ds.push_back(std::abs(double(q.source.pixels[k]) - double(p.source.pixels[k])));
    }
    return {medianOf(std::move(dm)), medianOf(std::move(ds))};
}

// Renders frames firstFrame..lastFrame (keeping complete ones unless force) and measures the
// frame-to-frame change, and (options.sources given) the flicker.
void renderFrames(const std::vector<CloudModel>& models, const std::vector<Interval>& intervals,
                  const FrameSchedule& schedule, const RgbImage& ground, RenderOptions ro, const AnimationOptions& a,
                  const std::function<Image(size_t)>& background, AnimationReport& report) {
    const int total = schedule.total();
    const int first = a.firstFrame, last = a.lastFrame < 0 ? total - 1 : a.lastFrame;
    if (first < 0 || last < first || last >= total)
        throw Error(fmt::format("frame range {}:{} is outside 0:{}", first, last, total - 1));
    const auto start = std::chrono::steady_clock::now();
    std::vector<double> changes, pixelChanges, modelFlicker, sourceFlicker;
    std::vector<uint8_t> previous;
    // The flicker measure needs every model's source image (options.sources) and background.
    const bool flicker = models.size() > 1 && a.sources.size() == models.size() &&
                         std::all_of(a.sources.begin(), a.sources.end(), [&](const Image& img) {
                             return img.width == models.front().width && img.height == models.front().height;
                         });
    std::vector<Image> backgrounds;
    if (flicker)
        for (size_t i = 0; i < models.size(); ++i) backgrounds.push_back(background(i));
    std::optional<FlickerFrame> previousFlicker;
    double modelSeconds = 0, renderSeconds = 0, flickerSeconds = 0, exportSeconds = 0;
    std::vector<std::pair<std::string, double>> renderStages;  // the renders' own stages, summed
    // Frames of one model (a sun moving over it) reuse its lattices; frames of a moving cloud
    // differ and rebuild them.
    RenderCache cache;
    auto since = [](std::chrono::steady_clock::time_point t) {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    };
    for (int f = first; f <= last; ++f) {
        checkInterrupt();
        const std::string frameFile = framePath(a.outDir, f);
        // Frames are written atomically, so one that exists is complete: keep it (resume).
        if (!a.force && std::filesystem::exists(frameFile)) {
            ++report.keptFrames;
            previous.clear();
            previousFlicker.reset();
            if (a.progress) a.progress({f, f - first + 1, last - first + 1, 0.0});
            continue;
        }
        const auto frameStart = std::chrono::steady_clock::now();
        const CloudModel m = frameModel(models, intervals, schedule, f);
        modelSeconds += since(frameStart);
        const auto renderStart = std::chrono::steady_clock::now();
        RenderResult r = renderFrame(models, intervals, schedule, ground, ro, a, f, &m, &cache);
        for (const auto& stage : r.stats.stages) {  // (no structured binding: clang cannot capture one)
            auto it = std::find_if(renderStages.begin(), renderStages.end(),
                                   [&](const auto& named) { return named.first == stage.first; });
            if (it == renderStages.end()) renderStages.push_back(stage);
            else it->second += stage.second;
        }
        std::vector<uint8_t> rgb = toneMap(r.radiance, ro.exposureEv);
        writePngRgb(frameFile, r.radiance.width, r.radiance.height, rgb);
        renderSeconds += since(renderStart);
        if (a.models || a.vdb) {
            const auto exportStart = std::chrono::steady_clock::now();
            if (a.models) {
                CloudModel out = m;
                std::optional<Image> bg;
                if (!out.synthesis.backgroundValue) {
                    // The frame's Ib: A's and B's backgrounds interpolated as the frame is.
                    const FrameTime ft = schedule.at(f);
                    const size_t i = size_t(ft.interval);
                    bg = background(i);
                    if (models.size() > 1 && ft.s > 0) {
                        const Image b = background(i + 1);
                        for (size_t k = 0; k < bg->pixels.size(); ++k)
                            bg->pixels[k] = quantize16((1.0f - ft.s) * bg->pixels[k] + ft.s * b.pixels[k]);
                    }
                }
                writeModelFiles(framePath(a.outDir, f, ".json"), out, bg);
            }
            if (a.vdb) {
                VdbExportOptions vo;
                vo.extinction = ro.extinction;  // one scale for the whole sequence, as the frames
                exportVdb(m, framePath(a.outDir, f, ".vdb"), vo);
            }
            exportSeconds += since(exportStart);
        }
        if (!previous.empty()) {
            double sum = 0;
            std::vector<double> px(rgb.size() / 3);
            for (size_t i = 0; i < rgb.size(); ++i) sum += std::abs(int(rgb[i]) - int(previous[i]));
            for (size_t i = 0; i < px.size(); ++i)
                px[i] = (std::abs(int(rgb[3 * i]) - int(previous[3 * i])) +
                         std::abs(int(rgb[3 * i + 1]) - int(previous[3 * i + 1])) +
                         std::abs(int(rgb[3 * i + 2]) - int(previous[3 * i + 2]))) /
                        3.0;
            changes.push_back(sum / double(rgb.size()));
            pixelChanges.push_back(medianOf(std::move(px)));
        }
        previous = std::move(rgb);
        if (flicker) {
            const auto flickerStart = std::chrono::steady_clock::now();
            FlickerFrame ff = flickerFrame(intervals, schedule, backgrounds, a, m, f);
            if (previousFlicker) {
                auto [dm, ds] = flickerChange(*previousFlicker, ff, models.front().source.threshold);
                modelFlicker.push_back(dm);
                sourceFlicker.push_back(ds);
            }
            previousFlicker = std::move(ff);
            flickerSeconds += since(flickerStart);
        }
        if (a.progress)
            a.progress({f, f - first + 1, last - first + 1,
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - frameStart).count()});
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    report.firstFrame = first;
    report.lastFrame = last;
    report.totalFrames = total;
    report.secondsPerFrame = seconds / double(std::max(1, last - first + 1 - report.keptFrames));
    if (!changes.empty()) {
        std::vector<double> sorted = changes;
        std::sort(sorted.begin(), sorted.end());
        report.medianChange = sorted[sorted.size() / 2];
        report.maxChange = sorted.back();
        report.medianPixelChange = medianOf(pixelChanges);
    }
    if (!modelFlicker.empty()) {
        report.flickerModel = medianOf(modelFlicker);
        report.flickerSource = medianOf(sourceFlicker);
        report.flickerModelMax = *std::max_element(modelFlicker.begin(), modelFlicker.end());
    }
    report.stageSeconds.push_back({"interpolate models", modelSeconds});
    report.stageSeconds.push_back({"render and write frames", renderSeconds});
    for (const auto& [stage, summed] : renderStages) report.stageSeconds.push_back({"render: " + stage, summed});
    if (flicker) report.stageSeconds.push_back({"flicker measure", flickerSeconds});
    if (a.models || a.vdb) report.stageSeconds.push_back({"models and volumes", exportSeconds});
}

// DIR/animation.json: inputs, frames, timings, the frame-to-frame change and each interval's match.
void writeAnimationJson(const std::vector<std::string>& names, size_t models, const AnimationOptions& a,
                        const AnimationReport& report) {
    const int first = report.firstFrame, last = report.lastFrame, total = report.totalFrames;
    nlohmann::json j = {{"format", "nephele.animation"},
                        {"version", 1},
                        {"inputs", names},
                        {"flow", models > 1 ? a.flow : "none"},
                        {"frames_per_interval", a.framesPerInterval},
                        {"frames", {{"first", first}, {"last", last}, {"total", total}, {"kept", report.keptFrames}}},
                        {"seconds_per_frame", report.secondsPerFrame},
                        {"frame_change",
                         {{"median", report.medianChange},
                          {"max", report.maxChange},
                          {"max_over_median", report.medianChange > 0 ? report.maxChange / report.medianChange : 0.0},
                          {"median_pixel_change", report.medianPixelChange}}}};
    if (!a.fits.empty()) j["fits"] = a.fits;
    if (report.flickerSource > 0)
        j["flicker"] = {{"model_median", report.flickerModel},
                        {"model_max", report.flickerModelMax},
                        {"source_median", report.flickerSource},
                        {"ratio", report.flickerModel / report.flickerSource}};
    if (a.fitSeconds > 0) j["stage_seconds"]["fits"] = a.fitSeconds;
    for (const auto& [stage, seconds] : report.stageSeconds) j["stage_seconds"][stage] = seconds;
    for (const IntervalReport& r : report.intervals) {
        const double na = double(std::max<size_t>(1, r.match.bOfA.size()));
        const double nb = double(std::max<size_t>(1, r.match.aOfB.size()));
        j["intervals"].push_back({{"from", r.from},
                                  {"to", r.to},
                                  {"hours", r.hours},
                                  {"gap", r.gap},
                                  {"frames", r.frames},
                                  {"case1_moved", r.match.moved},
                                  {"case2_faded", r.match.faded},
                                  {"case3_appeared", r.match.appeared},
                                  {"moved_by_id", r.match.byId},
                                  {"share_moved", double(r.match.moved) / na},
                                  {"share_faded", double(r.match.faded) / na},
                                  {"share_appeared", double(r.match.appeared) / nb}});
    }
    if (!a.video.empty()) j["video"] = a.video;
    if (a.sunPath)
        j["sun_path"] = {{"from", {a.sunPath->first.latDeg, a.sunPath->first.lonDeg}},
                         {"to", {a.sunPath->second.latDeg, a.sunPath->second.lonDeg}}};
    writeFileAtomic((std::filesystem::path(a.outDir) / "animation.json").string(), j.dump(2) + "\n");
}

// renderAnimation for either kind of input: background(i) gives models[i]'s Ib.
AnimationReport renderAnimationWith(const std::vector<CloudModel>& models, const std::vector<std::string>& names,
                                    const std::function<Image(size_t)>& background, std::vector<FileRole> reads,
                                    const RgbImage& ground, const AnimationOptions& a) {
    checkSequence(models, names, a, std::move(reads));
    AnimationReport report;
    const auto planStart = std::chrono::steady_clock::now();
    const FrameSchedule schedule = frameSchedule(names, a);
    const std::vector<Interval> intervals = planIntervals(models, names, background, a, schedule, report);
    report.stageSeconds.push_back(
        {"flow and matching", std::chrono::duration<double>(std::chrono::steady_clock::now() - planStart).count()});
    renderFrames(models, intervals, schedule, ground, sequenceRenderOptions(models, a), a, background, report);
    if (!a.video.empty()) writeVideo(a.outDir, report.firstFrame, a.fps, a.video);
    writeAnimationJson(names, models.size(), a, report);
    return report;
}

}  // namespace

void checkAnimationOptions(const AnimationOptions& a) {
    checkFlagPositive(a.influence, "--flow-influence");
    checkFlagPositive(a.matchDistance, "--match-distance");
    checkFlagRange(a.framesPerInterval, 1, 10000, "--frames-per-interval");
    checkFlagPositive(a.intervalHours, "--interval-hours");
    checkFlagPositive(a.fps, "--fps");
    for (size_t i = 0; i < a.times.size(); ++i) {
        if (!hoursBetweenNames(a.times[i], a.times[i]))
            throw UsageError(
                fmt::format("--times: '{}' is not a time stamp YYYYMMDD_HHMMZ (e.g. 20170907_1215Z)", a.times[i]));
        if (i > 0 && !(*hoursBetweenNames(a.times[i - 1], a.times[i]) > 0))
            throw UsageError(fmt::format("--times must increase: {} is not after {}", a.times[i], a.times[i - 1]));
    }
}

AnimationReport renderAnimation(const std::vector<CloudModel>& models, const std::vector<std::string>& names,
                                const std::vector<std::string>& modelPaths, const RgbImage& ground,
                                const AnimationOptions& a) {
    return renderAnimationWith(
        models, names, [&](size_t i) { return loadBackground(models[i], modelPaths[i]); },
        sequenceReads(models, names, modelPaths), ground, a);
}

AnimationReport renderAnimation(const std::vector<CloudModel>& models, const std::vector<std::string>& names,
                                const std::vector<Image>& backgrounds, const std::vector<FileRole>& reads,
                                const RgbImage& ground, const AnimationOptions& a) {
    if (names.size() != models.size() || backgrounds.size() != models.size())
        throw Error("an animation needs one name and one background for each model");
    std::vector<FileRole> all = sequenceReads(models, names, {});
    all.insert(all.end(), reads.begin(), reads.end());
    return renderAnimationWith(
        models, names, [&](size_t i) { return backgrounds[i]; }, std::move(all), ground, a);
}

AnimationFrames::AnimationFrames(std::vector<CloudModel> models, std::vector<std::string> names,
                                 std::vector<Image> backgrounds, RgbImage ground, const AnimationOptions& options)
    : models_(std::move(models)), ground_(std::move(ground)), options_(options) {
    if (names.size() != models_.size() || backgrounds.size() != models_.size())
        throw Error("an animation needs one name and one background for each model");
    checkSequence(models_, names, options_, std::nullopt);
    schedule_ = frameSchedule(names, options_);
    intervals_ = planIntervals(
        models_, names, [&](size_t i) { return backgrounds[i]; }, options_, schedule_, report_);
    render_ = sequenceRenderOptions(models_, options_);
    const int total = schedule_.total();
    first_ = options_.firstFrame;
    last_ = options_.lastFrame < 0 ? total - 1 : options_.lastFrame;
    if (first_ < 0 || last_ < first_ || last_ >= total)
        throw Error(fmt::format("frame range {}:{} is outside 0:{}", first_, last_, total - 1));
    report_.firstFrame = first_;
    report_.lastFrame = last_;
    report_.totalFrames = total;
}

RenderResult AnimationFrames::render(int frame) const {
    if (frame < first_ || frame > last_)
        throw Error(fmt::format("frame {} is outside the range {}:{}", frame, first_, last_));
    const auto start = std::chrono::steady_clock::now();
    RenderResult r = renderFrame(models_, intervals_, schedule_, ground_, render_, options_, frame);
    if (options_.progress)
        options_.progress({frame, frame - first_ + 1, last_ - first_ + 1,
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()});
    return r;
}

std::vector<double> intervalHours(const std::vector<std::string>& names, const AnimationOptions& a) {
    std::vector<double> hours;
    for (size_t i = 0; i + 1 < names.size(); ++i)
        hours.push_back(a.times.size() == names.size()
                            ? hoursBetweenNames(a.times[i], a.times[i + 1]).value_or(0.0)
                            : hoursBetweenNames(names[i], names[i + 1]).value_or(a.intervalHours));
    return hours;
}

FrameSchedule frameSchedule(const std::vector<double>& hours, int framesPerInterval) {
    FrameSchedule s;
    s.framesPerInterval = std::max(1, framesPerInterval);
    const double median = medianHours(hours);
    for (double h : hours)
        s.frames.push_back(median > 0 && h > 0 ? std::max(1, int(std::lround(double(s.framesPerInterval) * h / median)))
                                               : s.framesPerInterval);
    return s;
}

FrameSchedule frameSchedule(const std::vector<std::string>& names, const AnimationOptions& a) {
    if (names.empty()) throw Error("an animation needs at least one model");
    return frameSchedule(intervalHours(names, a), a.framesPerInterval);
}

int FrameSchedule::total() const {
    if (frames.empty()) return framesPerInterval;
    int n = 1;
    for (int f : frames) n += f;
    return n;
}

FrameTime FrameSchedule::at(int frame) const {
    if (frames.empty()) return {0, float(frame) / float(framesPerInterval)};
    for (size_t i = 0; i < frames.size(); ++i) {
        if (frame < frames[i]) return {int(i), float(std::max(frame, 0)) / float(frames[i])};
        frame -= frames[i];
    }
    return {int(frames.size()) - 1, 1.0f};
}

}  // namespace nephele
