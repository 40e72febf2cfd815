// SPDX-License-Identifier: MIT
// The training ops' three matrix products, y = x·Wᵀ + b, dx += dy·W and dW += dyᵀ·x, in an
// AVX-512 register-tile kernel (docs/dt.md#training-kernels).
//
// Why not Eigen's GEMM for these: the training shapes are tall and thin (B·T = 1,536-3,072 rows
// by 128-1,024 columns per thread) and Eigen packs both operands on every call, which `perf`
// of bench_train showed at ~10 % of a step beside its kernel's 60 %. This kernel reads the
// activations and gradients where they lie: a 12-row × 32-column tile of the result stays in 24
// zmm registers for the whole reduction, each step broadcasting 12 values of the left operand
// and loading 32 of the right one, as the inference kernel (dt/detail/gemm.hpp) does with
// pre-packed weights. Only the forward product packs (Wᵀ, once per call: O(in·out) against the
// product's O(rows·in·out)). Sums run in a different order than Eigen's, so the two kernels agree
// to rounding, not bit for bit; `Gemm::eigen` keeps Eigen's (the shipped checkpoints were
// trained with it).
#pragma once

#include <algorithm>
#include <type_traits>

#include <Eigen/Core>

#include "gridshield/core/types.hpp"

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace gridshield::dt::train {

/// Which kernel the training ops' matrix products use.
enum class Gemm {
  eigen,   ///< Eigen's GEMM (any scalar, any ISA)
  avx512,  ///< the register-tile kernel below for float where AVX-512F is compiled in; else Eigen
};

/// The kernel choice and the forward product's packing buffer (at least in·out floats), owned by
/// the caller's activations (model.hpp).
template <class S>
struct GemmCtx {
  Gemm kind = Gemm::eigen;
  S* pack = nullptr;
};

/// True when `g` runs the register-tile kernel for scalar S in this build.
template <class S>
constexpr bool uses_tile_kernel(const GemmCtx<S>& g) noexcept {
#if defined(__AVX512F__)
  if constexpr (std::is_same_v<S, float>) return g.kind == Gemm::avx512 && g.pack != nullptr;
#endif
  (void)g;
  return false;
}

namespace detail {

#if defined(__AVX512F__)
inline constexpr int kGemmCols = 32;  ///< columns per tile: two zmm registers
inline constexpr int kGemmRows = 12;  ///< rows per tile: 24 accumulators of the 32 registers

/// Lanes [0, n) of a 16-lane mask (n clamped to 0-16).
inline __mmask16 lanes(Index n) noexcept {
  return n >= 16 ? __mmask16(0xFFFF) : n <= 0 ? __mmask16(0) : __mmask16((1u << n) - 1u);
}

/// One R × 32 tile: c[i, j] (=|+=) Σ_p A(i, p)·b[p·ldb + j] (+ bias[j]), j < ncols, where
/// A(i, p) = a[i·lda + p] (row-major) or, ATrans, a[p·lda + i] (A is the transpose of a
/// row-major matrix).
template <int R, bool ATrans, bool Accumulate, bool Bias>
inline void gemm_tile(const float* __restrict a, Index lda, const float* __restrict b, Index ldb,
                      Index kd, const float* __restrict bias, float* __restrict c, Index ldc,
                      int ncols) noexcept {
  const __mmask16 m0 = lanes(ncols), m1 = lanes(ncols - 16);
  __m512 acc0[R], acc1[R];
  const __m512 b0 = Bias ? _mm512_maskz_loadu_ps(m0, bias) : _mm512_setzero_ps();
  const __m512 b1 = Bias ? _mm512_maskz_loadu_ps(m1, bias + 16) : _mm512_setzero_ps();
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) {
    acc0[r] = b0;
    acc1[r] = b1;
  }
  for (Index p = 0; p < kd; ++p) {
    const float* bp = b + p * ldb;
    const __m512 w0 = _mm512_maskz_loadu_ps(m0, bp);
    const __m512 w1 = _mm512_maskz_loadu_ps(m1, bp + 16);
    const float* ap = ATrans ? a + p * lda : a + p;
#pragma GCC unroll 12
    for (int r = 0; r < R; ++r) {
      const __m512 x = _mm512_set1_ps(ATrans ? ap[r] : ap[r * lda]);
      acc0[r] = _mm512_fmadd_ps(x, w0, acc0[r]);
      acc1[r] = _mm512_fmadd_ps(x, w1, acc1[r]);
    }
  }
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) {
    float* cr = c + r * ldc;
    if constexpr (Accumulate) {
      acc0[r] = _mm512_add_ps(acc0[r], _mm512_maskz_loadu_ps(m0, cr));
      acc1[r] = _mm512_add_ps(acc1[r], _mm512_maskz_loadu_ps(m1, cr + 16));
    }
    _mm512_mask_storeu_ps(cr, m0, acc0[r]);
    _mm512_mask_storeu_ps(cr + 16, m1, acc1[r]);
  }
}

