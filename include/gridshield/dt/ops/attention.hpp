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

/// Row stride of the transposed-key scratch for T tokens (a multiple of 64 floats, so the
/// score loop can always run four 16-key chunks at once).
constexpr Eigen::Index attention_kt_stride(Eigen::Index T) noexcept {
  return (T + 63) / 64 * 64;
}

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
  Eigen::Index j0 = 0;
#if defined(__AVX512F__)
  if (16 * ld < (Eigen::Index{1} << 31)) {
    const __m512i rows =
        _mm512_mullo_epi32(_mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0),
                           _mm512_set1_epi32(static_cast<int>(ld)));
    for (; j0 + 16 <= T; j0 += 16)
      for (Eigen::Index d = 0; d < hs; ++d)
        _mm512_store_ps(kt + d * Tp + j0, _mm512_i32gather_ps(rows, k + j0 * ld + d, 4));
  }
#endif
  for (Eigen::Index j = j0; j < T; ++j)
    for (Eigen::Index d = 0; d < hs; ++d) kt[d * Tp + j] = k[j * ld + d];
  for (Eigen::Index i = i0; i < i1; ++i) {
    const Eigen::Index n = i + 1;  // causal: keys 0..i
    const float* qi = q + i * ld;
    float* yi = y + i * ldy + h * hs;
#if defined(__AVX512F__)
    // Scores 64 keys at a time, p[j..j+63] = Σ_d q[d]·kt[d][j..j+63]: four independent
    // FMA chains, so the loop is not bound by the FMA latency. The running max is kept in
    // a register (lanes j >= n masked out) so softmax needs no separate max pass.
    const __m512 vscale = _mm512_set1_ps(scale);
    __m512 vmax = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
    const __m512i lane = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
    for (Eigen::Index j = 0; j < n; j += 64) {
      __m512 a0 = _mm512_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
      const float* kj = kt + j;
      for (Eigen::Index d = 0; d < hs; ++d) {
        const __m512 qd = _mm512_set1_ps(qi[d]);
        a0 = _mm512_fmadd_ps(qd, _mm512_load_ps(kj + d * Tp), a0);
        a1 = _mm512_fmadd_ps(qd, _mm512_load_ps(kj + d * Tp + 16), a1);
        a2 = _mm512_fmadd_ps(qd, _mm512_load_ps(kj + d * Tp + 32), a2);
        a3 = _mm512_fmadd_ps(qd, _mm512_load_ps(kj + d * Tp + 48), a3);
      }
      const __m512 acc[4] = {a0, a1, a2, a3};
      for (int c = 0; c < 4; ++c) {
        const __m512 sc = _mm512_mul_ps(acc[c], vscale);
        _mm512_store_ps(p + j + 16 * c, sc);
        const __mmask16 valid = _mm512_cmplt_epi32_mask(
            _mm512_add_epi32(lane, _mm512_set1_epi32(static_cast<int>(j + 16 * c))),
            _mm512_set1_epi32(static_cast<int>(n)));
        vmax = _mm512_mask_max_ps(vmax, valid, vmax, sc);
      }
    }
    const float m = _mm512_reduce_max_ps(vmax);
#else
    for (Eigen::Index j = 0; j < n; ++j) p[j] = 0.0f;
    for (Eigen::Index d = 0; d < hs; ++d) {
      const float qd = qi[d];
      const float* kd = kt + d * Tp;
      for (Eigen::Index j = 0; j < n; ++j) p[j] += qd * kd[j];
    }
    for (Eigen::Index j = 0; j < n; ++j) p[j] *= scale;
    const float m = Eigen::Map<Eigen::ArrayXf>(p, n).maxCoeff();
#endif
    Eigen::Map<Eigen::ArrayXf> pa(p, n);
    pa = (pa - m).exp();
    const float inv = 1.0f / pa.sum();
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
