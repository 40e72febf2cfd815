// SPDX-License-Identifier: MIT
// Allocation-free fp32 kernel for y = x·Wᵀ + b with W pre-packed into 32-column panels.
//
// Why not Eigen's GEMM: for the DT's products (96 × 256 × 1024 and the like) Eigen packs both
// operands on every call and, above EIGEN_STACK_ALLOCATION_LIMIT, allocates its packing
// buffers on the heap. The weights never change between decisions, so they are packed once
// at load time (PackedLinear) and the kernel streams activations straight from the
// row-major activation buffer: no packing of either operand in the hot path, no allocation.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <vector>

#include <Eigen/Core>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace gridshield::dt::detail {

/// Columns per packed panel (two 16-float AVX-512 registers).
inline constexpr int kPanel = 32;
/// Rows per micro-tile: 12 rows × 2 registers = 24 accumulators of the 32 zmm registers.
inline constexpr int kTileRows = 12;

/// @brief A Linear layer's weight [out, in] (PyTorch layout) re-laid as ceil(out/32) panels of
/// [in, 32] (zero padded), plus its bias; built at load time, read-only afterwards.
struct PackedLinear {
  Eigen::Index out = 0, in = 0;
  std::size_t offset = 0;  ///< first float of panel 0 in the owner's packed buffer
  std::size_t bias = 0;    ///< first float of the bias in the owner's packed buffer (padded)
  Eigen::Index panels() const noexcept { return (out + kPanel - 1) / kPanel; }
  std::size_t floats() const noexcept {
    return static_cast<std::size_t>(panels()) * static_cast<std::size_t>(in) * kPanel;
  }
};

/// Writes the packed panels of row-major w [out, in] into dst (size p.floats()) and the padded
/// bias into bdst (size panels()*32).
inline void pack_linear(const PackedLinear& p, const float* w, const float* b, float* dst,
                        float* bdst) noexcept {
  const Eigen::Index np = p.panels();
  for (Eigen::Index pi = 0; pi < np; ++pi) {
    float* panel = dst + static_cast<std::size_t>(pi) * p.in * kPanel;
    for (Eigen::Index k = 0; k < p.in; ++k)
      for (int j = 0; j < kPanel; ++j) {
        const Eigen::Index n = pi * kPanel + j;
        panel[k * kPanel + j] = n < p.out ? w[n * p.in + k] : 0.0f;
      }
  }
  for (Eigen::Index n = 0; n < np * kPanel; ++n) bdst[n] = n < p.out ? b[n] : 0.0f;
}

/// How the kernel combines its result with the destination.
enum class Epilogue { store, accumulate };

#if defined(__AVX512F__)
// One micro-tile: R rows of x (stride lda) times one packed panel [kd, 32] -> R×32 block of
// y (stride ldc), `ncols` of the 32 columns valid (masked store for the last panel).
template <int R, Epilogue E>
inline void tile_avx512(const float* __restrict x, Eigen::Index lda, const float* __restrict panel,
                        Eigen::Index kd, const float* __restrict bias, float* __restrict y,
                        Eigen::Index ldc, int ncols) noexcept {
  __m512 acc0[R], acc1[R];
  const __m512 b0 = _mm512_loadu_ps(bias), b1 = _mm512_loadu_ps(bias + 16);
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) {
    acc0[r] = b0;
    acc1[r] = b1;
  }
  const float* xr[R];
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) xr[r] = x + r * lda;
  for (Eigen::Index k = 0; k < kd; ++k) {
    const __m512 w0 = _mm512_load_ps(panel + k * kPanel);
    const __m512 w1 = _mm512_load_ps(panel + k * kPanel + 16);
#pragma GCC unroll 12
    for (int r = 0; r < R; ++r) {
      const __m512 a = _mm512_set1_ps(xr[r][k]);
      acc0[r] = _mm512_fmadd_ps(a, w0, acc0[r]);
      acc1[r] = _mm512_fmadd_ps(a, w1, acc1[r]);
    }
  }
  const __mmask16 m0 = ncols >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << ncols) - 1u);
  const __mmask16 m1 = ncols >= 32   ? __mmask16(0xFFFF)
                       : ncols <= 16 ? __mmask16(0)
                                     : __mmask16((1u << (ncols - 16)) - 1u);
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) {
    float* yr = y + r * ldc;
    if constexpr (E == Epilogue::accumulate) {
      acc0[r] = _mm512_add_ps(acc0[r], _mm512_maskz_loadu_ps(m0, yr));
      acc1[r] = _mm512_add_ps(acc1[r], _mm512_maskz_loadu_ps(m1, yr + 16));
    }
    _mm512_mask_storeu_ps(yr, m0, acc0[r]);
    _mm512_mask_storeu_ps(yr + 16, m1, acc1[r]);
  }
}
#endif

