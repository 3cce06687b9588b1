#include "nephele/fit/refined_fit.h"

#include "nephele/core/synthesis.h"
#include "nephele/fit/surface_grid.h"
#include "nephele/util/interrupt.h"
#include "nephele/util/max_tracker.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

namespace nephele {

namespace {

// G(u) = F(b, R) / R as a function of u = b^2 / R^2 (Eq. 7), and its derivative
// G'(u) = (16/945) eta^3 (84 u - 171.5), eta = sqrt(1 - u).
struct ChordTerms {
    float F, dFdb2, dFdR;  // F, dF/d(b^2), dF/dR
};
inline ChordTerms chordTerms(float b2, float R) {
    float invR = 1.0f / R;
    float u = b2 * invR * invR;
    if (u >= 1.0f) return {0, 0, 0};
    float e2 = 1.0f - u, e = std::sqrt(e2), e3 = e2 * e;
    constexpr float k = 16.0f / 945.0f;
    float G = k * e3 * e2 * (35.0f + 24.0f * e2);
    float dG = k * e3 * (84.0f * u - 171.5f);
    return {R * G, dG * invR, G - 2.0f * u * dG};
}

// F of Eq. 7 at squared distance b2, written so the compiler can vectorise a row of it;
// rk = R * 16/945 and invR2 = 1 / R^2.
inline float chordRow(float b2, float invR2, float rk) {
    float e2 = std::max(0.0f, 1.0f - b2 * invR2);
    float e = std::sqrt(e2);
    return rk * e2 * e2 * e * (35.0f + 24.0f * e2);
}

// Sums K terms over i in [0, n) in 8 lanes (lane j takes i = j, j + 8, j + 16, ...) and adds
// the lanes in a fixed tree at the end. The order of every addition is written here, so a sum
// is the same bits in whatever code the compiler makes of a loop, on any thread, while the 8
// lanes still run as SIMD. (This file was compiled with -fassociative-math so that GCC would
// vectorise plain sums; then the versions it makes of one loop need not round alike, and fits on
// 2 threads differed from 1 thread in the last digits: docs/reliability.md, "Determinism".)
template <int K, class Term>
inline std::array<float, K> laneSums(int n, Term&& term) {
    constexpr int L = 8;
    std::array<std::array<float, L>, K> acc{};
    int i = 0;
    for (; i + L <= n; i += L)
        for (int j = 0; j < L; ++j) {
            const std::array<float, K> t = term(i + j);
            for (int k = 0; k < K; ++k) acc[size_t(k)][size_t(j)] += t[size_t(k)];
        }
    for (int j = 0; i + j < n; ++j) {
        const std::array<float, K> t = term(i + j);
        for (int k = 0; k < K; ++k) acc[size_t(k)][size_t(j)] += t[size_t(k)];
    }
    std::array<float, K> out;
    for (int k = 0; k < K; ++k) {
        const std::array<float, L>& a = acc[size_t(k)];
        out[size_t(k)] = ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]));
    }
    return out;
}

// The residual r = I_true - I of the current model on the valid pixels (0 elsewhere), with
// weights wt = 1 on valid pixels and 0 elsewhere, so the footprint loops need no branch.
struct Residual {
    const Image& target;
    int w, h;
    float gain;
    std::vector<float> r, wt;
    double sumSq = 0;
    // The tiles' private windows of a sweep (sweepByTiles), kept from sweep to sweep of a round:
    // at 5500^2 a fresh one is 100+ MB, which the allocator maps and the kernel zero-fills page
    // by page every sweep (system time 0.5 s at 2750^2, 6.4 s at 5500^2: issue 20).
    std::vector<float> copies;

    Residual(const Image& t, float g) : target(t), w(t.width), h(t.height), gain(g), r(t.size(), 0.0f), wt(t.size()) {
        for (size_t i = 0; i < wt.size(); ++i) wt[i] = t.valid[i] ? 1.0f : 0.0f;
    }

