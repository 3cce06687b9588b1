// limits.h: the memory budget. Work whose estimated memory need exceeds it is refused before
// anything large is allocated, with a message that says how to raise it (--memory-budget).
#pragma once

#include "nephele/util/error.h"

#include <cstdint>
#include <string>

namespace nephele {

inline constexpr uint64_t kGiB = uint64_t(1) << 30;
// 8 GiB: a third of the 24 GiB machines nephele is measured on; the 5500 x 5500 fit needs 0.9.
inline constexpr uint64_t kDefaultMemoryBudget = 8 * kGiB;

// The process-wide budget (the CLI sets it from --memory-budget once, before any work).
void setMemoryBudget(uint64_t bytes);
uint64_t memoryBudget();
// The checks of --threads N (>= 0; 0 = all cores) and --memory-budget GIB ([0.001, 1e6]), for
// the CLI and the Python module alike: throws UsageError naming the flag.
void checkRunOptions(int threads, double memoryBudgetGiB);

// Logs the estimate at debug level (--verbose) and throws Error when it is over the budget.
// what describes the work, for example "the density lattice (400 x 300 x 64 nodes)".
void requireMemory(const std::string& what, uint64_t bytes);

// "1.5 GiB", "320 MiB", "12 KiB".
std::string formatBytes(uint64_t bytes);

}  // namespace nephele
