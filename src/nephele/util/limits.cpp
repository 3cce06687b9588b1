#include "nephele/util/limits.h"

#include "nephele/util/flag_check.h"

#include <atomic>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace nephele {

namespace {
std::atomic<uint64_t> gBudget{kDefaultMemoryBudget};
}  // namespace

void setMemoryBudget(uint64_t bytes) { gBudget = bytes; }
uint64_t memoryBudget() { return gBudget; }

void checkRunOptions(int threads, double memoryBudgetGiB) {
    checkFlagNonNegative(threads, "--threads");
    checkFlagRange(memoryBudgetGiB, 0.001, 1e6, "--memory-budget");
}

std::string formatBytes(uint64_t bytes) {
    if (bytes >= kGiB) return fmt::format("{:.1f} GiB", double(bytes) / double(kGiB));
    if (bytes >= (uint64_t(1) << 20)) return fmt::format("{:.0f} MiB", double(bytes) / double(uint64_t(1) << 20));
    return fmt::format("{:.0f} KiB", double(bytes) / 1024.0);
}

void requireMemory(const std::string& what, uint64_t bytes) {
    const uint64_t budget = gBudget;
    spdlog::debug("memory: {} needs about {} (budget {})", what, formatBytes(bytes), formatBytes(budget));
    if (bytes > budget)
        throw Error(
            fmt::format("{} needs about {} of memory, over the budget of {}; raise it with "
                        "--memory-budget GIB if the machine has the memory",
                        what, formatBytes(bytes), formatBytes(budget)));
}

}  // namespace nephele