    void recompute(std::span<const float> base, std::span<const Metaball> balls) {
        CloudModel m;
        m.width = w;
        m.height = h;
        m.synthesis.gain = gain;
        m.synthesis.kappa1 = 1.0f;
        m.metaballs.assign(balls.begin(), balls.end());
        std::vector<float> synth = synthesize(m, base);
        sumSq = 0;
        for (size_t i = 0; i < r.size(); ++i) {
            r[i] = target.valid[i] ? target.pixels[i] - synth[i] : 0.0f;
            sumSq += double(r[i]) * r[i];
        }
    }

    double mse(size_t validPixels) const { return validPixels ? std::max(0.0, sumSq) / double(validPixels) : 0.0; }
    // Whether the pixel under (x, y) holds data: a metaball's centre stays on such pixels.
    bool validAt(float x, float y) const {
        const int i = std::clamp(int(x), 0, w - 1), j = std::clamp(int(y), 0, h - 1);
        return target.valid[size_t(j) * size_t(w) + size_t(i)] != 0;
    }
};

// The rectangle [x0, x1) x [y0, y1) of the image that one worker reads and writes: the whole
// image for the greedy pass, or one tile's reach in a parallel sweep, where it is a private copy
// of the residual (so a sweep never writes memory another worker reads; docs/fitting.md).
struct Window {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    size_t width() const { return size_t(std::max(0, x1 - x0)); }
    size_t size() const { return width() * size_t(std::max(0, y1 - y0)); }
};

// The residual seen through a window, in image coordinates: r holds the window's rows; the
// weights and the valid mask are the image's own (read only).
struct ResidualView {
    float* r;
    Window win;
    const Residual& res;

    // Calls fn(rr, ww, vv, xa, xb, y, dy) for each row of the disc of radius R about (cx, cy)
    // inside the window: rr[i], ww[i], vv[i] are pixel (xa + i, y) for i in [0, xb - xa].
    template <class Fn>
    void forEachRow(float cx, float cy, float R, Fn&& fn) const {
        forEachFootprintRow(res.w, win.y0, win.y1, cx, cy, R, [&](size_t row, int xa, int xb, float dy) {
            xa = std::max(xa, win.x0);
            xb = std::min(xb, win.x1 - 1);
            if (xa > xb) return;
            const int y = int(row / size_t(res.w));
            const size_t image = row + size_t(xa);
            fn(r + size_t(y - win.y0) * win.width() + size_t(xa - win.x0), res.wt.data() + image,
               res.target.valid.data() + image, xa, xb, y, dy);
        });
    }

    // Footprint sums S1 = sum F r and S2 = sum F^2 over the valid pixels.
    std::pair<double, double> sums(float cx, float cy, float R) const {
        const float invR2 = 1.0f / (R * R), rk = R * (16.0f / 945.0f);
        double s1 = 0, s2 = 0;
        forEachRow(cx, cy, R, [&](const float* rr, const float* ww, const uint8_t*, int xa, int xb, int, float dy) {
            const float dy2 = dy * dy;
            const std::array<float, 2> ab = laneSums<2>(xb - xa + 1, [&](int i) {
                const float dx = float(xa + i) + 0.5f - cx;
                const float F = chordRow(dx * dx + dy2, invR2, rk);
                return std::array<float, 2>{F * rr[i], F * F * ww[i]};
            });
            s1 += ab[0];
            s2 += ab[1];
        });
        return {s1, s2};
    }

    // Adds scale * gain * q F of ball to the model (r decreases); returns the change of the
    // squared error, which the caller adds (each tile of a sweep keeps its own).
    double add(const Metaball& ball, float scale) const {
        const float c = scale * res.gain * ball.density, R = ball.radius;
        const float invR2 = 1.0f / (R * R), rk = R * (16.0f / 945.0f);
        const float cx = ball.center[0];
        double change = 0;
        forEachRow(cx, ball.center[1], R,
                   [&](float* rr, const float* ww, const uint8_t*, int xa, int xb, int, float dy) {
                       const float dy2 = dy * dy;
                       change += laneSums<1>(xb - xa + 1, [&](int i) {
                           const float dx = float(xa + i) + 0.5f - cx;
                           const float old = rr[i];
                           const float nr = old - c * chordRow(dx * dx + dy2, invR2, rk) * ww[i];
                           rr[i] = nr;
                           return std::array<float, 1>{nr * nr - old * old};
                       })[0];
                   });
        return change;
    }
};

