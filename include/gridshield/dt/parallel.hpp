// SPDX-License-Identifier: MIT
// dt::ParallelForward: dt::forward on the calling thread plus (optionally) one persistent helper.
//
// Each data-parallel step of the pass (a linear layer's panels, attention heads, LayerNorm
// and GELU rows) is split in two; the helper thread takes the second half. Hand-over is a
// generation counter in an atomic: the helper spins briefly (a decision has ~40 such steps,
// microseconds apart) and then sleeps on std::atomic::wait, so an idle controller does not
// burn a core. No allocation after construction; the thread is started in the constructor.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/forward.hpp"

#if defined(__x86_64__) || defined(_M_X64)
#include <immintrin.h>
#define GRIDSHIELD_DT_PAUSE() _mm_pause()
#else
#define GRIDSHIELD_DT_PAUSE() ((void)0)
#endif

namespace gridshield::dt {

/// @brief Runs dt::forward on 1 or 2 threads (the caller's plus one helper it owns).
/// Results are bit-identical to dt::forward (the split never changes a reduction order).
/// Not copyable or movable; one call at a time.
class ParallelForward {
 public:
  /// @param threads 1 (no helper thread) or 2. @throws ConfigError otherwise.
  explicit ParallelForward(int threads = 1) : threads_(threads) {
    if (threads < 1 || threads > 2)
      throw ConfigError("dt::ParallelForward: threads must be 1 or 2, got " +
                        std::to_string(threads));
    if (threads_ == 2) helper_ = std::thread([this] { helper_loop(); });
  }
  ~ParallelForward() {
    if (helper_.joinable()) {
      stop_.store(true, std::memory_order_relaxed);
      gen_.fetch_add(1, std::memory_order_release);
      gen_.notify_one();
      helper_.join();
    }
  }
  ParallelForward(const ParallelForward&) = delete;
  ParallelForward& operator=(const ParallelForward&) = delete;

  int threads() const noexcept { return threads_; }

  /// Same contract as dt::forward. @note noexcept, allocation-free.
  Eigen::Map<const RowMatrixXf> forward(const Weights& w, Workspace& ws,
                                        const Window& win) noexcept {
    if (threads_ == 1) return dt::forward(w, ws, win);
    Exec ex{this};
    detail::forward_impl<false>(w, ws, win, ex);
    return {ws.actions.data(), win.length, w.config().act_dim};
  }
  /// Same contract as dt::forward_decision. @note noexcept, allocation-free.
  Eigen::Map<const Eigen::VectorXf> forward_decision(const Weights& w, Workspace& ws,
                                                     const Window& win) noexcept {
    if (threads_ == 1) return dt::forward_decision(w, ws, win);
    Exec ex{this};
    detail::forward_impl<true>(w, ws, win, ex);
    return {ws.actions.data() + (win.length - 1) * w.config().act_dim, w.config().act_dim};
  }

 private:
  struct Exec {
    ParallelForward* self;
    template <class F>
    void parallel(F&& f) noexcept {
      using Fn = std::remove_reference_t<F>;
      self->fn_ = [](void* ctx, int part) { (*static_cast<Fn*>(ctx))(part, 2); };
      self->ctx_ = const_cast<void*>(static_cast<const void*>(&f));
      self->done_.store(false, std::memory_order_relaxed);
      // seq_cst on gen_/sleeping_: the store-load pair with the helper's sleep must not reorder.
      self->gen_.fetch_add(1);
      if (self->sleeping_.load()) self->gen_.notify_one();
      f(0, 2);
      // Spin briefly, then yield: on an oversubscribed machine the helper may be descheduled,
      // and a pure spin would burn the time slice it needs.
      for (int spin = 0; !self->done_.load(std::memory_order_acquire); ++spin) {
        if (spin < 4000)
          GRIDSHIELD_DT_PAUSE();
        else
          std::this_thread::yield();
      }
    }
  };

  void helper_loop() noexcept {
    std::uint64_t seen = 0;
    for (;;) {
      std::uint64_t g = gen_.load(std::memory_order_acquire);
      for (int spin = 0; g == seen && spin < 200000; ++spin) {
        GRIDSHIELD_DT_PAUSE();
        g = gen_.load(std::memory_order_acquire);
      }
      if (g == seen) {
        sleeping_.store(true);
        gen_.wait(seen);
        sleeping_.store(false);
        continue;
      }
      seen = g;
      if (stop_.load(std::memory_order_relaxed)) return;
      fn_(ctx_, 1);
      done_.store(true, std::memory_order_release);
    }
  }

  int threads_;
  std::thread helper_;
  alignas(64) std::atomic<std::uint64_t> gen_{0};
  alignas(64) std::atomic<bool> done_{false};
  std::atomic<bool> sleeping_{false};
  std::atomic<bool> stop_{false};
  void (*fn_)(void*, int) = nullptr;
  void* ctx_ = nullptr;
};

}  // namespace gridshield::dt