/// gemm_tile for r ≤ 12 rows, the row count chosen at run time.
template <bool ATrans, bool Accumulate, bool Bias, int R = kGemmRows>
inline void gemm_tile_rows(int r, const float* a, Index lda, const float* b, Index ldb, Index kd,
                           const float* bias, float* c, Index ldc, int ncols) noexcept {
  if constexpr (R > 1) {
    if (r < R) {
      gemm_tile_rows<ATrans, Accumulate, Bias, R - 1>(r, a, lda, b, ldb, kd, bias, c, ldc, ncols);
      return;
    }
  }
  gemm_tile<R, ATrans, Accumulate, Bias>(a, lda, b, ldb, kd, bias, c, ldc, ncols);
}

/// Rows of the forward and input-gradient results per block: the block's rows of the left
/// operand (240 × the reduction's length, ≤ 1 MB) stay in L2 while every 32-column panel passes
/// over them. Without the blocks each panel streamed the whole left operand, which for the paper
/// size on one thread (6,144 rows × 256-1,024) comes from L3 or memory: that step was slower than
/// Eigen's. The weight gradient (at most 1,024 rows, its reduction in chunks) is not blocked: there
/// the blocks cost a fifth of its speed.
inline constexpr Index kGemmBlockRows = 240;

/// c[m × n] (=|+=) A·b (+ bias) over kd, A as in gemm_tile, b row-major (kd × n, stride ldb), in
/// blocks of `block_rows` rows.
template <bool ATrans, bool Accumulate, bool Bias>
inline void gemm(const float* a, Index lda, const float* b, Index ldb, Index m, Index n, Index kd,
                 const float* bias, float* c, Index ldc, Index block_rows) noexcept {
  for (Index ib = 0; ib < m; ib += block_rows) {
    const Index ie = std::min(m, ib + block_rows);
    for (Index j0 = 0; j0 < n; j0 += kGemmCols) {
      const int ncols = static_cast<int>(std::min<Index>(kGemmCols, n - j0));
      for (Index i0 = ib; i0 < ie; i0 += kGemmRows) {
        const int r = static_cast<int>(std::min<Index>(kGemmRows, ie - i0));
        const float* ai = ATrans ? a + i0 : a + i0 * lda;
        gemm_tile_rows<ATrans, Accumulate, Bias>(
            r, ai, lda, b + j0, ldb, kd, Bias ? bias + j0 : nullptr, c + i0 * ldc + j0, ldc, ncols);
      }
    }
  }
}

/// Reduction chunks. The weight gradient's reduction runs over the batch's 1,536-3,072 rows: in
/// chunks of 128 a 32-column panel of its right operand (16 KB) stays in L1 for every 12-row tile
/// of the small result, ~210 GFLOP/s against ~130-165 over the whole reduction at once (the bench
/// of the three products on the development machine). The forward and input-gradient results are
/// large (rows × out), so each extra chunk costs a pass over them in memory: only reductions past
/// 512 (the 1,024 inputs of the paper size's MLP projection) are split.
inline constexpr Index kChunkWeightGrad = 128, kChunkRows = 512;