ResidualView wholeImage(Residual& res) { return {res.r.data(), {0, 0, res.w, res.h}, res}; }

// Moves one density to its exact optimum with the others fixed (NNLS coordinate descent,
// clamped at 0); returns the change of the squared error.
double refitOne(const ResidualView& view, Metaball& b) {
    auto [s1, s2] = view.sums(b.center[0], b.center[1], b.radius);
    if (s2 <= 0) return 0;
    double q = std::max(0.0, double(b.density) + s1 / (double(view.res.gain) * s2));
    float dq = float(q) - b.density;
    if (dq == 0.0f) return 0;
    Metaball delta = b;
    delta.density = dq;
    b.density = float(q);
    return view.add(delta, 1.0f);
}

struct RefineLimits {
    float minRadius, maxRadius;
    float width, height;
    float maxMove;  // largest move of the centre (a distance) or change of radius in one step
};

// Gaussian elimination with partial pivoting on a 4 x 4 system; false if singular.
bool solve4(std::array<double, 16> A, std::array<double, 4> b, std::array<double, 4>& x) {
    for (int c = 0; c < 4; ++c) {
        int p = c;
        for (int r = c + 1; r < 4; ++r)
            if (std::abs(A[r * 4 + c]) > std::abs(A[p * 4 + c])) p = r;
        if (std::abs(A[p * 4 + c]) < 1e-300) return false;
        if (p != c) {
            for (int k = 0; k < 4; ++k) std::swap(A[c * 4 + k], A[p * 4 + k]);
            std::swap(b[c], b[p]);
        }
        for (int r = c + 1; r < 4; ++r) {
            double f = A[r * 4 + c] / A[c * 4 + c];
            for (int k = c; k < 4; ++k) A[r * 4 + k] -= f * A[c * 4 + k];
            b[r] -= f * b[c];
        }
    }
    for (int c = 3; c >= 0; --c) {
        double s = b[c];
        for (int k = c + 1; k < 4; ++k) s -= A[c * 4 + k] * x[k];
        x[c] = s / A[c * 4 + c];
    }
    return true;
}

