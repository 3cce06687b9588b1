#include "nephele/fit/overlay_mask.h"

#include "nephele/util/error.h"
#include "test_util.h"

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(OverlayMask, PaletteIndicesRowsAndGrowth) {
    test::TempDir dir;
    std::string a = dir.file("a.png"), b = dir.file("b.png");
    std::vector<test::PaletteEntry> pal{{255, 255, 255, 255}, {0, 255, 255, 255}, {50, 50, 50, 255}, {90, 90, 90, 255}};
    // 5x4 images; overlay entries 0 and 1 at different places in the two frames.
    std::vector<double> ia(20, 2), ib(20, 3);
    ia[6] = 0;
    ib[8] = 1;
    test::writeRaster(a, 5, 4, 1, "Byte", ia, pal);
    test::writeRaster(b, 5, 4, 1, "Byte", ib, pal);
    OverlayMaskOptions o;
    o.paletteIndices = {0, 1};
    o.bottomRows = 1;
    Image m = makeOverlayMask({a, b}, o);
    for (int i = 0; i < 20; ++i) EXPECT_EQ(m.pixels[i] > 0, i == 6 || i == 8 || i >= 15) << "pixel " << i;
    o.grow = 1;
    o.bottomRows = 0;
    Image g = makeOverlayMask({a}, o);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 5; ++x) EXPECT_EQ(g.pixels[y * 5 + x] > 0, std::abs(x - 1) <= 1 && std::abs(y - 1) <= 1);
}

TEST(OverlayMask, RejectsNonPaletteAndSizeMismatch) {
    test::TempDir dir;
    std::string grey = dir.file("grey.png"), small = dir.file("small.png"), big = dir.file("big.png");
    test::writeRaster(grey, 2, 2, 1, "Byte", {1, 2, 3, 4});
    EXPECT_THROW(makeOverlayMask({grey}, {}), Error);
    std::vector<test::PaletteEntry> pal{{0, 0, 0, 255}};
    test::writeRaster(small, 2, 2, 1, "Byte", std::vector<double>(4, 0), pal);
    test::writeRaster(big, 3, 2, 1, "Byte", std::vector<double>(6, 0), pal);
    try {
        makeOverlayMask({small, big}, {});
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(big), std::string::npos);
    }
}

TEST(ParseIndexList, RangesAndErrors) {
    EXPECT_EQ(parseIndexList("0-3,7"), (std::vector<int>{0, 1, 2, 3, 7}));
    EXPECT_THROW(parseIndexList("3-1"), Error);
    EXPECT_THROW(parseIndexList("a"), Error);
    EXPECT_THROW(parseIndexList(""), Error);
}

}  // namespace
}  // namespace nephele
