#include "pca/small_matrix_kernels.hpp"

#include <algorithm>
#include <cstring>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace wam::pca::kernels {
namespace {

typedef double Vec8d __attribute__((vector_size(64)));
typedef double Vec4d __attribute__((vector_size(32)));
typedef float Vec8f __attribute__((vector_size(32)));

inline Vec8d load8(const float* p) {
#if defined(__AVX512F__)
  return reinterpret_cast<Vec8d>(_mm512_cvtps_pd(_mm256_loadu_ps(p)));  // GCC splits the generic form in two
#else
  Vec8f f;
  std::memcpy(&f, p, sizeof f);
  return __builtin_convertvector(f, Vec8d);
#endif
}
inline void store(double* p, const Vec8d& v) { std::memcpy(p, &v, sizeof v); }

// Accumulates rows [r0, r0 + 8 kRowVectors) x columns [c0, c0 + 8) of the (centred) Gram matrix in
// registers. kDiagonal: r0 == c0, so the broadcast values are the first row vector.
template <int kRowVectors, bool kDiagonal, bool kCenter>
void gram_tile(const PaddedColumns& d, const double* means, Eigen::Index r0, Eigen::Index c0, double* g) {
  Vec8d acc[8][kRowVectors] = {};
  for (Eigen::Index j = 0; j < d.cols(); ++j) {
    const float* column = d.column(j);
    const double mean = kCenter ? means[j] : 0.0;
    Vec8d rows[kRowVectors];
#pragma GCC unroll 8
    for (int v = 0; v < kRowVectors; ++v) rows[v] = load8(column + r0 + 8 * v) - mean;
    double broadcast[8];
    store(broadcast, kDiagonal ? rows[0] : load8(column + c0) - mean);
#pragma GCC unroll 8
    for (int c = 0; c < 8; ++c) {
#pragma GCC unroll 8
      for (int v = 0; v < kRowVectors; ++v) acc[c][v] += rows[v] * broadcast[c];
    }
  }
  const Eigen::Index ld = d.ld();
  for (int c = 0; c < 8; ++c)
    for (int v = 0; v < kRowVectors; ++v) store(g + (c0 + c) * ld + r0 + 8 * v, acc[c][v]);
}

template <bool kCenter>
void gram_lower_impl(const PaddedColumns& d, const double* means, double* g) {
  // Column blocks of 8; below each diagonal block, row chunks of at most 3 vectors (24 accumulators).
  const Eigen::Index ld = d.ld();
  for (Eigen::Index c0 = 0; c0 < ld; c0 += 8) {
    for (Eigen::Index r0 = c0; r0 < ld; r0 += 24) {
      const Eigen::Index vectors = std::min<Eigen::Index>(3, (ld - r0) / 8);
      if (r0 == c0) {
        if (vectors == 3) gram_tile<3, true, kCenter>(d, means, r0, c0, g);
        if (vectors == 2) gram_tile<2, true, kCenter>(d, means, r0, c0, g);
        if (vectors == 1) gram_tile<1, true, kCenter>(d, means, r0, c0, g);
      } else {
        if (vectors == 3) gram_tile<3, false, kCenter>(d, means, r0, c0, g);
        if (vectors == 2) gram_tile<2, false, kCenter>(d, means, r0, c0, g);
        if (vectors == 1) gram_tile<1, false, kCenter>(d, means, r0, c0, g);
      }
    }
  }
}

// Eight columns at a time, converted to double on the stack first, so that every FMA takes its
// broadcast operand straight from memory; 16 independent chains (8 columns x even/odd rows) keep
// the FMA units busy instead of waiting on latency.
template <class Vec, int kWidth>
void multiply_transposed_impl(const PaddedColumns& d, const double* w, double* out) {
  constexpr Eigen::Index kColumns = 8;
  const Eigen::Index ld = d.ld(), cols = d.cols();
  double converted[kColumns][kMaxTiledRows];
  for (Eigen::Index j = 0; j < cols; j += kColumns) {
    const Eigen::Index count = std::min(kColumns, cols - j);
    for (Eigen::Index c = 0; c < kColumns; ++c) {
      const float* column = d.column(c < count ? j + c : j);
      for (Eigen::Index v = 0; v < ld; v += 8) store(&converted[c][v], load8(column + v));
    }
    Vec even[kColumns] = {}, odd[kColumns] = {};
    for (Eigen::Index r = 0; r < ld; r += 2) {  // ld is a multiple of 8
      Vec row_even, row_odd;
      std::memcpy(&row_even, w + r * kWidth, sizeof(Vec));
      std::memcpy(&row_odd, w + (r + 1) * kWidth, sizeof(Vec));
#pragma GCC unroll 8
      for (Eigen::Index c = 0; c < kColumns; ++c) {
        even[c] += row_even * converted[c][r];
        odd[c] += row_odd * converted[c][r + 1];
      }
    }
    for (Eigen::Index c = 0; c < count; ++c) {
      const Vec sum = even[c] + odd[c];
      std::memcpy(out + (j + c) * kWidth, &sum, sizeof(Vec));
    }
  }
}

}  // namespace

