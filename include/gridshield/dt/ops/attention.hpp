// SPDX-License-Identifier: MIT
// Causal multi-head self-attention forward on a stacked q|k|v buffer (GPT-2 layout).
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Core>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace gridshield::dt::ops {

/// Row stride of the transposed-key scratch for T tokens (a multiple of 64 floats: the score
/// loop reads whole 16-key chunks, up to four at once, past T).
constexpr Eigen::Index attention_kt_stride(Eigen::Index T) noexcept {
  return (T + 63) / 64 * 64;
}

#if defined(__AVX512F__)
namespace detail {
/// dst[i·ldd + c] = src[c·lds + i] for a 16 × 16 block, by shuffles in registers (the gathers
/// this replaced took about a tenth of the attention's time, docs/dt.md#memory-and-speed).
inline void transpose16(const float* __restrict src, Eigen::Index lds, float* __restrict dst,
                        Eigen::Index ldd) noexcept {
  // the full-mask forms: GCC 12 warns that the unmasked ones read an undefined register
  constexpr __mmask16 all = 0xFFFF;
  __m512 r[16], t[16];
  for (int i = 0; i < 16; ++i) r[i] = _mm512_loadu_ps(src + i * lds);
  for (int i = 0; i < 16; i += 2) {  // pairs of rows interleaved by 32 bits
    t[i] = _mm512_mask_unpacklo_ps(r[i], all, r[i], r[i + 1]);
    t[i + 1] = _mm512_mask_unpackhi_ps(r[i], all, r[i], r[i + 1]);
  }
  for (int i = 0; i < 16; i += 4) {  // by 64 bits
    r[i] = _mm512_mask_shuffle_ps(t[i], all, t[i], t[i + 2], 0x44);
    r[i + 1] = _mm512_mask_shuffle_ps(t[i], all, t[i], t[i + 2], 0xEE);
    r[i + 2] = _mm512_mask_shuffle_ps(t[i + 1], all, t[i + 1], t[i + 3], 0x44);
    r[i + 3] = _mm512_mask_shuffle_ps(t[i + 1], all, t[i + 1], t[i + 3], 0xEE);
  }
  for (int i = 0; i < 16; i += 8)  // 128-bit lanes, twice
    for (int c = 0; c < 4; ++c) {
      t[i + c] = _mm512_mask_shuffle_f32x4(r[i + c], all, r[i + c], r[i + c + 4], 0x88);
      t[i + c + 4] = _mm512_mask_shuffle_f32x4(r[i + c], all, r[i + c], r[i + c + 4], 0xDD);
    }
  for (int c = 0; c < 8; ++c) {
    r[c] = _mm512_mask_shuffle_f32x4(t[c], all, t[c], t[c + 8], 0x88);
    r[c + 8] = _mm512_mask_shuffle_f32x4(t[c], all, t[c], t[c + 8], 0xDD);
  }
  for (int i = 0; i < 16; ++i) _mm512_storeu_ps(dst + i * ldd, r[i]);
}

/// p[0..16·NC) = scale · Σ_d q[d]·kt[d][0..16·NC): NC 16-key chunks of one query's scores. With
/// fewer than four chunks the d loop is split by parity, so there are still at least four
/// independent FMA chains (the loop is not bound by the FMA latency).
template <int NC>
inline void score_chunks(float* __restrict p, const float* __restrict q, const float* __restrict kt,
                         Eigen::Index Tp, Eigen::Index hs, float scale) noexcept {
  constexpr int NS = NC >= 4 ? 1 : 2;  // interleaved d streams
  __m512 acc[NS][NC];
  for (int s = 0; s < NS; ++s)
    for (int c = 0; c < NC; ++c) acc[s][c] = _mm512_setzero_ps();
  Eigen::Index d = 0;
  for (; d + NS <= hs; d += NS)
#pragma GCC unroll 2
    for (int s = 0; s < NS; ++s) {
      const __m512 qd = _mm512_set1_ps(q[d + s]);
#pragma GCC unroll 4
      for (int c = 0; c < NC; ++c)
        acc[s][c] = _mm512_fmadd_ps(qd, _mm512_load_ps(kt + (d + s) * Tp + 16 * c), acc[s][c]);
    }
  for (; d < hs; ++d) {
    const __m512 qd = _mm512_set1_ps(q[d]);
    for (int c = 0; c < NC; ++c)
      acc[0][c] = _mm512_fmadd_ps(qd, _mm512_load_ps(kt + d * Tp + 16 * c), acc[0][c]);
  }
  const __m512 vscale = _mm512_set1_ps(scale);
  for (int c = 0; c < NC; ++c) {
    __m512 a = acc[0][c];
    if constexpr (NS == 2) a = _mm512_add_ps(a, acc[1][c]);
    _mm512_store_ps(p + 16 * c, _mm512_mul_ps(a, vscale));
  }
}
}  // namespace detail
#endif

/// @brief Head h of causal self-attention for the queries i in [i0, i1):
/// y[i, h*hs:(h+1)*hs] = Σ_{j≤i} softmax_j(q_i·k_j / √hs) v_j  (torch: softmax(QKᵀ/√hs + mask) V).
/// @param qkv   [T, 3C] row-major: q = columns [0,C), k = [C,2C), v = [2C,3C); head h is
///              columns h*hs..h*hs+hs-1 of each. Keys 0..i1-1 are read.
/// @param y     row-major output, row stride ldy (only head h's columns of rows i0..i1-1)
/// @param kt    scratch of at least hs*attention_kt_stride(T) floats (keys, transposed)
/// @param p     scratch of at least attention_kt_stride(T) floats (one query's scores)
/// @note noexcept, allocation-free.
inline void attention_head_forward(float* __restrict y, Eigen::Index ldy,
                                   const float* __restrict qkv, Eigen::Index i0, Eigen::Index i1,
                                   Eigen::Index C, Eigen::Index hs, Eigen::Index h,
                                   float* __restrict kt, float* __restrict p) noexcept {
  const Eigen::Index ld = 3 * C, T = i1, Tp = attention_kt_stride(T);
  const float scale = 1.0f / std::sqrt(static_cast<float>(hs));
  const float* q = qkv + h * hs;
  const float* k = qkv + C + h * hs;
  const float* v = qkv + 2 * C + h * hs;
  // kt: (hs, Tp), keys transposed; columns >= T are never used.
  Eigen::Index j0 = 0, d16 = 0;
#if defined(__AVX512F__)
  d16 = hs / 16 * 16;  // 16×16 blocks in registers, the rest below
  for (; j0 + 16 <= T; j0 += 16)
    for (Eigen::Index d = 0; d < d16; d += 16)
      detail::transpose16(k + j0 * ld + d, ld, kt + d * Tp + j0, Tp);
#endif
  for (Eigen::Index j = 0; j < T; ++j)
    for (Eigen::Index d = j < j0 ? d16 : 0; d < hs; ++d) kt[d * Tp + j] = k[j * ld + d];
  for (Eigen::Index i = i0; i < i1; ++i) {
    const Eigen::Index n = i + 1;  // causal: keys 0..i
    const float* qi = q + i * ld;
    float* yi = y + i * ldy + h * hs;
#if defined(__AVX512F__)
    // Scores of the n16 = n rounded up to 16 keys (kt's columns past T are read but masked).
    const Eigen::Index n16 = (n + 15) / 16 * 16;
    Eigen::Index j = 0;
    for (; j + 64 <= n16; j += 64) detail::score_chunks<4>(p + j, qi, kt + j, Tp, hs, scale);
    switch ((n16 - j) / 16) {
      case 3:
        detail::score_chunks<3>(p + j, qi, kt + j, Tp, hs, scale);
        break;
      case 2:
        detail::score_chunks<2>(p + j, qi, kt + j, Tp, hs, scale);
        break;
      case 1:
        detail::score_chunks<1>(p + j, qi, kt + j, Tp, hs, scale);
        break;
      default:
        break;
    }
    // Softmax over keys 0..n-1 in registers: max, then exp (Eigen's vectorised pexp, the same
    // for every key, so no scalar tail) with the lanes j >= n set to exactly 0.
    const __m512i lane = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
    auto valid_lanes = [&](Eigen::Index j0) {
      return _mm512_cmplt_epi32_mask(
          _mm512_add_epi32(lane, _mm512_set1_epi32(static_cast<int>(j0))),
          _mm512_set1_epi32(static_cast<int>(n)));
    };
    __m512 vmax = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
    for (j = 0; j < n16; j += 16)
      vmax = _mm512_mask_max_ps(vmax, valid_lanes(j), vmax, _mm512_load_ps(p + j));
    const __m512 vm = _mm512_set1_ps(_mm512_reduce_max_ps(vmax));
    __m512 vsum = _mm512_setzero_ps();
    for (j = 0; j < n16; j += 16) {
      const __m512 e = _mm512_maskz_mov_ps(
          valid_lanes(j), Eigen::internal::pexp(_mm512_sub_ps(_mm512_load_ps(p + j), vm)));
      _mm512_store_ps(p + j, e);
      vsum = _mm512_add_ps(vsum, e);
    }
    const float inv = 1.0f / _mm512_reduce_add_ps(vsum);
#else
    for (Eigen::Index j = 0; j < n; ++j) p[j] = 0.0f;
    for (Eigen::Index d = 0; d < hs; ++d) {
      const float qd = qi[d];
      const float* kd = kt + d * Tp;
      for (Eigen::Index j = 0; j < n; ++j) p[j] += qd * kd[j];
    }
    for (Eigen::Index j = 0; j < n; ++j) p[j] *= scale;
    const float m = Eigen::Map<Eigen::ArrayXf>(p, n).maxCoeff();
    Eigen::Map<Eigen::ArrayXf> pa(p, n);
    pa = (pa - m).exp();
    const float inv = 1.0f / pa.sum();
#endif
#if defined(__AVX512F__)
    if (hs == 32) {  // the paper's head size: even and odd keys in separate chains
      __m512 e0 = _mm512_setzero_ps(), e1 = e0, o0 = e0, o1 = e0;
      Eigen::Index j = 0;
      for (; j + 1 < n; j += 2) {
        const __m512 pe = _mm512_set1_ps(p[j]), po = _mm512_set1_ps(p[j + 1]);
        const float* ve = v + j * ld;
        const float* vo = ve + ld;
        e0 = _mm512_fmadd_ps(pe, _mm512_loadu_ps(ve), e0);
        e1 = _mm512_fmadd_ps(pe, _mm512_loadu_ps(ve + 16), e1);
        o0 = _mm512_fmadd_ps(po, _mm512_loadu_ps(vo), o0);
        o1 = _mm512_fmadd_ps(po, _mm512_loadu_ps(vo + 16), o1);
      }
      if (j < n) {
        const __m512 pe = _mm512_set1_ps(p[j]);
        e0 = _mm512_fmadd_ps(pe, _mm512_loadu_ps(v + j * ld), e0);
        e1 = _mm512_fmadd_ps(pe, _mm512_loadu_ps(v + j * ld + 16), e1);
      }
      const __m512 vinv = _mm512_set1_ps(inv);
      _mm512_storeu_ps(yi, _mm512_mul_ps(_mm512_add_ps(e0, o0), vinv));
      _mm512_storeu_ps(yi + 16, _mm512_mul_ps(_mm512_add_ps(e1, o1), vinv));
      continue;
    }
#endif
    for (Eigen::Index d = 0; d < hs; ++d) yi[d] = 0.0f;
    for (Eigen::Index j = 0; j < n; ++j) {
      const float pj = p[j];
      const float* vj = v + j * ld;
      for (Eigen::Index d = 0; d < hs; ++d) yi[d] += pj * vj[d];
    }
    for (Eigen::Index d = 0; d < hs; ++d) yi[d] *= inv;
  }
}

/// All NH heads of causal self-attention (see attention_head_forward), hs = C / NH.
inline void attention_forward(float* y, const float* qkv, Eigen::Index T, Eigen::Index C,
                              Eigen::Index NH, float* kt, float* p) noexcept {
  for (Eigen::Index h = 0; h < NH; ++h)
    attention_head_forward(y, C, qkv, 0, T, C, C / NH, h, kt, p);
}

}  // namespace gridshield::dt::ops
