#include "nephele/fit/background.h"
#include "nephele/fit/classify.h"

#include "nephele/fit/fit.h"
#include "nephele/fit/overlay_mask.h"
#include "nephele/io/image_io.h"
#include "nephele/util/error.h"
#include "test_util.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(Background, IrmaCompositeIsDarkerWhereCloudsMoveAndEqualWhereNothingMoves) {
    std::vector<std::string> names;
    for (const char* t : {"1015", "1115", "1215", "1315", "1415"})
        names.push_back(test::sample(std::string("irma_goes13_ir_20170907_") + t + "Z.png"));
    const OverlayMaskOptions mo = noaaSectorOverlays();
    Image mask = makeOverlayMask(names, mo);
    std::vector<Image> frames;
    for (const std::string& n : names) {
        frames.push_back(loadImage(n));
        applyMask(frames.back(), mask, "mask");
    }
    Image bg = compositeBackground(frames, names);
    size_t still = 0, moving = 0, darker = 0;
    for (size_t i = 0; i < bg.size(); ++i) {
        if (!bg.valid[i]) continue;
        float lo = 1, hi = 0;
        for (const Image& f : frames) {
            ASSERT_GE(f.pixels[i], bg.pixels[i]) << "pixel " << i;  // 10th percentile of 5 = the minimum
            lo = std::min(lo, f.pixels[i]);
            hi = std::max(hi, f.pixels[i]);
        }
        if (lo == hi) {
            ++still;
            EXPECT_EQ(bg.pixels[i], lo);
        } else {
            ++moving;
            darker += bg.pixels[i] < hi;
        }
    }
    EXPECT_GT(still, 1000u);
    EXPECT_GT(moving, 100000u);
    EXPECT_EQ(darker, moving);
    // Over the storms, the composite's mean is below every frame's.
    double bgMean = 0;
    std::vector<double> means(frames.size(), 0);
    size_t n = 0;
    for (int y = 200; y < 380; ++y)
        for (int x = 340; x < 520; ++x) {
            size_t i = size_t(y) * 720 + x;
            if (!bg.valid[i]) continue;
            bgMean += bg.pixels[i];
            for (size_t k = 0; k < frames.size(); ++k) means[k] += frames[k].pixels[i];
            ++n;
        }
    for (double m : means) EXPECT_LT(bgMean / n, m / n);
}

TEST(Background, PercentileAndErrors) {
    std::vector<Image> imgs;
    for (float v : {0.5f, 0.1f, 0.9f, 0.3f, 0.7f}) imgs.push_back(makeImage(2, 1, v));
    imgs[0].valid[1] = 0;
    std::vector<std::string> names(5, "x.png");
    BackgroundOptions o;
    o.percentile = 50;
    Image med = compositeBackground(imgs, names, o);
    EXPECT_FLOAT_EQ(med.pixels[0], 0.5f);
    EXPECT_FLOAT_EQ(med.pixels[1], 0.3f);  // the masked 0.5 is ignored: 0.1 0.3 0.7 0.9 -> rank 1
    imgs.push_back(makeImage(3, 1));
    names.push_back("odd.png");
    try {
        compositeBackground(imgs, names);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("odd.png"), std::string::npos);
    }
}

}  // namespace
}  // namespace nephele

