// interrupt.h: stopping long work cleanly on Ctrl-C (SIGINT) or SIGTERM.
#pragma once

namespace nephele {

// Installs handlers for SIGINT and SIGTERM that only raise a flag (async-signal-safe).
void installInterruptHandler();

// True once an interrupt arrived.
bool interrupted();

// Raises the flag as the handlers do (async-signal-safe): for hosts with their own signal
// handling (the Python module) and for a caller that stops long work. clearInterrupt lowers it
// again once the host has answered the interrupt, so that later calls run.
void requestInterrupt();
void clearInterrupt();

// Throws Interrupted if an interrupt arrived: long loops call it between units of work, so
// outputs already written stay whole (each is renamed into place complete) and none is partial.
void checkInterrupt();

// The exception checkInterrupt throws; main() turns it into exit status 130.
struct Interrupted {};

}  // namespace nephele
