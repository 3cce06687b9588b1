#include "nephele/refined_fit.h"

#include "nephele/interrupt.h"
#include "nephele/max_tracker.h"
#include "nephele/surface_grid.h"
#include "nephele/synthesis.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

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

// The residual r = I_true - I of the current model on the valid pixels (0 elsewhere), with
// weights wt = 1 on valid pixels and 0 elsewhere, so the footprint loops need no branch.
struct Residual {
    const Image& target;
    int w, h;
    float gain;
    std::vector<float> r, wt;
    double sumSq = 0;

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

    // Footprint sums S1 = sum F r and S2 = sum F^2 over the valid pixels.
    std::pair<double, double> sums(float cx, float cy, float R) const {
        const float invR2 = 1.0f / (R * R), rk = R * (16.0f / 945.0f);
        double s1 = 0, s2 = 0;
        forEachFootprintRow(w, 0, h, cx, cy, R, [&](size_t row, int x0, int x1, float dy) {
            const float* rr = r.data() + row;
            const float* ww = wt.data() + row;
            const float dy2 = dy * dy;
            float a = 0, b = 0;
            for (int x = x0; x <= x1; ++x) {
                float dx = float(x) + 0.5f - cx;
                float F = chordRow(dx * dx + dy2, invR2, rk);
                a += F * rr[x];
                b += F * F * ww[x];
            }
            s1 += a;
            s2 += b;
        });
        return {s1, s2};
    }

    // Adds scale * gain * q F of ball to the model (r decreases); returns the change of sumSq,
    // which the caller adds (so tiles processed in parallel can each keep their own).
    double add(const Metaball& ball, float scale) {
        const float c = scale * gain * ball.density, R = ball.radius;
        const float invR2 = 1.0f / (R * R), rk = R * (16.0f / 945.0f);
        const float cx = ball.center[0];
        double change = 0;
        forEachFootprintRow(w, 0, h, cx, ball.center[1], R, [&](size_t row, int x0, int x1, float dy) {
            float* rr = r.data() + row;
            const float* ww = wt.data() + row;
            const float dy2 = dy * dy;
            float ch = 0;
            for (int x = x0; x <= x1; ++x) {
                float dx = float(x) + 0.5f - cx;
                float old = rr[x];
                float nr = old - c * chordRow(dx * dx + dy2, invR2, rk) * ww[x];
                rr[x] = nr;
                ch += nr * nr - old * old;
            }
            change += ch;
        });
        return change;
    }

    double mse(size_t validPixels) const { return validPixels ? std::max(0.0, sumSq) / double(validPixels) : 0.0; }
};

// Moves one density to its exact optimum with the others fixed (NNLS coordinate descent,
// clamped at 0); returns the change of the squared error.
double refitOne(Residual& res, Metaball& b) {
    auto [s1, s2] = res.sums(b.center[0], b.center[1], b.radius);
    if (s2 <= 0) return 0;
    double q = std::max(0.0, double(b.density) + s1 / (double(res.gain) * s2));
    float dq = float(q) - b.density;
    if (dq == 0.0f) return 0;
    Metaball delta = b;
    delta.density = dq;
    b.density = float(q);
    return res.add(delta, 1.0f);
}