namespace nephele {
namespace {

// A 256 x 192 scene with two clear surfaces (0.20 on the left, cooler land at 0.30 on the right,
// with a little pixel noise) and round clouds of 0.6-0.9 over both, one wide enough to cover
// whole windows.
Image twoSurfaces() {
    Image im = makeImage(256, 192, 0.0f);
    uint32_t h = 12345;
    auto noise = [&] {
        h = h * 1664525U + 1013904223U;
        return float(h >> 8) / 16777216.0f - 0.5f;
    };
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            float v = (x < 128 ? 0.20f : 0.30f) + 0.02f * noise();
            for (auto [cx, cy, r, top] : {std::tuple{60, 60, 20, 0.9f}, std::tuple{200, 140, 14, 0.7f},
                                          std::tuple{190, 50, 10, 0.6f}, std::tuple{64, 150, 40, 0.85f}}) {
                const float d2 = float((x - cx) * (x - cx) + (y - cy) * (y - cy)) / float(r * r);
                if (d2 < 1) v = std::max(v, top * (1 - 0.3f * d2));
            }
            im.pixels[size_t(y) * 256 + size_t(x)] = v;
        }
    return im;
}

TEST(Background, LocalFindsEachSurfaceAndSeesUnderClouds) {
    const Image im = twoSurfaces();
    const Image bg = localBackground(im, {16, 2.0f, 0.25f});
    ASSERT_EQ(bg.width, 256);
    // Away from the boundary between the surfaces, each side's own value; under the wide cloud
    // (64, 150; radius 40) the surface around it, not the cloud.
    EXPECT_NEAR(bg.at(20, 20), 0.20f, 0.015f);
    EXPECT_NEAR(bg.at(235, 20), 0.30f, 0.015f);
    EXPECT_NEAR(bg.at(64, 150), 0.20f, 0.02f);
    EXPECT_NEAR(bg.at(200, 140), 0.30f, 0.02f);
    for (float v : bg.pixels) {
        EXPECT_GE(v, 0.15f);
        EXPECT_LE(v, 0.36f);
    }
    // What it is for: fitted against it, the surfaces are not cloud, and the fit is closer to the
    // image than with the one constant background of the default.
    FitOptions o;
    o.maxMetaballs = 150;
    FitInputs in;
    in.target = im;
    in.pixelSizeKm = 4;
    const FitResult constant = fitMetaballs(in, o);
    in.background = bg;
    const FitResult local = fitMetaballs(in, o);
    std::printf("local background: PSNR %.2f dB against %.2f dB with the constant one\n", local.error.psnrDb,
                constant.error.psnrDb);
    EXPECT_GT(local.error.psnrDb, constant.error.psnrDb + 3.0);
}

// Hot land (0.10) around a narrow cool sea (0.13, 24 px wide: a third of each 64 px window, so
// every window's peak over all its pixels is the land's), with pixel noise (+-0.015), and thin
// clouds (0.24) over both. water is the sea, shifted right by `shift` pixels (a coarse map). The
// sea lies within the guard (as the Mediterranean beside the Sahara in the bundled MTG-I1 disk:
// 35 of 255 against a guard of 38.6); a surface above it is taken for cloud, classes or not.
struct CoolSea {
    Image image = makeImage(256, 192, 0.0f);
    std::vector<uint8_t> water = std::vector<uint8_t>(256 * 192, 0);
    static bool sea(int x) { return x >= 116 && x < 140; }
    explicit CoolSea(int shift) {
        uint32_t h = 777;
        for (int y = 0; y < 192; ++y)
            for (int x = 0; x < 256; ++x) {
                h = h * 1664525U + 1013904223U;
                float v = (sea(x) ? 0.13f : 0.10f) + 0.03f * (float(h >> 8) / 16777216.0f - 0.5f);
                for (auto [cx, cy] : {std::pair{128, 40}, std::pair{60, 150}})
                    if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < 36) v = 0.24f;
                image.pixels[size_t(y) * 256 + size_t(x)] = v;
                water[size_t(y) * 256 + size_t(x)] = sea(x - shift) ? 1 : 0;
            }
    }
};

TEST(Background, LocalWithWaterKeepsACoolSeaBesideHotLandOutOfTheCloud) {
    const CoolSea scene(0);
    const ClearSky clear = estimateClearSky(scene.image);
    ASSERT_LT(0.13f, clear.threshold + 2.0f * (clear.threshold - clear.mode));
    LocalBackgroundOptions o{32, 2.0f, 0.25f};
    // Without the classes the sea stands 0.03 above its surface: a wide thin cloud to the fit.
    const Image plain = localBackground(scene.image, o);
    EXPECT_NEAR(plain.at(128, 120), 0.10f, 0.015f);
    o.water = &scene.water;
    const Image bg = localBackground(scene.image, o);
    EXPECT_NEAR(bg.at(128, 120), 0.13f, 0.01f);  // the sea's own surface
    EXPECT_NEAR(bg.at(30, 100), 0.10f, 0.01f);   // the land's
    EXPECT_NEAR(bg.at(200, 20), 0.10f, 0.01f);
    // The thin clouds stand out over either surface.
    EXPECT_GT(scene.image.at(128, 40) - bg.at(128, 40), 0.09f);
    EXPECT_GT(scene.image.at(60, 150) - bg.at(60, 150), 0.12f);
    // No pixel of the sea, up to its shores, is left above its surface by more than its noise (0.015)
    // and the quantisation: without the classes most are 0.02-0.045 above it.
    for (int y = 0; y < 192; ++y)
        for (int x = 116; x < 140; ++x)
            if ((x - 128) * (x - 128) + (y - 40) * (y - 40) >= 64) {
                ASSERT_LT(scene.image.at(x, y) - bg.at(x, y), 0.025f) << x << " " << y;
            }
}

TEST(Background, ACoarseWaterMaskLeavesNoLineOfCloudAlongTheCoast) {
    // The map's coast 2 px off the image's (kCoastPixels): the two columns of sea taken for land
    // take the higher surface, the sea's, not the land's (which would leave them 0.03 above it:
    // a line of thin cloud along the coast).
    for (int shift : {-2, 2}) {
        const CoolSea scene(shift);
        LocalBackgroundOptions o{32, 2.0f, 0.25f};
        o.water = &scene.water;
        const Image bg = localBackground(scene.image, o);
        // The mean of image - background over two columns (rows 60 on, below the cloud).
        auto excess = [&](int x0) {
            double sum = 0;
            for (int y = 60; y < 192; ++y)
                for (int x = x0; x < x0 + 2; ++x) sum += scene.image.at(x, y) - bg.at(x, y);
            return sum / (2 * 132);
        };
        const int x0 = shift > 0 ? 116 : 138;                           // the sea's pixels the map calls land
        EXPECT_LT(std::abs(excess(x0) - excess(127)), 0.005) << shift;  // as the sea's middle
    }
}

