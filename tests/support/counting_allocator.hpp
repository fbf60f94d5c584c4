#pragma once
// The allocation tests' counters, shared by every file of their one binary (the `allocation`
// group in tests/CMakeLists.txt): the global operator new, all its forms, is replaced by a
// counting one (counting_allocator.cpp: std:: containers, anything C++), and Eigen, which
// allocates its dynamic storage with std::malloc directly, runs with EIGEN_RUNTIME_NO_MALLOC:
// while allocation is forbidden every Eigen allocation fails an eigen_assert, routed here to a
// counter in every build type (also under NDEBUG). Include it before anything else: every file
// of the binary must see Eigen configured alike (one definition of each Eigen function).
#include <atomic>

namespace uavkf::test {
extern std::atomic<long> g_allocations;        ///< calls of any operator new
extern std::atomic<long> g_eigen_allocations;  ///< Eigen allocations while forbidden
}  // namespace uavkf::test

#define EIGEN_RUNTIME_NO_MALLOC
#define eigen_assert(x)                             \
  do {                                              \
    if (!(x)) ++::uavkf::test::g_eigen_allocations; \
  } while (false)

#include <Eigen/Core>

namespace uavkf::test {

/// Heap allocations so far, by operator new or by Eigen.
inline long allocations() { return g_allocations.load() + g_eigen_allocations.load(); }

/// The allocations `step(k)` makes over k = 0..times−1 with Eigen's malloc forbidden.
/// (Any other failed Eigen assertion counts too: also a defect.)
template <class Step>
long allocations_during(Step&& step, int times = 100) {
  const long before = allocations();
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < times; ++k) step(k);
  Eigen::internal::set_is_malloc_allowed(true);
  return allocations() - before;
}

}  // namespace uavkf::test
