// interrupt.h: stopping long work cleanly on Ctrl-C (SIGINT) or SIGTERM.
#pragma once

namespace nephele {

// Installs handlers for SIGINT and SIGTERM that only raise a flag (async-signal-safe).
void installInterruptHandler();

// True once an interrupt arrived.
bool interrupted();

// Throws Interrupted if an interrupt arrived: long loops call it between units of work, so
// outputs already written stay whole (each is renamed into place complete) and none is partial.
void checkInterrupt();

// The exception checkInterrupt throws; main() turns it into exit status 130.
struct Interrupted {};

}  // namespace nephele
