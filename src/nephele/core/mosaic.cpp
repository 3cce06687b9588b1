#include "nephele/core/mosaic.h"

#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct Sight {
    bool seen = false;
    double x = 0, y = 0;    // the pixel where the disk sees the point
    double zenithDeg = 90;  // the satellite's zenith angle at the ground point
    double cosZenith = 0;
};

// How disk sees the ground point g (km, on the sphere).
Sight sight(const CloudModel& disk, const double g[3]) {
    Sight s;
    const MapProjection& p = disk.projection;
    if (!geoPixelFromPoint(p, g, s.x, s.y, &s.cosZenith)) return s;
    if (!(s.x >= 0 && s.x < disk.width && s.y >= 0 && s.y < disk.height)) return s;
    if (std::hypot(s.x - p.diskCx, s.y - p.diskCy) > p.diskRadiusPx) return s;
    s.zenithDeg = std::acos(std::clamp(s.cosZenith, -1.0, 1.0)) / kDeg;
    s.seen = s.zenithDeg < 90;
    return s;
}

// How each disk sees the ground point g (sights), and the weights of mosaicWeights (w).
void sightsAndWeights(std::span<const MosaicDisk> disks, const double g[3], double seamDeg, std::span<Sight> sights,
                      std::span<double> w) {
    for (size_t k = 0; k < disks.size(); ++k) sights[k] = sight(*disks[k].model, g);
    double best = 90;
    for (const Sight& s : sights)
        if (s.seen) best = std::min(best, s.zenithDeg);
    double sum = 0;
    for (size_t k = 0; k < sights.size(); ++k) {
        w[k] = sights[k].seen ? std::max(0.0, 1.0 - (sights[k].zenithDeg - best) / seamDeg) : 0.0;
        sum += w[k];
    }
    for (double& v : w) v = sum > 0 ? v / sum : 0.0;
}

void groundPoint(LatLon p, double g[3]) {
    const Vec3 v = ecefFromLatLon(p, kEarthRadiusKm);
    g[0] = v.x, g[1] = v.y, g[2] = v.z;
}

float sampleImage(const Image& image, double x, double y) {
    const BilinearTaps t = bilinearTaps(image.width, image.height, float(x - 0.5), float(y - 0.5), false);
    return bilinear(t, image.at(t.x0, t.y0), image.at(t.x1, t.y0), image.at(t.x0, t.y1), image.at(t.x1, t.y1));
}

double medianCentreKm(const CloudModel& m) {
    if (m.metaballs.empty()) return 0;
    std::vector<double> z;
    z.reserve(m.metaballs.size());
    for (const Metaball& b : m.metaballs) z.push_back(double(b.center[2]) * m.pixelSizeKm);
    std::nth_element(z.begin(), z.begin() + std::ptrdiff_t(z.size() / 2), z.end());
    return z[z.size() / 2];
}

}  // namespace

void mosaicWeights(std::span<const MosaicDisk> disks, LatLon p, double seamDeg, std::span<double> weights) {
    double g[3];
    groundPoint(p, g);
    std::vector<Sight> sights(disks.size());
    sightsAndWeights(disks, g, seamDeg, sights, weights);
}

void checkMosaicOptions(const MosaicOptions& o) {
    if (!(o.seamDeg > 0 && o.seamDeg <= 90))
        throw UsageError(fmt::format("--seam must be > 0 and <= 90 degrees of zenith angle, got {}", o.seamDeg));
    if (o.width != 0 && (o.width < 16 || o.width % 2 || o.width > 65536))
        throw UsageError(fmt::format("--width must be even and 16 to 65536 pixels, got {}", o.width));
}

