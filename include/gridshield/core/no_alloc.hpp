// SPDX-License-Identifier: MIT
// Test support for the no-heap rule: an allocation counter and an RAII guard.
//
// Two mechanisms catch two kinds of allocation:
//  * Eigen's own: with EIGEN_RUNTIME_NO_MALLOC defined before Eigen is included, the guard
//    switches Eigen's allocator off, and any Eigen allocation asserts with a stack to look at.
//  * everything else (std::vector, std::string, std::function...): a test binary expands
//    GRIDSHIELD_DEFINE_COUNTING_NEW once, replacing global operator new/delete with versions
//    that count into alloc_counter(). The guard reads the count at construction, so
//    `guard.count()` is the number of allocations made while it lived. On glibc (and outside
//    sanitizer builds, whose runtimes own malloc) it also replaces malloc/calloc/realloc, so
//    Eigen's aligned allocations, which call malloc directly, are counted too.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#include <Eigen/Core>

namespace gridshield {

/// @brief Global count of operator-new calls; incremented only by GRIDSHIELD_DEFINE_COUNTING_NEW.
inline std::atomic<long long>& alloc_counter() noexcept {
  static std::atomic<long long> counter{0};
  return counter;
}

/// @brief While alive: Eigen may not allocate (where EIGEN_RUNTIME_NO_MALLOC is on), and
/// `count()` reports operator-new calls since construction (where counting new is installed).
class NoAllocGuard {
 public:
  NoAllocGuard() noexcept : start_(alloc_counter().load(std::memory_order_relaxed)) {
#ifdef EIGEN_RUNTIME_NO_MALLOC
    previous_ = Eigen::internal::is_malloc_allowed();
    Eigen::internal::set_is_malloc_allowed(false);
#endif
  }
  ~NoAllocGuard() {
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(previous_);
#endif
  }
  NoAllocGuard(const NoAllocGuard&) = delete;
  NoAllocGuard& operator=(const NoAllocGuard&) = delete;

  /// Allocations through operator new since this guard was made.
  long long count() const noexcept {
    return alloc_counter().load(std::memory_order_relaxed) - start_;
  }

 private:
  long long start_;
#ifdef EIGEN_RUNTIME_NO_MALLOC
  bool previous_ = true;
#endif
};

}  // namespace gridshield

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(GRIDSHIELD_NO_MALLOC_HOOK)
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer) || \
    __has_feature(thread_sanitizer)
#define GRIDSHIELD_NO_MALLOC_HOOK 1
#endif
#endif
#endif
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__) && \
    !defined(GRIDSHIELD_NO_MALLOC_HOOK)
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
#define GRIDSHIELD_DETAIL_MALLOC_HOOK                                      \
  extern "C" void* malloc(std::size_t n) {                                 \
    ::gridshield::alloc_counter().fetch_add(1, std::memory_order_relaxed); \
    return __libc_malloc(n);                                               \
  }                                                                        \
  extern "C" void* calloc(std::size_t n, std::size_t m) {                  \
    ::gridshield::alloc_counter().fetch_add(1, std::memory_order_relaxed); \
    return __libc_calloc(n, m);                                            \
  }                                                                        \
  extern "C" void* realloc(void* p, std::size_t n) {                       \
    ::gridshield::alloc_counter().fetch_add(1, std::memory_order_relaxed); \
    return __libc_realloc(p, n);                                           \
  }
#define GRIDSHIELD_DETAIL_RAW_MALLOC(n) __libc_malloc(n)
#else
#define GRIDSHIELD_DETAIL_MALLOC_HOOK
#define GRIDSHIELD_DETAIL_RAW_MALLOC(n) std::malloc(n)
#endif

/// Expand once, at namespace scope, in a test executable: replaces global operator new/delete
/// with counting versions (malloc-backed, so they add no allocation of their own).
#define GRIDSHIELD_DEFINE_COUNTING_NEW                                                \
  GRIDSHIELD_DETAIL_MALLOC_HOOK                                                       \
  void* operator new(std::size_t n) {                                                 \
    ::gridshield::alloc_counter().fetch_add(1, std::memory_order_relaxed);            \
    if (void* p = GRIDSHIELD_DETAIL_RAW_MALLOC(n ? n : 1)) return p;                  \
    throw std::bad_alloc();                                                           \
  }                                                                                   \
  void* operator new[](std::size_t n) {                                               \
    return ::operator new(n);                                                         \
  }                                                                                   \
  void* operator new(std::size_t n, const std::nothrow_t&) noexcept {                 \
    ::gridshield::alloc_counter().fetch_add(1, std::memory_order_relaxed);            \
    return GRIDSHIELD_DETAIL_RAW_MALLOC(n ? n : 1);                                   \
  }                                                                                   \
  void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept {             \
    return ::operator new(n, t);                                                      \
  }                                                                                   \
  void* operator new(std::size_t n, std::align_val_t a) {                             \
    ::gridshield::alloc_counter().fetch_add(1, std::memory_order_relaxed);            \
    std::size_t al = static_cast<std::size_t>(a);                                     \
    if (void* p = std::aligned_alloc(al, ((n ? n : 1) + al - 1) / al * al)) return p; \
    throw std::bad_alloc();                                                           \
  }                                                                                   \
  void* operator new[](std::size_t n, std::align_val_t a) {                           \
    return ::operator new(n, a);                                                      \
  }                                                                                   \
  void operator delete(void* p) noexcept {                                            \
    std::free(p);                                                                     \
  }                                                                                   \
  void operator delete[](void* p) noexcept {                                          \
    std::free(p);                                                                     \
  }                                                                                   \
  void operator delete(void* p, std::size_t) noexcept {                               \
    std::free(p);                                                                     \
  }                                                                                   \
  void operator delete[](void* p, std::size_t) noexcept {                             \
    std::free(p);                                                                     \
  }                                                                                   \
  void operator delete(void* p, std::align_val_t) noexcept {                          \
    std::free(p);                                                                     \
  }                                                                                   \
  void operator delete[](void* p, std::align_val_t) noexcept {                        \
    std::free(p);                                                                     \
  }                                                                                   \
  void operator delete(void* p, std::size_t, std::align_val_t) noexcept {             \
    std::free(p);                                                                     \
  }                                                                                   \
  void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {           \
    std::free(p);                                                                     \
  }
