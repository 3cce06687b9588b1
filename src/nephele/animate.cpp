#include "nephele/animate.h"

#include "nephele/error.h"
#include "nephele/file_io.h"

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <regex>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

namespace nephele {

Match matchMetaballs(const std::vector<Vec2>& advectedA, const std::vector<Metaball>& b, float maxDistance) {
    Match m;
    m.bOfA.assign(advectedA.size(), -1);
    m.aOfB.assign(b.size(), -1);
    // B's centres bucketed in cells of maxDistance, so a query looks at 3 x 3 cells.
    const float cell = std::max(1.0f, maxDistance);
    float minX = 0, minY = 0;
    for (const Metaball& mb : b) minX = std::min(minX, mb.center[0]), minY = std::min(minY, mb.center[1]);
    int nx = 1, ny = 1;
    for (const Metaball& mb : b) {
        nx = std::max(nx, int((mb.center[0] - minX) / cell) + 1);
        ny = std::max(ny, int((mb.center[1] - minY) / cell) + 1);
    }
    std::vector<std::vector<int>> cells(size_t(nx) * size_t(ny));
    for (size_t j = 0; j < b.size(); ++j)
        cells[size_t(int((b[j].center[1] - minY) / cell)) * size_t(nx) + size_t(int((b[j].center[0] - minX) / cell))].push_back(int(j));
    for (size_t i = 0; i < advectedA.size(); ++i) {
        const Vec2 q = advectedA[i];
        int cx = int(std::floor((q[0] - minX) / cell)), cy = int(std::floor((q[1] - minY) / cell));
        int best = -1;
        float bestD = maxDistance;
        for (int y = std::max(0, cy - 1); y <= std::min(ny - 1, cy + 1); ++y)
            for (int x = std::max(0, cx - 1); x <= std::min(nx - 1, cx + 1); ++x)
                for (int j : cells[size_t(y) * size_t(nx) + size_t(x)]) {
                    if (m.aOfB[size_t(j)] >= 0) continue;
                    float d = std::hypot(b[size_t(j)].center[0] - q[0], b[size_t(j)].center[1] - q[1]);
                    if (d < bestD || (d == bestD && best >= 0 && j < best)) bestD = d, best = j;
                }
        if (best >= 0) {
            m.bOfA[i] = best;
            m.aOfB[size_t(best)] = int(i);
            ++m.moved;
        } else {
            ++m.faded;
        }
    }
    for (int a : m.aOfB) m.appeared += a < 0;
    return m;
}

Interval planInterval(const CloudModel& a, const CloudModel& b, Flow flow, float matchDistance) {
    Interval iv;
    iv.a = &a;
    iv.b = &b;
    iv.flow = std::move(flow);
    iv.advectedA.resize(a.metaballs.size());
    tbb::parallel_for(size_t(0), a.metaballs.size(), [&](size_t i) {
        const Metaball& m = a.metaballs[i];
        iv.advectedA[i] = advect(iv.flow, {m.center[0], m.center[1]}, 1.0f);
    });
    iv.match = matchMetaballs(iv.advectedA, b.metaballs, matchDistance);
    return iv;
}

CloudModel interpolateModel(const Interval& iv, float s) {
    const CloudModel& A = *iv.a;
    const CloudModel& B = *iv.b;
    if (s <= 0.0f) return A;
    CloudModel out = s >= 1.0f ? B : A;
    std::vector<Metaball> balls(A.metaballs.size());
    std::vector<uint8_t> keep(A.metaballs.size(), 1);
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
                m.center[0] = p[0] + s * (b.center[0] - iv.advectedA[i][0]);
                m.center[1] = p[1] + s * (b.center[1] - iv.advectedA[i][1]);
                m.center[2] = a.center[2] + s * (b.center[2] - a.center[2]);
                m.radius = a.radius + s * (b.radius - a.radius);
                m.density = a.density + s * (b.density - a.density);
            }
        } else {
            // Case 2: advected while fading out.
            Vec2 p = advect(iv.flow, {a.center[0], a.center[1]}, s);
            m.center[0] = p[0];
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
            m.center[0] = p[0];
            m.center[1] = p[1];
            m.density *= s;
        }
        out.metaballs.push_back(m);
    }
    return out;
}

std::optional<double> hoursBetweenNames(const std::string& a, const std::string& b) {
    auto stamp = [](const std::string& name) -> std::optional<double> {
        static const std::regex re("(\\d{4})(\\d{2})(\\d{2})_(\\d{2})(\\d{2})Z");
        std::smatch m;
        std::string base = std::filesystem::path(name).filename().string();
        if (!std::regex_search(base, m, re)) return std::nullopt;
        std::tm t{};
        t.tm_year = std::stoi(m[1]) - 1900;
        t.tm_mon = std::stoi(m[2]) - 1;
        t.tm_mday = std::stoi(m[3]);
        t.tm_hour = std::stoi(m[4]);
        t.tm_min = std::stoi(m[5]);
        return double(timegm(&t)) / 3600.0;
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
    std::string tmp = output + ".tmp.mp4";
    std::string cmd = fmt::format("ffmpeg -y -loglevel error -framerate {} -start_number {} -i {} -c:v libx264 -pix_fmt yuv420p "
                                  "-movflags +faststart {} </dev/null",
                                  fps, firstFrame, quote(frameDir + "/frame_%04d.png"), quote(tmp));
    if (std::system(cmd.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw fileError(output, "ffmpeg failed to encode the frames");
    }
    if (std::rename(tmp.c_str(), output.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw fileError(output, "cannot rename the temporary video into place");
    }
}

int frameCount(int models, int framesPerInterval) {
    if (models < 2) throw Error("an animation needs at least two images or models");
    return (models - 1) * framesPerInterval + 1;
}

FrameTime frameTime(int frame, int models, int framesPerInterval) {
    const int last = frameCount(models, framesPerInterval) - 1;
    if (frame >= last) return {models - 2, 1.0f};
    return {frame / framesPerInterval, float(frame % framesPerInterval) / float(framesPerInterval)};
}

}  // namespace nephele