struct RefineLimits {
    float minRadius, maxRadius;
    float width, height;
    float maxMove;  // largest change of centre or radius in one step (keeps tiles independent)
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
double refineOne(Residual& res, Metaball& ball, const RefineLimits& lim, std::vector<float>& scratch) {
    const float g = res.gain;
    const float q = ball.density, R = ball.radius, cx = ball.center[0], cy = ball.center[1];
    if (q <= 0) return 0;

    // Normal equations J^T J and J^T r over the footprint; J = d(g q F)/d(q, cx, cy, R).
    std::array<double, 16> H{};
    std::array<double, 4> grad{};
    forEachFootprintPixel(res.w, res.h, cx, cy, R, [&](size_t i, int x, int y, float b2) {
        if (!res.target.valid[i]) return;
        ChordTerms t = chordTerms(b2, R);
        float dx = float(x) + 0.5f - cx, dy = float(y) + 0.5f - cy;
        float J[4] = {g * t.F, g * q * (-2.0f * dx) * t.dFdb2, g * q * (-2.0f * dy) * t.dFdb2, g * q * t.dFdR};
        for (int a = 0; a < 4; ++a) {
            grad[a] += double(J[a]) * res.r[i];
            for (int c = a; c < 4; ++c) H[a * 4 + c] += double(J[a]) * J[c];
        }
    });
    for (int a = 0; a < 4; ++a)
        for (int c = 0; c < a; ++c) H[a * 4 + c] = H[c * 4 + a];

    for (double lambda : {1e-3, 1e-1, 10.0}) {
        std::array<double, 16> A = H;
        for (int a = 0; a < 4; ++a) A[a * 4 + a] += lambda * H[a * 4 + a] + 1e-12;
        std::array<double, 4> step{};
        if (!solve4(A, grad, step)) continue;
        // Keep the step within maxMove in centre and radius.
        double move = std::max({std::abs(step[1]), std::abs(step[2]), std::abs(step[3])});
        if (move > lim.maxMove) {
            double s = lim.maxMove / move;
            for (double& v : step) v *= s;
        }
        Metaball next = ball;
        next.density = float(std::max(0.0, double(q) + step[0]));
        next.center[0] = std::clamp(float(cx + step[1]), 0.0f, lim.width);
        next.center[1] = std::clamp(float(cy + step[2]), 0.0f, lim.height);
        next.radius = std::clamp(float(R + step[3]), lim.minRadius, lim.maxRadius);
        if (next.density == q && next.center == ball.center && next.radius == R) return 0;

        // Change of Eq. 2 over a disc holding both the old and the new footprint.
        const float moved = std::hypot(next.center[0] - cx, next.center[1] - cy);
        const float reach = std::max(R, next.radius) + moved;
        const float oInv = 1.0f / (R * R), oRk = R * (16.0f / 945.0f);
        const float nInv = 1.0f / (next.radius * next.radius), nRk = next.radius * (16.0f / 945.0f);
        const float ncx = next.center[0], ncy = next.center[1], gq = g * q, gn = g * next.density;
        double change = 0;
        scratch.clear();
        forEachFootprintRow(res.w, 0, res.h, cx, cy, reach, [&](size_t row, int x0, int x1, float dy) {
            const float* rr = res.r.data() + row;
            const float* ww = res.wt.data() + row;
            const float ody2 = dy * dy;
            const float ndy = dy + cy - ncy, ndy2 = ndy * ndy;
            size_t at = scratch.size();
            scratch.resize(at + size_t(x1 - x0 + 1));
            float* d = scratch.data() + at;
            float ch = 0;
            for (int x = x0; x <= x1; ++x) {
                float px = float(x) + 0.5f;
                float odx = px - cx, ndx = px - ncx;
                float delta = (gq * chordRow(odx * odx + ody2, oInv, oRk) - gn * chordRow(ndx * ndx + ndy2, nInv, nRk)) * ww[x];
                float nr = rr[x] + delta;
                ch += nr * nr - rr[x] * rr[x];
                d[x - x0] = delta;
            }
            change += ch;
        });
        if (change < 0) {
            size_t at = 0;
            forEachFootprintRow(res.w, 0, res.h, cx, cy, reach, [&](size_t row, int x0, int x1, float) {
                float* rr = res.r.data() + row;
                for (int x = x0; x <= x1; ++x) rr[x] += scratch[at++];
            });
            ball = next;
            return change;
        }
    }
    return 0;
}

// Runs fn(ball, scratch) -> change on every metaball. Metaballs are bucketed by the square tile
// of their centre; tiles of one colour of a 2 x 2 colouring are at least one tile apart, wider
// than any footprint reach, so their metaballs never touch the same pixel and run in parallel.
// Within a tile, metaballs go in index order; the changes are summed in tile order, so the
// result does not depend on the number of threads.
template <class Fn>
double sweepByTiles(std::vector<Metaball>& balls, int w, int h, float reach, Fn&& fn) {
    const float tile = std::max(16.0f, 2.0f * reach + 2.0f);
    const int tx = int(std::ceil(float(w) / tile)) + 1, ty = int(std::ceil(float(h) / tile)) + 1;
    std::vector<std::vector<uint32_t>> tiles(size_t(tx) * size_t(ty));
    for (size_t k = 0; k < balls.size(); ++k) {
        int i = std::clamp(int(std::floor(balls[k].center[0] / tile)), 0, tx - 1);
        int j = std::clamp(int(std::floor(balls[k].center[1] / tile)), 0, ty - 1);
        tiles[size_t(j) * size_t(tx) + size_t(i)].push_back(uint32_t(k));
    }
    std::vector<double> changes(tiles.size(), 0.0);
    tbb::enumerable_thread_specific<std::vector<float>> scratch;
    for (int colour = 0; colour < 4; ++colour) {
        checkInterrupt();
        std::vector<size_t> mine;
        for (int j = colour / 2; j < ty; j += 2)
            for (int i = colour % 2; i < tx; i += 2)
                if (!tiles[size_t(j) * size_t(tx) + size_t(i)].empty()) mine.push_back(size_t(j) * size_t(tx) + size_t(i));
        tbb::parallel_for(size_t(0), mine.size(), [&](size_t m) {
            std::vector<float>& s = scratch.local();
            double sum = 0;
            for (uint32_t k : tiles[mine[m]]) sum += fn(balls[k], s);
            changes[mine[m]] = sum;
        });
    }
    double total = 0;
    for (double c : changes) total += c;
    return total;
}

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
    for (int s = 0; s < sweeps; ++s)
        res.sumSq += sweepByTiles(balls, res.w, res.h, reach, [&](Metaball& b, std::vector<float>&) { return refitOne(res, b); });
    return balls;
}

