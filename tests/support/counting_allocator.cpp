// The replaced global allocation functions of the allocation tests (counting_allocator.hpp):
// every form of operator new counts, and pairs with std::free.
#include "counting_allocator.hpp"

#include <algorithm>
#include <cstdlib>
#include <new>

namespace uavkf::test {
std::atomic<long> g_allocations{0};
std::atomic<long> g_eigen_allocations{0};
}  // namespace uavkf::test

// These replacements pair malloc/aligned_alloc with free by design; GCC cannot see that the
// operator new it pairs them with is this file's own.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
void* counted(std::size_t size) noexcept {
  ++uavkf::test::g_allocations;
  return std::malloc(size == 0 ? 1 : size);
}
void* counted(std::size_t size, std::align_val_t align) noexcept {
  ++uavkf::test::g_allocations;
  const auto a = static_cast<std::size_t>(align);
  return std::aligned_alloc(a, (std::max<std::size_t>(size, 1) + a - 1) / a * a);
}
template <class... A>
void* or_throw(A... a) {
  if (void* p = counted(a...)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t size) { return or_throw(size); }
void* operator new[](std::size_t size) { return or_throw(size); }
void* operator new(std::size_t size, std::align_val_t align) { return or_throw(size, align); }
void* operator new[](std::size_t size, std::align_val_t align) { return or_throw(size, align); }
// The nothrow forms too (std::stable_sort's temporary buffer uses them).
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return counted(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return counted(size); }
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return counted(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return counted(size, align);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
