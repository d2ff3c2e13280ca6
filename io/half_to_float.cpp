#include "io/half_to_float.hpp"

#include <Eigen/Core>
#if defined(__F16C__)
#include <immintrin.h>
#endif

namespace wam::io {

void half_to_float(const std::uint16_t* in, float* out, std::size_t n) {
  std::size_t i = 0;
#if defined(__AVX512F__)
  for (; i + 16 <= n; i += 16)
    _mm512_storeu_ps(out + i, _mm512_cvtph_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(in + i))));
#endif
#if defined(__F16C__)
  for (; i + 8 <= n; i += 8)
    _mm256_storeu_ps(out + i, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(in + i))));
#endif
  for (; i < n; ++i) out[i] = static_cast<float>(Eigen::half(Eigen::half_impl::raw_uint16_to_half(in[i])));
}

}  // namespace wam::io
