#include "io/half_to_float.hpp"

#include <Eigen/Core>

#if defined(__F16C__)
#define WAM_F16C_ALWAYS 1
#elif (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
#define WAM_F16C_AT_RUN_TIME 1  // a portable build (WAM_NATIVE=OFF): compiled for F16C, used if the CPU has it
#include <cpuid.h>
#endif
#if defined(WAM_F16C_ALWAYS) || defined(WAM_F16C_AT_RUN_TIME)
#include <immintrin.h>
#endif

namespace wam::io {
namespace {

#if defined(WAM_F16C_ALWAYS) || defined(WAM_F16C_AT_RUN_TIME)
#if defined(WAM_F16C_AT_RUN_TIME)
__attribute__((target("avx,f16c")))
#endif
void half_to_float_f16c(const std::uint16_t* in, float* out, std::size_t n) {
  std::size_t i = 0;
#if defined(__AVX512F__)
  for (; i + 16 <= n; i += 16)
    _mm512_storeu_ps(out + i, _mm512_cvtph_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(in + i))));
#endif
  for (; i + 8 <= n; i += 8)
    _mm256_storeu_ps(out + i, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(in + i))));
  for (; i < n; ++i) out[i] = _cvtsh_ss(in[i]);
}
#endif

#if defined(WAM_F16C_AT_RUN_TIME)
bool cpu_has_f16c() {
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
  // "avx": the CPU has it and the OS saves the YMM registers, which F16C's 8-wide form needs.
  return __builtin_cpu_supports("avx") && __get_cpuid(1, &eax, &ebx, &ecx, &edx) && (ecx & bit_F16C) != 0;
}
#endif

}  // namespace

void half_to_float_scalar(const std::uint16_t* in, float* out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(Eigen::half(Eigen::half_impl::raw_uint16_to_half(in[i])));
}

void half_to_float(const std::uint16_t* in, float* out, std::size_t n) {
#if defined(WAM_F16C_ALWAYS)
  half_to_float_f16c(in, out, n);
#elif defined(WAM_F16C_AT_RUN_TIME)
  static const bool f16c = cpu_has_f16c();
  if (f16c) return half_to_float_f16c(in, out, n);
  half_to_float_scalar(in, out, n);
#else
  half_to_float_scalar(in, out, n);
#endif
}

}  // namespace wam::io