/// gemm over the reduction in chunks of kc; the first chunk applies the epilogue and the bias,
/// the others add to c.
template <bool ATrans, bool Accumulate, bool Bias>
inline void gemm_chunked(Index kc, Index block_rows, const float* a, Index lda, const float* b,
                         Index ldb, Index m, Index n, Index kd, const float* bias, float* c,
                         Index ldc) noexcept {
  for (Index p0 = 0; p0 < kd; p0 += kc) {
    const Index kk = std::min(kc, kd - p0);
    const float* ap = ATrans ? a + p0 * lda : a + p0;
    if (p0 == 0)
      gemm<ATrans, Accumulate, Bias>(ap, lda, b, ldb, m, n, kk, bias, c, ldc, block_rows);
    else
      gemm<ATrans, true, false>(ap, lda, b + p0 * ldb, ldb, m, n, kk, nullptr, c, ldc, block_rows);
  }
}
#endif

}  // namespace detail

/// @brief out (n × oc) = in (n × ic) · wᵀ + b, w (oc × ic) row-major; g.pack holds ≥ ic·oc floats.
inline void gemm_linear_forward(float* out, const float* in, const float* w, const float* b,
                                Index n, Index ic, Index oc, float* pack) noexcept {
#if defined(__AVX512F__)
  // pack = wᵀ (ic × oc, row-major): its rows are the right operand's rows. In 16 × 16 blocks
  // (plain loops: Eigen's vectorised transpose draws GCC 12 -Wuninitialized from its intrinsics)
  for (Index o0 = 0; o0 < oc; o0 += 16)
    for (Index k0 = 0; k0 < ic; k0 += 16) {
      const Index o1 = std::min<Index>(oc, o0 + 16), k1 = std::min<Index>(ic, k0 + 16);
      for (Index o = o0; o < o1; ++o)
        for (Index k = k0; k < k1; ++k) pack[k * oc + o] = w[o * ic + k];
    }
  if (b != nullptr)
    detail::gemm_chunked<false, false, true>(detail::kChunkRows, detail::kGemmBlockRows, in, ic,
                                             pack, oc, n, oc, ic, b, out, oc);
  else
    detail::gemm_chunked<false, false, false>(detail::kChunkRows, detail::kGemmBlockRows, in, ic,
                                              pack, oc, n, oc, ic, nullptr, out, oc);
#else
  (void)out, (void)in, (void)w, (void)b, (void)n, (void)ic, (void)oc, (void)pack;
#endif
}

/// @brief din (n × ic) (+)= dout (n × oc) · w (oc × ic): added to din if `accumulate`, else
///        written.
inline void gemm_linear_backward_input(float* din, const float* dout, const float* w, Index n,
                                       Index ic, Index oc, bool accumulate = true) noexcept {
#if defined(__AVX512F__)
  if (accumulate)
    detail::gemm_chunked<false, true, false>(detail::kChunkRows, detail::kGemmBlockRows, dout, oc,
                                             w, ic, n, ic, oc, nullptr, din, ic);
  else
    detail::gemm_chunked<false, false, false>(detail::kChunkRows, detail::kGemmBlockRows, dout, oc,
                                              w, ic, n, ic, oc, nullptr, din, ic);
#else
  (void)din, (void)dout, (void)w, (void)n, (void)ic, (void)oc, (void)accumulate;
#endif
}

/// @brief dw (oc × ic) += dout (n × oc)ᵀ · in (n × ic).
inline void gemm_linear_backward_weight(float* dw, const float* dout, const float* in, Index n,
                                        Index ic, Index oc) noexcept {
#if defined(__AVX512F__)
  detail::gemm_chunked<true, true, false>(detail::kChunkWeightGrad, oc, dout, oc, in, ic, oc, ic, n,
                                          nullptr, dw, ic);
#else
  (void)dw, (void)dout, (void)in, (void)n, (void)ic, (void)oc;
#endif
}

}  // namespace gridshield::dt::train
