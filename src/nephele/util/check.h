// check.h: assertions of internal invariants: a failure is a bug in nephele, not bad input, so
// it is not an Error with a message for the user. Checked in every build type (as pbrt-v4's
// CHECK); a failed check prints the file, line and condition and aborts.
#pragma once

#include <cstdio>
#include <cstdlib>

#define NEPHELE_CHECK(condition)                                                                                   \
    do {                                                                                                           \
        if (!(condition)) {                                                                                        \
            std::fprintf(stderr, "%s:%d: internal check failed: %s (a bug in nephele; please report)\n", __FILE__, \
                         __LINE__, #condition);                                                                    \
            std::abort();                                                                                          \
        }                                                                                                          \
    } while (false)