// One damped Gauss-Newton (Levenberg-Marquardt) step on (q, cx, cy, R) of one metaball against
// the current residual; applied only if Eq. 2 decreases. Returns the change of the squared error.
// It reads and writes only the disc of radius R* + maxMove about the centre it starts from.
double refineOne(const ResidualView& view, Metaball& ball, const RefineLimits& lim, std::vector<float>& scratch) {
    const float g = view.res.gain;
    const float q = ball.density, R = ball.radius, cx = ball.center[0], cy = ball.center[1];
    if (q <= 0) return 0;

    // Normal equations J^T J and J^T r over the footprint; J = d(g q F)/d(q, cx, cy, R).
    std::array<double, 16> H{};
    std::array<double, 4> grad{};
    const float R2 = R * R;
    view.forEachRow(cx, cy, R, [&](const float* rr, const float*, const uint8_t* vv, int xa, int xb, int, float dy) {
        for (int i = 0, x = xa; x <= xb; ++x, ++i) {
            const float dx = float(x) + 0.5f - cx;
            const float b2 = dx * dx + dy * dy;
            if (!vv[i] || !(b2 < R2)) continue;
            ChordTerms t = chordTerms(b2, R);
            float J[4] = {g * t.F, g * q * (-2.0f * dx) * t.dFdb2, g * q * (-2.0f * dy) * t.dFdb2, g * q * t.dFdR};
            for (int a = 0; a < 4; ++a) {
                grad[a] += double(J[a]) * rr[i];
                for (int c = a; c < 4; ++c) H[a * 4 + c] += double(J[a]) * J[c];
            }
        }
    });
    for (int a = 0; a < 4; ++a)
        for (int c = 0; c < a; ++c) H[a * 4 + c] = H[c * 4 + a];

    for (double lambda : {1e-3, 1e-1, 10.0}) {
        std::array<double, 16> A = H;
        for (int a = 0; a < 4; ++a) A[a * 4 + a] += lambda * H[a * 4 + a] + 1e-12;
        std::array<double, 4> step{};
        if (!solve4(A, grad, step)) continue;
        // Keep the centre's move and the radius's change within maxMove.
        double move = std::max(std::hypot(step[1], step[2]), std::abs(step[3]));
        if (move > lim.maxMove) {
            double s = lim.maxMove / move;
            for (double& v : step) v *= s;
        }
        Metaball next = ball;
        next.density = float(std::max(0.0, double(q) + step[0]));
        next.center[0] = std::clamp(float(cx + step[1]), 0.0f, lim.width);
        next.center[1] = std::clamp(float(cy + step[2]), 0.0f, lim.height);
        next.radius = std::clamp(float(R + step[3]), lim.minRadius, lim.maxRadius);
        // A centre does not move onto pixels without data (a masked overlay, beyond a disk's
        // limb): nothing there holds a metaball back, so it would drift in, grow and show as
        // a round blob over the masked label bar or in space (a centre already there may leave).
        if (!view.res.validAt(next.center[0], next.center[1]) && view.res.validAt(cx, cy)) next.center = ball.center;
        if (next.density == q && next.center == ball.center && next.radius == R) return 0;

        // Change of Eq. 2 over a disc holding both the old and the new footprint.
        const float moved = std::hypot(next.center[0] - cx, next.center[1] - cy);
        const float reach = std::max(R, next.radius) + moved;
        const float oInv = 1.0f / (R * R), oRk = R * (16.0f / 945.0f);
        const float nInv = 1.0f / (next.radius * next.radius), nRk = next.radius * (16.0f / 945.0f);
        const float ncx = next.center[0], ncy = next.center[1], gq = g * q, gn = g * next.density;
        double change = 0;
        // The disc's pixels, at most (2 ceil(reach) + 3)^2: sized once, not zeroed row by row
        // (every element is written before it is read).
        const size_t side = 2 * size_t(std::ceil(reach)) + 3;
        if (scratch.size() < side * side) scratch.resize(side * side);
        size_t filled = 0;
        view.forEachRow(
            cx, cy, reach, [&](const float* rr, const float* ww, const uint8_t*, int xa, int xb, int, float dy) {
                const float ody2 = dy * dy;
                const float ndy = dy + cy - ncy, ndy2 = ndy * ndy;
                float* d = scratch.data() + filled;
                filled += size_t(xb - xa + 1);
                change += laneSums<1>(xb - xa + 1, [&](int i) {
                    const float px = float(xa + i) + 0.5f;
                    const float odx = px - cx, ndx = px - ncx;
                    const float delta =
                        (gq * chordRow(odx * odx + ody2, oInv, oRk) - gn * chordRow(ndx * ndx + ndy2, nInv, nRk)) *
                        ww[i];
                    const float nr = rr[i] + delta;
                    d[i] = delta;
                    return std::array<float, 1>{nr * nr - rr[i] * rr[i]};
                })[0];
            });
        if (change < 0) {
            size_t at = 0;
            view.forEachRow(cx, cy, reach, [&](float* rr, const float*, const uint8_t*, int xa, int xb, int, float) {
                for (int i = 0; i <= xb - xa; ++i) rr[i] += scratch[at++];
            });
            ball = next;
            return change;
        }
    }
    return 0;
}