MosaicResult mosaicDisks(std::span<const MosaicDisk> disks, const MosaicOptions& options) {
    checkMosaicOptions(options);
    if (disks.empty()) throw Error("a mosaic needs at least one geostationary model");
    double finestKm = 1e30;
    for (const MosaicDisk& d : disks) {
        if (!d.model->projection.isGeostationary())
            throw fileError(d.name, "is not a geostationary model (fit a full disk with --projection geostationary)");
        if (d.background && (d.background->width != d.model->width || d.background->height != d.model->height))
            throw fileError(d.name, fmt::format("its background is {}x{} pixels, the model {}x{}", d.background->width,
                                                d.background->height, d.model->width, d.model->height));
        finestKm = std::min(finestKm, d.model->pixelSizeKm);
    }
    int width = options.width;
    if (width == 0) width = std::min(kMaxMosaicWidth, 2 * int(std::lround(mapPixelSizeKm(1) / finestKm / 2.0)));
    width = std::max(width, 16);
    const int height = width / 2;
    const size_t K = disks.size();

    MosaicResult r;
    CloudModel& m = r.model;
    m.width = width, m.height = height;
    m.pixelSizeKm = mapPixelSizeKm(width);
    m.projection.kind = MapProjection::Kind::equirectangular;
    m.projection.lonWestDeg = -180;
    // Shape and synthesis: the disks' count-weighted means (each metaball's vertical semi-axis
    // is kept in km through its density, below).
    double count = 0, vs = 0, base = 0, kappa = 0, gain = 0;
    for (const MosaicDisk& d : disks) {
        const double n = double(std::max<size_t>(1, d.model->metaballs.size()));
        count += n;
        vs += n * d.model->verticalScale;
        base += n * d.model->baseHeight * d.model->pixelSizeKm;
        kappa += n * d.model->synthesis.kappa1;
        gain += n * d.model->synthesis.gain;
    }
    m.verticalScale = float(vs / count);
    m.baseHeight = float(base / count / m.pixelSizeKm);
    m.synthesis.kappa1 = float(kappa / count);
    m.synthesis.gain = float(gain / count);
    m.source.method = "mosaic";
    for (size_t k = 0; k < K; ++k) m.source.image += (k ? " + " : "") + disks[k].name;
    for (const MosaicDisk& d : disks)
        if (d.model->noise.active()) {
            m.noise = d.model->noise;
            m.noise.scaleKm = noiseScaleKm(d.model->noise, d.model->pixelSizeKm);
            break;
        }

    // The metaballs: each disk's, where its weight is not zero.
    r.parts.resize(K);
    for (size_t k = 0; k < K; ++k) {
        const CloudModel& d = *disks[k].model;
        MosaicPart& part = r.parts[k];
        part.name = disks[k].name;
        part.metaballsIn = d.metaballs.size();
        std::vector<std::vector<Metaball>> kept(d.metaballs.size());
        const double km = d.pixelSizeKm;
        const Vec3 sat = geoSatellitePosition(d.projection);
        tbb::parallel_for(size_t(0), d.metaballs.size(), [&](size_t i) {
            const Metaball& b = d.metaballs[i];
            double p[3];
            if (!geoPointFromPixel(d.projection, b.center[0], b.center[1], double(b.center[2]) * km, p)) return;
            const double r3 = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
            const double u[3] = {p[0] / r3, p[1] / r3, p[2] / r3};
            const double g[3] = {u[0] * kEarthRadiusKm, u[1] * kEarthRadiusKm, u[2] * kEarthRadiusKm};
            std::vector<Sight> sights(K);
            std::vector<double> w(K);
            sightsAndWeights(disks, g, options.seamDeg, sights, w);
            if (!(w[k] > 0)) return;
            // The footprint on the ground: a pixel there is range x the scan angle across the
            // line of sight and 1 / cos(zenith) longer along it (toward the sub-satellite point).
            const double v[3] = {sat.x - g[0], sat.y - g[1], sat.z - g[2]};  // toward the satellite
            const double range = geoRangeKm(d.projection, g);
            const double cosZ = std::max(1e-3, sights[k].cosZenith);
            const LatLon ll = latLonFromEcef({float(p[0]), float(p[1]), float(p[2])});
            const double lat = ll.latDeg * kDeg, lon = ll.lonDeg * kDeg;
            const double east[3] = {-std::sin(lon), std::cos(lon), 0};
            const double north[3] = {-std::sin(lat) * std::cos(lon), -std::sin(lat) * std::sin(lon), std::cos(lat)};
            // t: toward the sub-satellite point along the ground (east at the point itself).
            double te = v[0] * east[0] + v[1] * east[1] + v[2] * east[2];
            double tn = v[0] * north[0] + v[1] * north[1] + v[2] * north[2];
            const double tl = std::hypot(te, tn);
            if (tl > 1e-9) te /= tl, tn /= tl;
            else te = 1, tn = 0;
            const double across = double(b.radius) * km * range / d.projection.satHeightKm;  // km
            const double along = across / cosZ;
            // The footprint's semi-diameters in the map (x east in pixels of p cos(lat), y south).
            const double cosLat = std::max(0.02, std::cos(lat)), pm = m.pixelSizeKm;
            const double A[2] = {-tn * across / (pm * cosLat), -te * across / pm};  // across: t turned 90 deg
            const double B[2] = {te * along / (pm * cosLat), -tn * along / pm};
            // Its principal semi-axes: the singular values of [A B].
            const double a11 = A[0] * A[0] + B[0] * B[0], a12 = A[0] * A[1] + B[0] * B[1],
                         a22 = A[1] * A[1] + B[1] * B[1];
            const double mean = 0.5 * (a11 + a22), diff = std::sqrt(0.25 * (a11 - a22) * (a11 - a22) + a12 * a12);
            const double major = std::sqrt(mean + diff), minor = std::sqrt(std::max(1e-12, mean - diff));
            double dx = a12, dy = (mean + diff) - a11;  // the major axis's direction
            if (std::hypot(dx, dy) < 1e-12) dx = a11 >= a22 ? 1 : 0, dy = a11 >= a22 ? 0 : 1;
            const double dl = std::hypot(dx, dy);
            dx /= dl, dy /= dl;
            // Round metaballs that together hold the footprint's integral of the vertical optical
            // depth, which at the centre is cos(zenith) q vs R (the disk's column along the ray
            // times the cosine): one of the ellipse's area where it is nearly round, else a row
            // of the minor semi-axis along the major one, at most 0.6 of it apart (so that their
            // sum has one crest, as the ellipse does).
            const double ratio = major / minor;
            const int n = ratio < kMosaicRoundRatio
                              ? 1
                              : std::min(kMaxMosaicSplit, 1 + int(std::ceil(2.0 * (major - minor) / (0.6 * minor))));
            const double rb = n == 1 ? std::sqrt(major * minor) : minor;
            const double tau = double(b.density) * cosZ * w[k] * double(d.verticalScale) * double(b.radius) * km;
            const double q = tau * major * minor / (double(n) * double(m.verticalScale) * rb * rb * rb * pm);
            double mx = 0, my = 0;
            mapFromLatLon(m.projection, width, height, ll, mx, my);
            const double step = n > 1 ? 2.0 * (major - minor) / double(n - 1) : 0.0;
            for (int j = 0; j < n; ++j) {
                const double o = (double(j) - 0.5 * double(n - 1)) * step;
                Metaball out;
                double x = mx + o * dx;
                x -= std::floor(x / double(width)) * double(width);  // across the map's edges
                const double y = std::clamp(my + o * dy, 0.0, std::nextafter(double(height), 0.0));
                out.center = {float(x), float(y), float((r3 - kEarthRadiusKm) / pm)};
                out.radius = float(rb);
                out.density = float(q);
                if (out.density > 0) kept[i].push_back(out);
            }
        });
        for (const auto& balls : kept)
            if (!balls.empty()) {
                m.metaballs.insert(m.metaballs.end(), balls.begin(), balls.end());
                ++part.metaballsKept;
            }
    }

    // The map's pixels: background and detail blended by the weights, and the area each leads.
    bool anyDetail = false;
    std::vector<double> detailKm(K);
    for (size_t k = 0; k < K; ++k) {
        anyDetail = anyDetail || !disks[k].model->detail.empty();
        detailKm[k] = medianCentreKm(*disks[k].model);
    }
    r.background = makeImage(width, height, 0.0f);
    if (anyDetail) m.detail.factor.assign(size_t(width) * size_t(height), 1.0f);
    std::vector<std::vector<double>> lead(size_t(height), std::vector<double>(K + 1, 0.0));
    tbb::parallel_for(0, height, [&](int y) {
        std::vector<Sight> sights(K);
        std::vector<double> w(K);
        const double area = std::cos((90.0 - 180.0 * (y + 0.5) / height) * kDeg);
        for (int x = 0; x < width; ++x) {
            double g[3];
            groundPoint(latLonFromMap(m.projection, width, height, x + 0.5, y + 0.5), g);
            sightsAndWeights(disks, g, options.seamDeg, sights, w);
            const size_t o = size_t(y) * size_t(width) + size_t(x);
            double bg = 0, detail = 0, wsum = 0;
            size_t best = K;
            for (size_t k = 0; k < K; ++k) {
                if (!(w[k] > 0)) continue;
                wsum += w[k];
                if (best == K || w[k] > w[best]) best = k;
                const CloudModel& d = *disks[k].model;
                const float ib = disks[k].background ? sampleImage(*disks[k].background, sights[k].x, sights[k].y)
                                                     : d.synthesis.backgroundValue.value_or(0.0f);
                bg += w[k] * ib;
                if (anyDetail) {
                    // The detail of the ray through the point at the disk's typical cloud height.
                    const double s = (kEarthRadiusKm + detailKm[k]) / kEarthRadiusKm;
                    const double q[3] = {g[0] * s, g[1] * s, g[2] * s};
                    double dx = sights[k].x, dy = sights[k].y;
                    geoPixelFromPoint(d.projection, q, dx, dy);
                    detail += w[k] * detailAt(d, float(dx), float(dy));
                }
            }
            lead[size_t(y)][best] += area;
            if (wsum > 0) {
                r.background.pixels[o] = float(bg);
                if (anyDetail) m.detail.factor[o] = quantiseDetail(float(detail));
            } else {
                r.background.valid[o] = 0;
            }
        }
    });
    double total = 0;
    std::vector<double> share(K + 1, 0.0);
    for (const auto& row : lead)
        for (size_t k = 0; k <= K; ++k) share[k] += row[k], total += row[k];
    for (size_t k = 0; k < K; ++k) r.parts[k].leadArea = share[k] / total;
    r.unseenArea = share[K] / total;
    return r;
}

}  // namespace nephele
