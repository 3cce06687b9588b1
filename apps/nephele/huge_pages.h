// huge_pages.h: the CLI's heap on transparent huge pages (issue 20, the render's fixed costs).
#pragma once

#include <string>

namespace nephele::cli {

// Where the kernel gives transparent huge pages only to memory that asks for them
// (/sys/kernel/mm/transparent_hugepage/enabled is "madvise", as on this project's machine),
// runs this same program again (/proc/self/exe, the same arguments) with glibc's malloc asking
// for them (GLIBC_TUNABLES=glibc.malloc.hugetlb=1, glibc 2.35 and later); in that second
// process, puts GLIBC_TUNABLES back as it was, so that what nephele starts (ffmpeg, gnuplot)
// sees the user's environment. Does nothing where the user's GLIBC_TUNABLES already names
// glibc.malloc.hugetlb (=0 turns this off), under another mode, or where the exec fails.
//
// Why: on a virtual machine a page fault is dear (about 8 us a 4 KiB page here), and a render's
// fixed costs are mostly first touches of memory (the model's text and its JSON tree, images):
// with 2 MiB pages they fault 512 times less often. The tunable is read once, when a process
// starts, so it cannot be set from inside. Call first thing in main, before any thread.
void restartWithHugePageMalloc(char** argv);

// What restartWithHugePageMalloc did, for --verbose: a line such as "malloc on transparent huge
// pages (glibc.malloc.hugetlb=1)".
std::string hugePageMallocStatus();

}  // namespace nephele::cli