// Runs fn(view, ball, scratch) -> change on every metaball. Metaballs are bucketed by the square
// tile of their centre; a metaball touches only pixels within reachOf(ball) <= reach of its
// centre, and tiles of one colour of a 2 x 2 colouring are 2 (reach + 1) wide, so the pixels the
// metaballs of two such tiles touch never meet and the tiles run in parallel.
// Each tile works on a private copy of the window its metaballs reach, taken before the colour
// starts; the windows, disjoint, are written back once all are done, and the changes are summed
// in tile order. So no worker ever writes memory another reads, and the result does not
// depend on the number of threads or on how the tiles are scheduled (reverse runs each colour's
// tiles last to first, which tests use to check exactly that). Within a tile, metaballs go in
// index order.
template <class Reach, class Fn>
double sweepByTiles(Residual& res, std::vector<Metaball>& balls, float reach, Reach&& reachOf, Fn&& fn, bool reverse) {
    const int w = res.w, h = res.h;
    const int margin = int(std::ceil(reach)) + 1;
    const int tile = std::max(16, 2 * margin);
    const int tx = (w + tile - 1) / tile + 1, ty = (h + tile - 1) / tile + 1;
    std::vector<std::vector<uint32_t>> tiles(size_t(tx) * size_t(ty));
    for (size_t k = 0; k < balls.size(); ++k) {
        int i = std::clamp(int(std::floor(balls[k].center[0] / float(tile))), 0, tx - 1);
        int j = std::clamp(int(std::floor(balls[k].center[1] / float(tile))), 0, ty - 1);
        tiles[size_t(j) * size_t(tx) + size_t(i)].push_back(uint32_t(k));
    }
    std::vector<double> changes(tiles.size(), 0.0);
    tbb::enumerable_thread_specific<std::vector<float>> scratch;
    std::vector<float>& copies = res.copies;  // every element read is written first
    for (int colour = 0; colour < 4; ++colour) {
        checkInterrupt();
        // The tiles of this colour, and the window each one's metaballs can reach.
        std::vector<size_t> mine;
        std::vector<Window> windows;
        std::vector<size_t> offsets{0};
        for (int j = colour / 2; j < ty; j += 2)
            for (int i = colour % 2; i < tx; i += 2) {
                const size_t t = size_t(j) * size_t(tx) + size_t(i);
                if (tiles[t].empty()) continue;
                Window win{w, h, 0, 0};
                for (uint32_t k : tiles[t]) {
                    const Metaball& b = balls[k];
                    const int around = int(std::ceil(std::min(reachOf(b), reach))) + 1;
                    win.x0 = std::min(win.x0, int(std::floor(b.center[0])) - around);
                    win.y0 = std::min(win.y0, int(std::floor(b.center[1])) - around);
                    win.x1 = std::max(win.x1, int(std::floor(b.center[0])) + around + 1);
                    win.y1 = std::max(win.y1, int(std::floor(b.center[1])) + around + 1);
                }
                win = {std::max(win.x0, 0), std::max(win.y0, 0), std::min(win.x1, w), std::min(win.y1, h)};
                mine.push_back(t);
                windows.push_back(win);
                offsets.push_back(offsets.back() + win.size());
            }
        if (copies.size() < offsets.back()) copies.resize(offsets.back());
        tbb::parallel_for(size_t(0), mine.size(), [&](size_t at) {
            const size_t m = reverse ? mine.size() - 1 - at : at;
            const Window& win = windows[m];
            float* copy = copies.data() + offsets[m];
            for (int y = win.y0; y < win.y1; ++y)
                std::copy_n(res.r.data() + size_t(y) * size_t(w) + size_t(win.x0), win.width(),
                            copy + size_t(y - win.y0) * win.width());
            const ResidualView view{copy, win, res};
            std::vector<float>& s = scratch.local();
            double sum = 0;
            for (uint32_t k : tiles[mine[m]]) sum += fn(view, balls[k], s);
            changes[mine[m]] = sum;
        });
        // The windows of one colour are disjoint (each lies within its tile widened by
        // reach + 1), so writing them back in parallel is as deterministic as in order.
        tbb::parallel_for(size_t(0), mine.size(), [&](size_t m) {
            const Window& win = windows[m];
            for (int y = win.y0; y < win.y1; ++y)
                std::copy_n(copies.data() + offsets[m] + size_t(y - win.y0) * win.width(), win.width(),
                            res.r.data() + size_t(y) * size_t(w) + size_t(win.x0));
        });
    }
    double total = 0;
    for (double c : changes) total += c;
    return total;
}

