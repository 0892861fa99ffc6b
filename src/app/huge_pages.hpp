#pragma once
// Transparent huge pages for the whole process, asked of glibc's malloc at launch.
//
// Why: on this project's 2-core VM a first touch of fresh memory costs about 2.6 s per GB with
// 4 KiB pages (6 s per 4 GiB with huge pages, 10.5 s without), and the 10^6-sphere static bend
// touches some 20 GB; its scattered reads of 6 x 10^6 rows also miss the TLB. With
// GLIBC_TUNABLES=glibc.malloc.hugetlb=1 glibc advises huge pages (madvise(MADV_HUGEPAGE)) for
// what malloc maps, PETSc's matrices and vectors and flexdem's own arrays alike: the bend's
// first fill of its multigrid matrix took 12.9 s instead of 25.6 s, a V-cycle 0.75 s instead
// of 1.0 s (docs/static-solver.md). Memory layout only: the results keep their bits.
//
// glibc reads its tunables once, when the program starts, so the program restarts itself once
// (execv of /proc/self/exe, the same arguments, the same process id) with the tunable added.
// It does not when the kernel's THP mode is not "madvise" ("always" needs no advice, "never"
// takes none), when GLIBC_TUNABLES already names glibc.malloc.hugetlb (the user's choice, or
// the restart done), when FLEXDEM_HUGE_PAGES=0, or under AddressSanitizer (its own allocator).
namespace flexdem::app {

/// Restarts the program as described above, or returns (nothing to do, or execv failed).
/// Call first thing in main, before any thread, MPI or PETSc is started.
void restart_with_huge_pages(char** argv);

/// Whether this process runs with glibc's huge-page advice (GLIBC_TUNABLES names it as 1).
bool huge_pages_advised();

}  // namespace flexdem::app
