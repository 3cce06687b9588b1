#include "nephele/util/flag_check.h"

#include "nephele/util/limits.h"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace nephele {
namespace {

// The message a check throws, or "" when it passes.
template <class F>
std::string usageMessage(F&& check) {
    try {
        check();
    } catch (const UsageError& e) {
        return e.what();
    }
    return "";
}

TEST(FlagCheck, MessagesNameTheFlagAndTheValue) {
    EXPECT_EQ(usageMessage([] { checkFlagRange(2, 0, 1, "--threshold"); }), "--threshold must be in [0, 1], got 2");
    EXPECT_EQ(usageMessage([] { checkFlagRange(1e7, 0.001, 1e6, "--memory-budget"); }),
              "--memory-budget must be in [0.001, 1e+06], got 1e+07");
    EXPECT_EQ(usageMessage([] { checkFlagPositive(0, "--tolerance"); }),
              "--tolerance must be a positive number, got 0");
    EXPECT_EQ(usageMessage([] { checkFlagNonNegative(-1, "--max-metaballs"); }),
              "--max-metaballs must be >= 0, got -1");
    EXPECT_EQ(usageMessage([] { checkFlagFinite(std::nan(""), "--azimuth"); }), "--azimuth must be a number");
    EXPECT_EQ(usageMessage([] { checkRunOptions(-2, 8); }), "--threads must be >= 0, got -2");
}

TEST(FlagCheck, EndsPassAndNaNAndInfinityFail) {
    const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
    EXPECT_EQ(usageMessage([] { checkFlagRange(0, 0, 1, "--x"); }), "");
    EXPECT_EQ(usageMessage([] { checkFlagRange(1, 0, 1, "--x"); }), "");
    EXPECT_EQ(usageMessage([] { checkFlagNonNegative(0, "--x"); }), "");
    EXPECT_EQ(usageMessage([] { checkRunOptions(0, 0.001); }), "");
    for (double bad : {nan, inf, -inf}) {
        EXPECT_NE(usageMessage([&] { checkFlagRange(bad, 0, 1, "--x"); }), "") << bad;
        EXPECT_NE(usageMessage([&] { checkFlagPositive(bad, "--x"); }), "") << bad;
        EXPECT_NE(usageMessage([&] { checkFlagNonNegative(bad, "--x"); }), "") << bad;
        EXPECT_NE(usageMessage([&] { checkFlagFinite(bad, "--x"); }), "") << bad;
    }
}

}  // namespace
}  // namespace nephele