// One sweep of refitOne over every metaball; returns the change of the squared error.
double refitSweep(Residual& res, std::vector<Metaball>& balls, float reach, bool reverse = false) {
    return sweepByTiles(
        res, balls, reach, [](const Metaball& b) { return b.radius; },
        [](const ResidualView& view, Metaball& b, std::vector<float>&) { return refitOne(view, b); }, reverse);
}

// The greedy pass sums its candidate radii on two threads when the largest is at least this
// (pixels): below it a disc's sums take less time than handing them out.
constexpr float kParallelRadius = 8.0f;

// The radii the greedy pass tries: delta, delta sqrt 2, delta 2, ... up to R* (and R* itself).
std::vector<float> greedyRadii(float delta, float maxRadius) {
    std::vector<float> radii;
    for (float r = delta; r < maxRadius * 0.999f; r *= std::sqrt(2.0f)) radii.push_back(r);
    radii.push_back(maxRadius);
    return radii;
}

}  // namespace

double optimalDensity(double s1, double s2, double gain) {
    if (s2 <= 0 || gain <= 0) return 0.0;
    return std::max(0.0, s1 / (gain * s2));
}

std::vector<Metaball> refitDensities(const Image& target, std::span<const float> base, float gain,
                                     std::vector<Metaball> balls, int sweeps) {
    Residual res(target, gain);
    res.recompute(base, balls);
    float reach = 0;
    for (const Metaball& b : balls) reach = std::max(reach, b.radius);
    for (int s = 0; s < sweeps; ++s) res.sumSq += refitSweep(res, balls, reach);
    return balls;
}

