// progress.h: a progress line on stderr for long work, shown only when stderr is a terminal.
#pragma once

#include <chrono>
#include <string>

namespace nephele {

// Rewrites one status line ("\r...") at most every interval; finish() ends it with a newline.
class ProgressLine {
public:
    // enabled = false (or stderr not a terminal) makes every call a no-op.
    explicit ProgressLine(bool enabled, std::chrono::milliseconds interval = std::chrono::milliseconds(250));
    ~ProgressLine();
    ProgressLine(const ProgressLine&) = delete;
    ProgressLine& operator=(const ProgressLine&) = delete;

    // True when a new line is due: the caller then formats it and calls show().
    bool due() const;
    void show(const std::string& text);
    void finish();

private:
    bool enabled_;
    bool shown_ = false;
    std::chrono::milliseconds interval_;
    std::chrono::steady_clock::time_point last_;
};

// True when stderr is an interactive terminal.
bool stderrIsTerminal();

}  // namespace nephele
