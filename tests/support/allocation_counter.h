// Counts the C++ heap allocations (operator new, every form) a thread makes inside a window:
//   onav::testing::AllocationWindow window;   // counting starts, on this thread only
//   ... the loop under test ...
//   EXPECT_EQ(window.allocations(), 0);
// Replaces the global operator new / delete, so include it in exactly one source file of a
// test binary. C code (Mesa, Cyclone, ODE) allocates with malloc and is not counted.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>

namespace onav::testing {

inline thread_local bool t_counting = false;
inline thread_local long t_allocations = 0;

class AllocationWindow {
 public:
  AllocationWindow() {
    t_allocations = 0;
    t_counting = true;
  }
  ~AllocationWindow() { t_counting = false; }
  AllocationWindow(const AllocationWindow&) = delete;
  AllocationWindow& operator=(const AllocationWindow&) = delete;
  long allocations() const { return t_allocations; }
};

inline void* counted_allocation(std::size_t n, std::size_t alignment = 0) {
  if (t_counting) ++t_allocations;
  if (n == 0) n = 1;
  void* p = alignment > alignof(std::max_align_t) ? std::aligned_alloc(alignment, (n + alignment - 1) / alignment * alignment)
                                                   : std::malloc(n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

}  // namespace onav::testing

void* operator new(std::size_t n) { return onav::testing::counted_allocation(n); }
void* operator new[](std::size_t n) { return onav::testing::counted_allocation(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  return onav::testing::counted_allocation(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return onav::testing::counted_allocation(n, static_cast<std::size_t>(a));
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return onav::testing::counted_allocation(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return onav::testing::counted_allocation(n);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
