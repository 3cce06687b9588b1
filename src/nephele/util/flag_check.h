// flag_check.h: the range checks of the options the CLI's flags and the Python keywords set,
// written once here so that both give the same message (the CLI maps UsageError to exit 2).
#pragma once

#include "nephele/util/error.h"

namespace nephele {

// Each throws UsageError naming the flag as the CLI spells it, with the value found:
// "--threshold must be in [0, 1], got 2".
void checkFlagRange(double value, double lo, double hi, const char* flag);
// "--tolerance must be a positive number, got 0" (NaN and infinity included).
void checkFlagPositive(double value, const char* flag);
// "--max-metaballs must be >= 0, got -1".
void checkFlagNonNegative(double value, const char* flag);
// "--azimuth must be a number" (NaN and infinity are not).
void checkFlagFinite(double value, const char* flag);

}  // namespace nephele
