#include "nephele/util/progress.h"

#include <cstdio>

#include <unistd.h>

namespace nephele {

bool stderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

ProgressLine::ProgressLine(bool enabled, std::chrono::milliseconds interval)
    : enabled_(enabled && stderrIsTerminal()), interval_(interval), last_(std::chrono::steady_clock::now()) {}

ProgressLine::~ProgressLine() { finish(); }

bool ProgressLine::due() const { return enabled_ && std::chrono::steady_clock::now() - last_ >= interval_; }

void ProgressLine::show(const std::string& text) {
    if (!enabled_) return;
    std::fprintf(stderr, "\r%s\033[K", text.c_str());
    std::fflush(stderr);
    shown_ = true;
    last_ = std::chrono::steady_clock::now();
}

void ProgressLine::finish() {
    if (enabled_ && shown_) std::fputc('\n', stderr);
    shown_ = false;
}

}  // namespace nephele