GreedyOutcome fitRefined(const Image& target, std::span<const float> base, std::span<const uint8_t> cloud, float gain,
                         const FitOptions& options, const RefinedStages& stages, std::span<const float> topCapPx) {
    const int w = target.width, h = target.height;
    const auto start = std::chrono::steady_clock::now();
    const size_t validPixels = target.validCount();
    const std::vector<float> radii = greedyRadii(options.initialRadius, options.maxRadius);
    const RefineLimits limits{std::min(0.75f, options.initialRadius), options.maxRadius, float(w), float(h), 4.0f};
    const float reach = options.maxRadius + limits.maxMove;

    Residual res(target, gain);
    GreedyOutcome out;
    std::vector<Metaball>& balls = out.metaballs;
    res.recompute(base, balls);
    std::vector<uint8_t> candidate(cloud.begin(), cloud.end());

    auto report = [&] {
        if (!options.progress) return;
        double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        options.progress({int(balls.size()), res.mse(validPixels), secs});
    };

    // Greedy pass: at the cloud pixel of largest residual, the radius whose exact density
    // (closed form) lowers Eq. 2 the most; stops at the budget or the tolerance.
    auto greedy = [&] {
        const ResidualView whole = wholeImage(res);
        MaxTracker tracker(w, h, res.r, candidate);
        SurfaceGrid grid(w, h, options.maxRadius);
        for (size_t k = 0; k < balls.size(); ++k) grid.insert(balls[k], uint32_t(k));
        std::vector<std::pair<double, double>> sums(radii.size());
        while (int(balls.size()) < options.maxMetaballs && res.mse(validPixels) >= options.tolerance) {
            if ((balls.size() & 63) == 0) checkInterrupt();
            MaxTracker::Best best = tracker.best();
            if (!best.found || best.value <= 0) break;
            const int px = int(best.index % size_t(w)), py = int(best.index / size_t(w));
            const float cx = float(px) + 0.5f, cy = float(py) + 0.5f;
            // The candidates' sums are independent: the largest radius (about half the pixels, as
            // R^2 doubles from one to the next) on one thread, the others on another; the same
            // sums as one loop, so the same choice.
            auto sumsOf = [&](size_t from, size_t to) {
                for (size_t i = from; i < to; ++i) sums[i] = whole.sums(cx, cy, radii[i]);
            };
            if (radii.back() >= kParallelRadius)
                tbb::parallel_invoke([&] { sumsOf(radii.size() - 1, radii.size()); },
                                     [&] { sumsOf(0, radii.size() - 1); });
            else sumsOf(0, radii.size());
            double bestGain = 0, bestQ = 0;
            float bestR = 0;
            for (size_t i = 0; i < radii.size(); ++i) {
                const float R = radii[i];
                const auto [s1, s2] = sums[i];
                if (s1 <= 0 || s2 <= 0) continue;
                double decrease = s1 * s1 / s2;  // -(change of the squared error) at q = S1 / (g S2)
                if (decrease > bestGain) {
                    bestGain = decrease;
                    bestQ = optimalDensity(s1, s2, gain);
                    bestR = R;
                }
            }
            if (bestGain <= 0) {
                candidate[best.index] = 0;
                tracker.update(px, py, px, py);
                ++out.deleted;
                continue;
            }
            Metaball ball;
            ball.center = {cx, cy, grid.surfaceHeight(balls, cx, cy, *options.baseHeight, *options.verticalScale)};
            ball.radius = bestR;
            ball.density = float(bestQ);
            ball.center[2] = cappedCentreHeight(ball.center[2], cx, cy, bestR, *options.verticalScale, topCapPx);
            res.sumSq += whole.add(ball, 1.0f);
            grid.insert(ball, uint32_t(balls.size()));
            balls.push_back(ball);
            const int around = int(std::ceil(bestR)) + 1;
            tracker.update(px - around, py - around, px + around, py + around);
            report();
        }
    };

    auto refit = [&] { res.sumSq += refitSweep(res, balls, reach, options.reverseTileOrder); };
    // A step moves the centre and changes the radius by at most maxMove each.
    auto refine = [&] {
        res.sumSq += sweepByTiles(
            res, balls, reach, [&](const Metaball& b) { return b.radius + 2.0f * limits.maxMove; },
            [&](const ResidualView& view, Metaball& b, std::vector<float>& scratch) {
                return refineOne(view, b, limits, scratch);
            },
            options.reverseTileOrder);
    };

    if (options.start) {
        // A coherent fit: the given metaballs (those over the image) fitted to this image by
        // Gauss-Newton first (their centres, radii and densities follow the cloud from where the
        // flow put them) and then the joint refit, twice; those at density 0 (cloud that
        // vanished) make room for the greedy pass. Refitting the densities alone first would zero
        // a fifth of them on Irma, where a move of a pixel or two keeps most (docs/animation.md).
        for (const Metaball& b : options.start->metaballs)
            if (b.center[0] >= 0 && b.center[0] <= float(w) && b.center[1] >= 0 && b.center[1] <= float(h) &&
                b.density > 0)
                balls.push_back(b);
        res.recompute(base, balls);
        for (int pass = 0; pass < 2; ++pass) {
            for (int sweep = 0; sweep < 3; ++sweep) refine();
            refit();
        }
        std::erase_if(balls, [](const Metaball& b) { return !(b.density > 0.0f); });
        res.recompute(base, balls);
        report();
    }
    greedy();
    for (int round = 0; round < stages.rounds; ++round) {
        // Joint refit of the densities, then Gauss-Newton on every metaball's parameters.
        refit();
        refit();
        if (stages.refine) {
            for (int sweep = 0; sweep < 3; ++sweep) refine();
            refit();
        }
        report();
        if (!stages.refill) continue;
        // Metaballs whose density reached zero free their place in the budget.
        size_t before = balls.size();
        std::erase_if(balls, [](const Metaball& b) { return !(b.density > 0.0f); });
        // The sweeps' windows are not needed until the next sweep: free them so that they do not
        // add to the peak of the synthesis and the greedy pass.
        std::vector<float>().swap(res.copies);
        res.recompute(base, balls);  // also clears the drift of the incremental updates
        if (balls.size() < before || int(balls.size()) < options.maxMetaballs) greedy();
    }
    refit();
    refit();
    std::erase_if(balls, [](const Metaball& b) { return !(b.density > 0.0f); });
    report();
    return out;
}

}  // namespace nephele
