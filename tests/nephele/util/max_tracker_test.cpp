#include "nephele/util/max_tracker.h"

#include <random>

#include <gtest/gtest.h>

namespace nephele {
namespace {

TEST(MaxTracker, AgreesWithBruteForceUnderUpdates) {
    const int w = 53, h = 37;
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1, 1);
    std::vector<float> v(size_t(w) * h);
    std::vector<uint8_t> cand(v.size());
    for (size_t i = 0; i < v.size(); ++i) {
        v[i] = std::round(u(rng) * 8) / 8;  // many ties
        cand[i] = rng() % 4 != 0;
    }
    MaxTracker t(w, h, v, cand, 8);
    for (int step = 0; step < 300; ++step) {
        int x0 = int(rng() % w), y0 = int(rng() % h), x1 = std::min(w - 1, x0 + int(rng() % 9)),
            y1 = std::min(h - 1, y0 + int(rng() % 9));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                v[size_t(y) * w + x] = std::round(u(rng) * 8) / 8;
                if (rng() % 5 == 0) cand[size_t(y) * w + x] = 0;
            }
        t.update(x0, y0, x1, y1);
        size_t bi = 0;
        bool found = false;
        for (size_t i = 0; i < v.size(); ++i)
            if (cand[i] && (!found || v[i] > v[bi])) bi = i, found = true;
        MaxTracker::Best b = t.best();
        ASSERT_EQ(b.found, found);
        if (found) {
            EXPECT_EQ(b.index, bi) << "step " << step;
            EXPECT_EQ(b.value, v[bi]);
        }
    }
}

TEST(MaxTracker, EmptyWhenNoCandidate) {
    std::vector<float> v(16, 1.0f);
    std::vector<uint8_t> c(16, 0);
    MaxTracker t(4, 4, v, c);
    EXPECT_FALSE(t.best().found);
}

}  // namespace
}  // namespace nephele
