#include "nephele/util/interrupt.h"

#include <csignal>

namespace nephele {

namespace {

volatile std::sig_atomic_t gInterrupted = 0;

extern "C" void onInterrupt(int) { gInterrupted = 1; }

}  // namespace

void installInterruptHandler() {
    struct sigaction sa {};
    sa.sa_handler = onInterrupt;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
}

bool interrupted() { return gInterrupted != 0; }

void requestInterrupt() { gInterrupted = 1; }

void clearInterrupt() { gInterrupted = 0; }

void checkInterrupt() {
    if (gInterrupted) throw Interrupted{};
}

}  // namespace nephele
