#include "nephele/util/flag_check.h"

#include <cmath>

#include <fmt/format.h>

namespace nephele {

void checkFlagRange(double v, double lo, double hi, const char* flag) {
    if (!(v >= lo && v <= hi)) throw UsageError(fmt::format("{} must be in [{:g}, {:g}], got {:g}", flag, lo, hi, v));
}

void checkFlagPositive(double v, const char* flag) {
    if (!(v > 0) || !std::isfinite(v)) throw UsageError(fmt::format("{} must be a positive number, got {:g}", flag, v));
}

void checkFlagNonNegative(double v, const char* flag) {
    if (!(v >= 0) || !std::isfinite(v)) throw UsageError(fmt::format("{} must be >= 0, got {:g}", flag, v));
}

void checkFlagFinite(double v, const char* flag) {
    if (!std::isfinite(v)) throw UsageError(fmt::format("{} must be a number", flag));
}

}  // namespace nephele