// Portable micro-tile (any ISA): the same loop nest, left to the auto-vectoriser.
template <int R, Epilogue E>
inline void tile_generic(const float* __restrict x, Eigen::Index lda, const float* __restrict panel,
                         Eigen::Index kd, const float* __restrict bias, float* __restrict y,
                         Eigen::Index ldc, int ncols) noexcept {
  alignas(64) float acc[R][kPanel];
  for (int r = 0; r < R; ++r)
    for (int j = 0; j < kPanel; ++j) acc[r][j] = bias[j];
  for (Eigen::Index k = 0; k < kd; ++k) {
    const float* w = panel + k * kPanel;
    for (int r = 0; r < R; ++r) {
      const float a = x[r * lda + k];
      for (int j = 0; j < kPanel; ++j) acc[r][j] += a * w[j];
    }
  }
  for (int r = 0; r < R; ++r)
    for (int j = 0; j < ncols; ++j) {
      if constexpr (E == Epilogue::accumulate)
        y[r * ldc + j] += acc[r][j];
      else
        y[r * ldc + j] = acc[r][j];
    }
}

template <int R, Epilogue E>
inline void tile(const float* x, Eigen::Index lda, const float* panel, Eigen::Index kd,
                 const float* bias, float* y, Eigen::Index ldc, int ncols) noexcept {
#if defined(__AVX512F__)
  tile_avx512<R, E>(x, lda, panel, kd, bias, y, ldc, ncols);
#else
  tile_generic<R, E>(x, lda, panel, kd, bias, y, ldc, ncols);
#endif
}

template <Epilogue E>
inline void tile_rows(int r, const float* x, Eigen::Index lda, const float* panel, Eigen::Index kd,
                      const float* bias, float* y, Eigen::Index ldc, int ncols) noexcept {
  switch (r) {
    case 1:
      tile<1, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 2:
      tile<2, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 3:
      tile<3, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 4:
      tile<4, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 5:
      tile<5, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 6:
      tile<6, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 7:
      tile<7, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 8:
      tile<8, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 9:
      tile<9, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 10:
      tile<10, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    case 11:
      tile<11, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
    default:
      tile<12, E>(x, lda, panel, kd, bias, y, ldc, ncols);
      break;
  }
}

/// @brief y[m, :out] (=|+=) x[m, :in] · Wᵀ + b for m rows, over panels [p_begin, p_end).
/// @param x   row-major activations, row stride lda (floats)
/// @param y   row-major output, row stride ldc (floats)
/// @note noexcept, allocation-free. Panel ranges let two threads split one product.
template <Epilogue E>
inline void linear_panels(const PackedLinear& p, const float* packed, Eigen::Index m,
                          const float* x, Eigen::Index lda, float* y, Eigen::Index ldc,
                          Eigen::Index p_begin, Eigen::Index p_end) noexcept {
  for (Eigen::Index pi = p_begin; pi < p_end; ++pi) {
    const float* panel = packed + p.offset + static_cast<std::size_t>(pi) * p.in * kPanel;
    const float* bias = packed + p.bias + pi * kPanel;
    const int ncols = static_cast<int>(std::min<Eigen::Index>(kPanel, p.out - pi * kPanel));
    for (Eigen::Index r0 = 0; r0 < m; r0 += kTileRows) {
      const int r = static_cast<int>(std::min<Eigen::Index>(kTileRows, m - r0));
      tile_rows<E>(r, x + r0 * lda, lda, panel, p.in, bias, y + r0 * ldc + pi * kPanel, ldc, ncols);
    }
  }
}

}  // namespace gridshield::dt::detail
