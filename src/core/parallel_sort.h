// A parallel sort for any element type with operator< (TBB's), private to the library. In
// ThreadSanitizer builds (HEARTMESH_TSAN, src/core/parallel.cpp) it is std::sort: TBB's own
// scheduling is invisible to ThreadSanitizer, and a sort has no body of ours to check.
#pragma once

#ifdef HEARTMESH_TSAN
#include <algorithm>
#else
#include <tbb/parallel_sort.h>
#endif

namespace heartmesh {

/// Sorts [begin, end) by operator<; callers give a total order, so the result does not depend on
/// the threads.
template <class It>
void sort_in_parallel(It begin, It end) {
#ifdef HEARTMESH_TSAN
  std::sort(begin, end);
#else
  tbb::parallel_sort(begin, end);
#endif
}

}  // namespace heartmesh