TEST(Background, TheSquareDilationIsTheBruteForceOne) {
    // dilatedSquare (core/image, also --mask's --grow) against the definition, for random masks of
    // a few densities, radii 0 to 12 and sizes smaller and larger than the window.
    uint32_t h = 99;
    for (auto [w, ht] : {std::pair{37, 23}, std::pair{5, 3}, std::pair{1, 40}})
        for (int radius : {0, 1, 2, 5, 12})
            for (uint32_t density : {2u, 20u, 200u}) {
                std::vector<uint8_t> mask(size_t(w) * size_t(ht));
                for (uint8_t& m : mask) {
                    h = h * 1664525U + 1013904223U;
                    m = (h >> 24) < density ? 1 : 0;
                }
                const std::vector<uint8_t> got = dilatedSquare(mask, w, ht, radius);
                for (int y = 0; y < ht; ++y)
                    for (int x = 0; x < w; ++x) {
                        uint8_t any = 0;
                        for (int j = std::max(0, y - radius); j <= std::min(ht - 1, y + radius); ++j)
                            for (int i = std::max(0, x - radius); i <= std::min(w - 1, x + radius); ++i)
                                any |= mask[size_t(j) * size_t(w) + size_t(i)];
                        ASSERT_EQ(got[size_t(y) * size_t(w) + size_t(x)], any) << w << "x" << ht << " r " << radius;
                    }
            }
}

TEST(Background, WaterFromTheBlueMarble) {
    // Dark pixels are water; the map's size and the projection are checked.
    std::array<Image, 3> map;
    for (Image& c : map) c = makeImage(8, 4, 0.5f);
    for (Image& c : map) c.pixels[size_t(1) * 8 + 6] = 0.02f;  // 0 to 45 N, 90 to 135 E: a dark sea
    MapProjection equirect;
    equirect.kind = MapProjection::Kind::equirectangular;
    // A 12 x 6 image (30 degree pixels, not a multiple of the map's 45): its pixels' centres
    // decide. The sea holds those at 105 E, 45 and 15 N; 135 E is the next map pixel's west edge,
    // out (with the pixels' corners instead, 120 E would be in and 60 N out).
    const std::vector<uint8_t> water = waterFromSurfaceMap(map, equirect, 12, 6);
    for (int y = 0; y < 6; ++y)
        for (int x = 0; x < 12; ++x) {
            const bool sea = (y == 1 || y == 2) && x == 9;
            EXPECT_EQ(water[size_t(y) * 12 + size_t(x)], sea ? kWater : kLand) << x << " " << y;
        }
    // A map pixel without data is land.
    map[0].valid[size_t(1) * 8 + 6] = 0;
    EXPECT_EQ(waterFromSurfaceMap(map, equirect, 12, 6)[size_t(2) * 12 + 9], kLand);
    std::array<Image, 3> square;
    for (Image& c : square) c = makeImage(4, 4, 0.5f);
    EXPECT_THROW(waterFromSurfaceMap(square, equirect, 12, 6), Error);
    EXPECT_THROW(waterFromSurfaceMap(map, MapProjection{}, 12, 6), Error);
}

TEST(Background, WaterOnAGeostationaryDisk) {
    // A disk over 60 E: its centre sees 0 N 60 E, its corners no Earth. The map is water from
    // 40 to 80 E (all latitudes), land elsewhere.
    std::array<Image, 3> map;
    for (Image& c : map) c = makeImage(36, 18, 0.5f);  // 10 degree pixels
    for (Image& c : map)
        for (int y = 0; y < 18; ++y)
            for (int x = 22; x < 26; ++x) c.pixels[size_t(y) * 36 + size_t(x)] = 0.0f;  // 40 to 80 E
    MapProjection disk;
    disk.kind = MapProjection::Kind::geostationary;
    disk.subLonDeg = 60;
    disk.diskCx = disk.diskCy = 50;
    disk.diskRadiusPx = 48;
    const std::vector<uint8_t> water = waterFromSurfaceMap(map, disk, 100, 100);
    EXPECT_EQ(water[size_t(50) * 100 + 50], kWater);  // 0 N 60 E
    EXPECT_EQ(water[size_t(50) * 100 + 10], kLand);   // well west of 40 E
    EXPECT_EQ(water[0], kNoSurface);                  // a corner: space
}

TEST(Background, AnAllLandMaskIsNoMask) {
    // One class everywhere: the same surface as without classes, to the bit; and a class with no
    // pixel anywhere reads the surface of all pixels.
    const CoolSea scene(0);
    LocalBackgroundOptions o{32, 2.0f, 0.25f};
    const Image plain = localBackground(scene.image, o);
    const std::vector<uint8_t> land(scene.water.size(), kLand);
    o.water = &land;
    EXPECT_EQ(localBackground(scene.image, o).pixels, plain.pixels);
    const std::vector<uint8_t> none(scene.water.size(), kNoSurface);
    o.water = &none;
    EXPECT_EQ(localBackground(scene.image, o).pixels, plain.pixels);
}

}  // namespace
}  // namespace nephele