GreedyOutcome fitRefined(const Image& target, std::span<const float> base, std::span<const uint8_t> cloud, float gain,
                         const FitOptions& options, const RefinedStages& stages) {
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
        MaxTracker tracker(w, h, res.r, candidate);
        SurfaceGrid grid(w, h, options.maxRadius);
        for (size_t k = 0; k < balls.size(); ++k) grid.insert(balls[k], uint32_t(k));
        while (int(balls.size()) < options.maxMetaballs && res.mse(validPixels) >= options.tolerance) {
            if ((balls.size() & 63) == 0) checkInterrupt();
            MaxTracker::Best best = tracker.best();
            if (!best.found || best.value <= 0) break;
            const int px = int(best.index % size_t(w)), py = int(best.index / size_t(w));
            const float cx = float(px) + 0.5f, cy = float(py) + 0.5f;
            double bestGain = 0, bestQ = 0;
            float bestR = 0;
            for (float R : radii) {
                auto [s1, s2] = res.sums(cx, cy, R);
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
            res.sumSq += res.add(ball, 1.0f);
            grid.insert(ball, uint32_t(balls.size()));
            balls.push_back(ball);
            const int around = int(std::ceil(bestR)) + 1;
            tracker.update(px - around, py - around, px + around, py + around);
            report();
        }
    };

    auto refit = [&] {
        res.sumSq += sweepByTiles(balls, w, h, reach, [&](Metaball& b, std::vector<float>&) { return refitOne(res, b); });
    };
    auto refine = [&] {
        res.sumSq += sweepByTiles(balls, w, h, reach,
                                  [&](Metaball& b, std::vector<float>& scratch) { return refineOne(res, b, limits, scratch); });
    };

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
