#include "heartmesh/parallel.h"

#include <sys/resource.h>

#include <memory>

#ifdef HEARTMESH_TSAN
// ThreadSanitizer builds (scripts/sanitize.sh thread): Debian's TBB is not instrumented, so
// ThreadSanitizer cannot see the ordering its scheduler gives (a task's writes before its join)
// and would report every parallel loop. These builds run the same loops, chunk for chunk, on
// std::thread, whose start and join it does see; what is checked is our loops' bodies.
#include <algorithm>
#include <atomic>
#include <thread>
#else
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_sort.h>
#endif

namespace heartmesh {
double peak_memory_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

#ifdef HEARTMESH_TSAN
namespace {
int& limit() {
  static int n = 0;
  return n;
}
}  // namespace

void set_thread_count(int n) { limit() = n > 0 ? n : 0; }

// At least 4 threads unless limited, whatever the cores: more interleavings to check.
int thread_count() {
  return limit() > 0 ? limit() : std::max(4, static_cast<int>(std::thread::hardware_concurrency()));
}

void parallel_for(long n, long grain, const std::function<void(long, long)>& body) {
  if (n <= 0) return;
  const long g = grain > 0 ? grain : 1;
  const long chunks = (n + g - 1) / g;
  std::atomic<long> next{0};
  auto work = [&] {
    for (long c = next++; c < chunks; c = next++) body(c * g, std::min(n, (c + 1) * g));
  };
  std::vector<std::thread> threads;
  for (long t = 1; t < std::min<long>(thread_count(), chunks); ++t) threads.emplace_back(work);
  work();
  for (std::thread& t : threads) t.join();
}

void parallel_invoke(const std::function<void()>& a, const std::function<void()>& b) {
  std::thread t(a);
  b();
  t.join();
}

void parallel_sort(std::vector<uint64_t>& v) { std::sort(v.begin(), v.end()); }
void parallel_sort(std::vector<std::array<int32_t, 4>>& v) { std::sort(v.begin(), v.end()); }
#else
namespace {
std::unique_ptr<tbb::global_control>& control() {
  static std::unique_ptr<tbb::global_control> c;
  return c;
}
}  // namespace

void set_thread_count(int n) {
  control().reset();
  if (n > 0) control() = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, n);
}

int thread_count() {
  return static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

void parallel_for(long n, long grain, const std::function<void(long, long)>& body) {
  if (n <= 0) return;
  tbb::parallel_for(tbb::blocked_range<long>(0, n, grain > 0 ? grain : 1),
                    [&](const tbb::blocked_range<long>& r) { body(r.begin(), r.end()); });
}

void parallel_invoke(const std::function<void()>& a, const std::function<void()>& b) { tbb::parallel_invoke(a, b); }

void parallel_sort(std::vector<uint64_t>& v) { tbb::parallel_sort(v.begin(), v.end()); }
void parallel_sort(std::vector<std::array<int32_t, 4>>& v) { tbb::parallel_sort(v.begin(), v.end()); }

#endif

}  // namespace heartmesh
