#pragma once
// Widening IEEE binary16 values (raw bits, as stored in a float16 dump) to float32.
#include <cstddef>
#include <cstdint>

namespace wam::io {

// out[i] = the float of the half whose bits are in[i], for i < n: exact (every half is a float),
// subnormals, infinities and signed zeros included; the same floats as Eigen::half's cast (a NaN
// stays a NaN). Vectorised with F16C: always where the build targets it (-march=native; AVX-512
// too where it has that), else where the CPU has it, found at run time (x86 GCC/Clang builds).
void half_to_float(const std::uint16_t* in, float* out, std::size_t n);

// The scalar code it falls back on, Eigen::half's cast one value at a time (for the tests).
void half_to_float_scalar(const std::uint16_t* in, float* out, std::size_t n);

}  // namespace wam::io
