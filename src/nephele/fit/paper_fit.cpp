#include "nephele/fit/paper_fit.h"

#include "nephele/core/synthesis.h"
#include "nephele/fit/surface_grid.h"
#include "nephele/util/interrupt.h"
#include "nephele/util/max_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <tbb/parallel_for.h>

namespace nephele {

namespace {

double deltaError(std::span<const double> s1, std::span<const double> s2, double gain, size_t k, double q) {
    return gain * gain * q * q * s2[k] - 2.0 * gain * q * s1[k];
}

}  // namespace

RadiusDensity walkSect33(std::span<const double> s1, std::span<const double> s2, double gain, double q0, double w) {
    // Fig. 3b: for a fixed density, the radius from delta up by d while the error decreases.
    auto radiusWalk = [&](double q, size_t& k) {
        k = 0;
        double e = deltaError(s1, s2, gain, 0, q);
        while (k + 1 < s1.size()) {
            const double next = deltaError(s1, s2, gain, k + 1, q);
            if (!(next < e)) break;
            e = next;
            ++k;
        }
        return e;
    };
    RadiusDensity out;
    if (!(q0 > 0) || s1.empty()) return out;
    size_t k = 0;
    double e = radiusWalk(q0, k), q = q0;
    // Fig. 3c-d: the density down by w (q0 - n w, not a running sum, so that no rounding
    // accumulates) while the error at the walked radius decreases.
    for (int n = 1;; ++n) {
        const double qn = q0 - double(n) * w;
        if (qn <= 0) {
            // The density would reach 0, which adds nothing (error change 0): the walk goes
            // there, and the metaball is deleted, unless q still lowers the error.
            break;
        }
        out.densitySteps = n;
        size_t kn = 0;
        const double en = radiusWalk(qn, kn);
        if (!(en < e)) break;
        e = en, q = qn, k = kn;
    }
    if (!(e < 0)) return out;  // deleted: density 0
    out.radiusIndex = k;
    out.density = q;
    out.deltaError = e;
    return out;
}

RadiusDensity gridSearch(std::span<const double> s1, std::span<const double> s2, double gain, double q0, double w) {
    RadiusDensity out;
    double bestDelta = 0;
    for (int n = 0;; ++n) {
        const double q = q0 - double(n) * w;
        if (q <= 0) break;
        out.densitySteps = n;
        for (size_t k = 0; k < s1.size(); ++k) {
            const double d = deltaError(s1, s2, gain, k, q);
            if (d < bestDelta) {
                bestDelta = d;
                out.density = q;
                out.radiusIndex = k;
            }
        }
    }
    out.deltaError = bestDelta;
    if (out.density <= 0) out = RadiusDensity{0, 0, 0, out.densitySteps};
    return out;
}

GreedyOutcome fitPaper(const Image& target, std::span<const float> base, std::span<const uint8_t> cloud, float gain,
                       const FitOptions& options, std::span<const float> topCapPx) {
    const int w = target.width, h = target.height;
    const size_t n = target.size();
    const auto start = std::chrono::steady_clock::now();

    // Step 1 gave the cloud regions; the synthesized image starts as the background (Eq. 6).
    std::vector<float> synth(base.begin(), base.end());
    std::vector<float> residual(n, 0.0f);  // the image of difference, I_true - I
    double sumSq = 0;
    size_t validPixels = 0;
    for (size_t i = 0; i < n; ++i) {
        if (!target.valid[i]) continue;
        residual[i] = target.pixels[i] - synth[i];
        sumSq += double(residual[i]) * residual[i];
        ++validPixels;
    }
    std::vector<uint8_t> candidate(cloud.begin(), cloud.end());
    MaxTracker tracker(w, h, residual, candidate);

    // The radii of the search: delta, delta + d, ..., up to R*.
    std::vector<float> radii;
    for (float r = options.initialRadius; r <= options.maxRadius + 1e-4f; r += options.radiusStep) radii.push_back(r);
    const size_t nR = radii.size();
    std::vector<double> s1(nR), s2(nR);

    SurfaceGrid grid(w, h, options.maxRadius);
    GreedyOutcome out;
    const double mseScale = validPixels ? 1.0 / double(validPixels) : 0.0;

    while (int(out.metaballs.size()) < options.maxMetaballs && sumSq * mseScale >= options.tolerance) {
        if ((out.metaballs.size() & 63) == 0) checkInterrupt();
        // Steps 2 and 6: the cloud pixel of largest residual.
        MaxTracker::Best best = tracker.best();
        if (!best.found || best.value <= 0) break;
        const int px = int(best.index % size_t(w)), py = int(best.index / size_t(w));
        Metaball ball;
        ball.center = {float(px) + 0.5f, float(py) + 0.5f, 0.0f};
        // Sect. 3.2: on the base plane, or at the nearest intersection with placed metaballs.
        ball.center[2] = grid.surfaceHeight(out.metaballs, ball.center[0], ball.center[1], *options.baseHeight,
                                            *options.verticalScale);

        // Sect. 3.3. The change of Eq. 2 for radius R and density q is, over the footprint,
        // sum (r - g q F)^2 - r^2 = g^2 q^2 S2(R) - 2 g q S1(R) with S1 = sum F r, S2 = sum F^2,
        // so each (R, q) of the search costs O(1) once S1 and S2 are known for every R.
        tbb::parallel_for(size_t(0), nR, [&](size_t k) {
            double a = 0, b = 0;
            float R = radii[k];
            forEachFootprintPixel(w, h, ball.center[0], ball.center[1], R, [&](size_t i, int, int, float b2) {
                if (!target.valid[i]) return;
                double F = chordIntegral(b2, R);
                a += F * residual[i];
                b += F * F;
            });
            s1[k] = a;
            s2[k] = b;
        });
        // Initial density (Fig. 3a): the metaball of radius delta alone gives the pixel its
        // intensity, (I_true - kappa1 Ib) / (g F(0, delta)) as the paper writes it; the grid
        // starts from the residual r = I_true - I instead, which the pixel still lacks.
        const float lacking =
            options.method == FitMethod::grid ? best.value : target.pixels[best.index] - base[best.index];
        const double q0 = lacking / (gain * chordIntegral(0.0f, radii[0]));
        const double wStep = options.densityStep ? double(*options.densityStep) : q0 / 256.0;
        const RadiusDensity found = options.method == FitMethod::grid ? gridSearch(s1, s2, gain, q0, wStep)
                                                                      : walkSect33(s1, s2, gain, q0, wStep);
        if (found.density <= 0) {
            // Deleted: its pixel is not tried again.
            candidate[best.index] = 0;
            tracker.update(px, py, px, py);
            ++out.deleted;
            continue;
        }
        const size_t bestK = found.radiusIndex;
        const double bestQ = found.density;
        ball.radius = radii[bestK];
        ball.density = float(bestQ);
        ball.center[2] = cappedCentreHeight(ball.center[2], ball.center[0], ball.center[1], ball.radius,
                                            *options.verticalScale, topCapPx);

        // Step 4, Eq. 8: update the synthesized image, the residual and the error on the footprint.
        double change = 0;
        const float gq = gain * ball.density;
        forEachFootprintPixel(w, h, ball.center[0], ball.center[1], ball.radius, [&](size_t i, int, int, float b2) {
            synth[i] += gq * chordIntegral(b2, ball.radius);
            if (!target.valid[i]) return;
            float r = target.pixels[i] - synth[i];
            change += double(r) * r - double(residual[i]) * residual[i];
            residual[i] = r;
        });
        sumSq = std::max(0.0, sumSq + change);
        const int reach = int(std::ceil(ball.radius)) + 1;
        tracker.update(px - reach, py - reach, px + reach, py + reach);
        grid.insert(ball, uint32_t(out.metaballs.size()));
        out.metaballs.push_back(ball);

        if (options.progress) {
            double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            options.progress({int(out.metaballs.size()), sumSq * mseScale, secs});
        }
    }
    return out;
}

}  // namespace nephele
