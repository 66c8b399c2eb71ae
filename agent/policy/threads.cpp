#include "agent/policy/threads.h"

#include <c10/core/Allocator.h>
#include <c10/core/CPUAllocator.h>
#include <malloc.h>
#include <strings.h>
#include <torch/torch.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <new>

#include "common/check.h"

namespace onav::policy {

namespace {

// libtorch's CPU allocator with a cache: blocks of kMinCached bytes and more go, when a tensor
// frees them, to a free list by exact size (up to kMaxCached bytes in all), and the next
// request of that size takes one back, so a network that runs the same shapes every step
// touches no fresh page after its first step. Smaller blocks are plain posix_memalign / free.
class CachingCpuAllocator final : public c10::Allocator {
 public:
  static constexpr size_t kMinCached = size_t{1} << 20;
  static constexpr size_t kMaxCached = size_t{1} << 30;
  static constexpr size_t kAlignment = 64;  // libtorch's own (c10::gAlignment)

  static CachingCpuAllocator& instance() {
    // never destroyed: tensors may outlive every static
    static auto* allocator = new CachingCpuAllocator;
    return *allocator;
  }

  c10::DataPtr allocate(size_t n) const override {
    void* p = const_cast<CachingCpuAllocator*>(this)->take(n);
    return {p, p, &release, c10::Device(c10::DeviceType::CPU)};
  }
  c10::DeleterFnPtr raw_deleter() const override { return &release; }

 private:
  void* take(size_t n) {
    if (n >= kMinCached) {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (auto it = free_.find(n); it != free_.end()) {
        void* p = it->second;
        free_.erase(it);
        cached_ -= n;
        return p;
      }
    }
    void* p = nullptr;
    if (posix_memalign(&p, kAlignment, n > 0 ? n : kAlignment) != 0) throw std::bad_alloc();
    if (n >= kMinCached) {
      const std::lock_guard<std::mutex> lock(mutex_);
      sizes_[p] = n;
    }
    return p;
  }

  static void release(void* p) {
    if (p == nullptr) return;
    CachingCpuAllocator& a = instance();
    {
      const std::lock_guard<std::mutex> lock(a.mutex_);
      auto it = a.sizes_.find(p);
      if (it != a.sizes_.end()) {
        if (a.cached_ + it->second <= kMaxCached) {
          a.free_.emplace(it->second, p);
          a.cached_ += it->second;
          return;
        }
        a.sizes_.erase(it);
      }
    }
    std::free(p);
  }

  std::mutex mutex_;
  std::map<void*, size_t> sizes_;         // every large block handed out and not freed, by address
  std::multimap<size_t, void*> free_;     // large blocks ready for reuse, by size
  size_t cached_ = 0;                     // bytes in free_
};

}  // namespace

bool openmp_waits_passively() {
  const char* value = std::getenv(kOmpWaitPolicyVariable);
  return value != nullptr && strcasecmp(value, kOmpWaitPolicyValue) == 0;
}

void configure_cpu_threads(int threads) {
  ONAV_CHECK(threads >= 1);
  // once per process: the allocators, and inter-op threads (settable only before any
  // inter-op work)
  static const bool once = [] {
    // 32 MiB is the largest threshold glibc accepts; setting these turns its dynamic
    // threshold off
    ONAV_CHECK(mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1);
    ONAV_CHECK(mallopt(M_TRIM_THRESHOLD, 256 << 20) == 1);
    c10::SetCPUAllocator(&CachingCpuAllocator::instance(), /*priority=*/1);
    torch::set_num_interop_threads(1);
    return true;
  }();
  (void)once;
  torch::set_num_threads(threads);
}

}  // namespace onav::policy
