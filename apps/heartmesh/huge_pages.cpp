// Large allocations asked to be backed by transparent huge pages (madvise; Linux's default
// "madvise" mode otherwise gives 4 KB pages). First touch of a 257^3 grid, a CT volume or a
// Delaunay triangulation's cells is dominated by page faults on virtual machines: with 2 MB
// pages the seed-sized run spends far less time in the kernel (docs/DESIGN.md, "Measured
// pipeline"). Only the executables (CLI and benchmarks) replace operator new; the library does
// not. Allocation never changes results.
#include <malloc.h>
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <new>

namespace {
constexpr std::size_t kHuge = std::size_t(2) << 20;

void* allocate(std::size_t n) {
  void* p = std::malloc(n == 0 ? 1 : n);
  if (!p) throw std::bad_alloc();
  if (n >= 2 * kHuge) {  // advise before anything touches it (memory reused from the heap is already backed)
    const auto a = (reinterpret_cast<std::uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
    const auto e = (reinterpret_cast<std::uintptr_t>(p) + n) & ~(kHuge - 1);
    // NOLINTNEXTLINE(performance-no-int-to-ptr): a page-aligned address inside the allocation
    if (e > a) madvise(reinterpret_cast<void*>(a), e - a, MADV_HUGEPAGE);
  }
  return p;
}
}  // namespace

void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace {
// The stages allocate and free arrays of hundreds of MB one after another. glibc serves those
// with mmap and unmaps them on free, so every new array is faulted in page by page again
// (seed-sized phantom, surface to curation: 1.49 M page faults, 35.6 s; with freed memory kept
// for reuse: 0.73 M, 29.0 s; peak memory 2.35 -> 2.56 GB for the whole run). Set before main,
// for the CLI and the benchmarks alike, so the benchmarks measure what the CLI does.
const bool kFreedMemoryKept = [] {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  return true;
}();
}  // namespace