PaddedColumns::PaddedColumns(const Eigen::Ref<const Eigen::MatrixXf>& d, std::vector<float>& tail_storage)
    : data_(d.data()), rows_(d.rows()), cols_(d.cols()), ld_(padded_rows(d.rows())), stride_(d.outerStride()) {
  // Column j can be read directly up to ld entries while j * stride + ld <= (cols - 1) * stride + rows.
  tail_first_ = cols_;
  if (cols_ > 0 && ld_ > rows_) {
    const Eigen::Index last_end = (cols_ - 1) * stride_ + rows_;
    tail_first_ = std::clamp<Eigen::Index>(last_end >= ld_ ? (last_end - ld_) / stride_ + 1 : 0, 0, cols_);
  }
  tail_storage.assign(static_cast<std::size_t>((cols_ - tail_first_) * ld_), 0.0f);
  for (Eigen::Index j = tail_first_; j < cols_; ++j)
    std::memcpy(tail_storage.data() + (j - tail_first_) * ld_, data_ + j * stride_, sizeof(float) * rows_);
  tail_ = tail_storage.data();
}

double squared_norm(const float* data, Eigen::Index count) {
  Vec8d even = {}, odd = {};
  Eigen::Index i = 0;
  for (; i + 16 <= count; i += 16) {
    const Vec8d a = load8(data + i), b = load8(data + i + 8);
    even += a * a;
    odd += b * b;
  }
  const Vec8d sum = even + odd;
  double total = ((sum[0] + sum[1]) + (sum[2] + sum[3])) + ((sum[4] + sum[5]) + (sum[6] + sum[7]));
  for (; i < count; ++i) total += static_cast<double>(data[i]) * static_cast<double>(data[i]);
  return total;
}

void column_means(const PaddedColumns& d, double* means) {
  const Eigen::Index rows = d.rows(), full = rows / 8 * 8;
  const double inverse_rows = rows > 0 ? 1.0 / static_cast<double>(rows) : 0.0;
  for (Eigen::Index j = 0; j < d.cols(); ++j) {
    const float* column = d.column(j);
    Vec8d sum = {};
    for (Eigen::Index v = 0; v < full; v += 8) sum += load8(column + v);
    double total = ((sum[0] + sum[1]) + (sum[2] + sum[3])) + ((sum[4] + sum[5]) + (sum[6] + sum[7]));
    for (Eigen::Index i = full; i < rows; ++i) total += static_cast<double>(column[i]);
    means[j] = total * inverse_rows;
  }
}

void gram_lower(const PaddedColumns& d, const double* means, double* g) {
  if (means)
    gram_lower_impl<true>(d, means, g);
  else
    gram_lower_impl<false>(d, nullptr, g);
}

void multiply_transposed(const PaddedColumns& d, const double* w, Eigen::Index width, double* out) {
  if (width == 4)
    multiply_transposed_impl<Vec4d, 4>(d, w, out);
  else
    multiply_transposed_impl<Vec8d, 8>(d, w, out);
}

}  // namespace wam::pca::kernels
