#include "pca/small_matrix_kernels.hpp"

#include <algorithm>
#include <cstring>
#include <type_traits>
#include <vector>
#if defined(__AVX__)
#include <immintrin.h>
#endif

namespace wam::pca::kernels {
namespace {

constexpr Eigen::Index kLanes = 8;

#if defined(__AVX512F__)
typedef double Vec8d __attribute__((vector_size(64)));

inline Vec8d load8(const float* p) {
  return reinterpret_cast<Vec8d>(_mm512_cvtps_pd(_mm256_loadu_ps(p)));  // GCC splits the generic form in two
}
inline Vec8d load8(const double* p) {
  Vec8d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(double* p, const Vec8d& v) { std::memcpy(p, &v, sizeof v); }
#else
// Eight double lanes as two 256-bit halves. GCC keeps a 64-byte generic vector in memory where the
// machine's registers are narrower (every multiply-add of a tile then loads and stores its
// accumulator); two 32-byte halves stay in registers. Lane l is lo[l] for l < 4, hi[l - 4] above:
// the same lanes, and the same operation on each, as the 64-byte vector.
typedef double Vec4d __attribute__((vector_size(32)));
typedef float Vec4f __attribute__((vector_size(16)));
struct Vec8d {
  Vec4d lo{}, hi{};
  double operator[](int lane) const { return lane < 4 ? lo[lane] : hi[lane - 4]; }
};
inline Vec8d operator+(const Vec8d& a, const Vec8d& b) { return {a.lo + b.lo, a.hi + b.hi}; }
inline Vec8d operator-(const Vec8d& a, const Vec8d& b) { return {a.lo - b.lo, a.hi - b.hi}; }
inline Vec8d operator*(const Vec8d& a, const Vec8d& b) { return {a.lo * b.lo, a.hi * b.hi}; }
inline Vec8d operator*(const Vec8d& a, double b) { return {a.lo * b, a.hi * b}; }
inline Vec8d& operator+=(Vec8d& a, const Vec8d& b) { return a = a + b; }

inline Vec8d load8(const float* p) {
#if defined(__AVX__)
  // GCC lowers the generic conversion of 4 floats through the stack, two at a time.
  return {reinterpret_cast<Vec4d>(_mm256_cvtps_pd(_mm_loadu_ps(p))), reinterpret_cast<Vec4d>(_mm256_cvtps_pd(_mm_loadu_ps(p + 4)))};
#else
  Vec4f low, high;
  std::memcpy(&low, p, sizeof low);
  std::memcpy(&high, p + 4, sizeof high);
  return {__builtin_convertvector(low, Vec4d), __builtin_convertvector(high, Vec4d)};
#endif
}
inline Vec8d load8(const double* p) {
  Vec8d v;
  std::memcpy(&v.lo, p, sizeof v.lo);
  std::memcpy(&v.hi, p + 4, sizeof v.hi);
  return v;
}
inline void store(double* p, const Vec8d& v) {
  std::memcpy(p, &v.lo, sizeof v.lo);
  std::memcpy(p + 4, &v.hi, sizeof v.hi);
}
#endif

// Tile shapes by the vector registers there are. With AVX-512's 32 registers of 512 bits, a 4 x 4
// tile of Vec8d accumulators and its operands stay in registers; with AVX2's 16 of 256 bits (a
// Vec8d takes two) that tile does not fit, so the tiles there hold a quarter of the outputs. A
// tile's shape only chooses which outputs are computed together, never the arithmetic of one
// output (its lanes, the order of its sum): results are the same either way.
#if defined(__AVX512F__)
constexpr int kGramTile = 4;                          // rows x rows of the Gram matrix
constexpr int kMultiplyRows = 4, kMultiplyWidth = 3;  // X v
constexpr bool kPanelPairs = true;                    // X' w: two chunks of 8 columns a step
constexpr int kCovarianceWidth = 4;                   // columns of v a covariance tile takes (its rows are 4)
#else
constexpr int kGramTile = 2;
constexpr int kMultiplyRows = 2, kMultiplyWidth = 2;
constexpr bool kPanelPairs = false;
constexpr int kCovarianceWidth = 1;
#endif
// gram_lower converts rows up to this many values (4 MiB of doubles) to double once.
constexpr Eigen::Index kGramCopyLimit = Eigen::Index{1} << 19;

// A fixed summation order, so that results do not depend on anything but the input.
inline double sum_lanes(const Vec8d& v) { return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7])); }

// Up to kTile rows of x, as pointers; missing rows repeat the last one (their results are dropped).
template <int kTile>
void tile_rows(const FloatRows& x, Eigen::Index first, const float* (&rows)[kTile]) {
  for (int i = 0; i < kTile; ++i) rows[i] = x.row(std::min(first + i, x.rows - 1));
}

// out[a][b] = sum_j (a_j - m_j)(b_j - m_j) for kTile x kTile row pairs, m = 0 unless kCenter.
template <int kTile, bool kCenter, class T>
void dot_tile(const T* const (&a)[kTile], const T* const (&b)[kTile], const double* mean, Eigen::Index cols,
              double (&out)[kTile][kTile]) {
  Vec8d acc[kTile][kTile] = {};
  const Eigen::Index full = cols / kLanes * kLanes;
  for (Eigen::Index j = 0; j < full; j += kLanes) {
    const Vec8d m = kCenter ? load8(mean + j) : Vec8d{};
    Vec8d va[kTile], vb[kTile];
#pragma GCC unroll 4
    for (int i = 0; i < kTile; ++i) {
      va[i] = load8(a[i] + j) - m;
      vb[i] = load8(b[i] + j) - m;
    }
#pragma GCC unroll 4
    for (int i = 0; i < kTile; ++i)
#pragma GCC unroll 4
      for (int k = 0; k < kTile; ++k) acc[i][k] += va[i] * vb[k];
  }
  for (int i = 0; i < kTile; ++i)
    for (int k = 0; k < kTile; ++k) {
      double sum = sum_lanes(acc[i][k]);
      for (Eigen::Index j = full; j < cols; ++j) {
        const double m = kCenter ? mean[j] : 0.0;
        sum += (static_cast<double>(a[i][j]) - m) * (static_cast<double>(b[k][j]) - m);
      }
      out[i][k] = sum;
    }
}

// The lower triangle of the Gram matrix of the n rows rows(i) (float or double), kTile x kTile
// outputs a tile; a tile past the last row repeats it (those results are dropped).
template <class Rows>
void gram_lower_tiles(const Rows& rows, Eigen::Index n, Eigen::Index cols, const double* mean, double* g, Eigen::Index ldg) {
  constexpr int kTile = kGramTile;
  using T = std::remove_cv_t<std::remove_pointer_t<decltype(rows(0))>>;
  for (Eigen::Index r0 = 0; r0 < n; r0 += kTile)
    for (Eigen::Index c0 = 0; c0 <= r0; c0 += kTile) {
      const T* a[kTile];
      const T* b[kTile];
      for (int i = 0; i < kTile; ++i) a[i] = rows(std::min(r0 + i, n - 1)), b[i] = rows(std::min(c0 + i, n - 1));
      double out[kTile][kTile];
      if (mean)
        dot_tile<kTile, true>(a, b, mean, cols, out);
      else
        dot_tile<kTile, false>(a, b, mean, cols, out);
      for (int i = 0; i < kTile && r0 + i < n; ++i)
        for (int k = 0; k < kTile && c0 + k <= r0 + i; ++k) g[(c0 + k) * ldg + r0 + i] = out[i][k];
    }
}

// out columns [c0, c0 + kWidth) of X' w, sixteen output rows (columns of X) at a time: two
// independent accumulators per column keep both FMA pipes busy through the sum over X's rows
// (the order of that sum, and so every result, is the same as one chunk at a time).
template <int kWidth>
void multiply_transposed_panel(const FloatRows& x, const double* w, Eigen::Index c0, double* out) {
  const Eigen::Index full = x.cols / kLanes * kLanes, pairs = kPanelPairs ? x.cols / (2 * kLanes) * (2 * kLanes) : 0;
  for (Eigen::Index j = 0; j < pairs; j += 2 * kLanes) {
    Vec8d low[kWidth] = {}, high[kWidth] = {};
    for (Eigen::Index r = 0; r < x.rows; ++r) {
      const Vec8d v0 = load8(x.row(r) + j), v1 = load8(x.row(r) + j + kLanes);
#pragma GCC unroll 8
      for (int c = 0; c < kWidth; ++c) {
        const double weight = w[(c0 + c) * x.rows + r];
        low[c] += v0 * weight;
        high[c] += v1 * weight;
      }
    }
    for (int c = 0; c < kWidth; ++c) {
      store(out + (c0 + c) * x.cols + j, low[c]);
      store(out + (c0 + c) * x.cols + j + kLanes, high[c]);
    }
  }
  for (Eigen::Index j = pairs; j < full; j += kLanes) {
    Vec8d acc[kWidth] = {};
    for (Eigen::Index r = 0; r < x.rows; ++r) {
      const Vec8d v = load8(x.row(r) + j);
#pragma GCC unroll 8
      for (int c = 0; c < kWidth; ++c) acc[c] += v * w[(c0 + c) * x.rows + r];
    }
    for (int c = 0; c < kWidth; ++c) store(out + (c0 + c) * x.cols + j, acc[c]);
  }
  for (Eigen::Index j = full; j < x.cols; ++j)
    for (int c = 0; c < kWidth; ++c) {
      double sum = 0.0;
      for (Eigen::Index r = 0; r < x.rows; ++r) sum += static_cast<double>(x.row(r)[j]) * w[(c0 + c) * x.rows + r];
      out[(c0 + c) * x.cols + j] = sum;
    }
}

// out rows [r0, r0 + kTile) x columns [c0, c0 + kWidth) of X v.
template <int kTile, int kWidth>
void multiply_tile(const FloatRows& x, const double* v, Eigen::Index ldv, Eigen::Index r0, Eigen::Index c0,
                   double* out, Eigen::Index ldo) {
  const float* a[kTile];
  tile_rows(x, r0, a);
  Vec8d acc[kTile][kWidth] = {};
  const Eigen::Index full = x.cols / kLanes * kLanes;
  for (Eigen::Index j = 0; j < full; j += kLanes) {
    Vec8d columns[kWidth];
#pragma GCC unroll 4
    for (int c = 0; c < kWidth; ++c) columns[c] = load8(v + (c0 + c) * ldv + j);
#pragma GCC unroll 4
    for (int i = 0; i < kTile; ++i) {
      const Vec8d row = load8(a[i] + j);
#pragma GCC unroll 4
      for (int c = 0; c < kWidth; ++c) acc[i][c] += row * columns[c];
    }
  }
  for (int i = 0; i < kTile && r0 + i < x.rows; ++i)
    for (int c = 0; c < kWidth; ++c) {
      double sum = sum_lanes(acc[i][c]);
      for (Eigen::Index j = full; j < x.cols; ++j) sum += static_cast<double>(a[i][j]) * v[(c0 + c) * ldv + j];
      out[(c0 + c) * ldo + r0 + i] = sum;
    }
}

// out[:, c0 .. c0 + kWidth) += sum over the tile's rows of a_i (a_i' v_c), a_i = x_i - m (m = 0
// unless kCenter), for the rows [r0, r0 + 4) of x.
template <int kWidth, bool kCenter>
void covariance_tile(const FloatRows& x, const double* mean, const double* v, Eigen::Index ldv, Eigen::Index r0,
                     Eigen::Index c0, double* out, Eigen::Index ldo) {
  constexpr int kTile = 4;
  const float* a[kTile];
  tile_rows(x, r0, a);
  const int live = static_cast<int>(std::min<Eigen::Index>(kTile, x.rows - r0));
  Vec8d acc[kTile][kWidth] = {};
  const Eigen::Index full = x.cols / kLanes * kLanes;
  for (Eigen::Index j = 0; j < full; j += kLanes) {
    const Vec8d m = kCenter ? load8(mean + j) : Vec8d{};
    Vec8d columns[kWidth];
#pragma GCC unroll 4
    for (int c = 0; c < kWidth; ++c) columns[c] = load8(v + (c0 + c) * ldv + j);
#pragma GCC unroll 4
    for (int i = 0; i < kTile; ++i) {
      const Vec8d row = load8(a[i] + j) - m;
#pragma GCC unroll 4
      for (int c = 0; c < kWidth; ++c) acc[i][c] += row * columns[c];
    }
  }
  double s[kTile][kWidth];
  for (int i = 0; i < kTile; ++i)
    for (int c = 0; c < kWidth; ++c) {
      double sum = sum_lanes(acc[i][c]);
      for (Eigen::Index j = full; j < x.cols; ++j)
        sum += (static_cast<double>(a[i][j]) - (kCenter ? mean[j] : 0.0)) * v[(c0 + c) * ldv + j];
      s[i][c] = i < live ? sum : 0.0;  // a repeated last row adds nothing
    }
  for (Eigen::Index j = 0; j < full; j += kLanes) {
    const Vec8d m = kCenter ? load8(mean + j) : Vec8d{};
    Vec8d rows[kTile];
#pragma GCC unroll 4
    for (int i = 0; i < kTile; ++i) rows[i] = load8(a[i] + j) - m;
#pragma GCC unroll 4
    for (int c = 0; c < kWidth; ++c) {
      Vec8d o = load8(out + (c0 + c) * ldo + j);
      // The products one statement each, in this order: where the compiler fuses a product with
      // the sum it feeds, it fuses the first one (r0 s0 + r1 s1 -> fma(r0, s0, r1 s1)), whatever
      // the vector type is.
      const Vec8d p0 = rows[0] * s[0][c];
      const Vec8d p1 = rows[1] * s[1][c];
      const Vec8d p2 = rows[2] * s[2][c];
      const Vec8d p3 = rows[3] * s[3][c];
      o += ((p0 + p1) + (p2 + p3));
      store(out + (c0 + c) * ldo + j, o);
    }
  }
  for (Eigen::Index j = full; j < x.cols; ++j) {
    const double m = kCenter ? mean[j] : 0.0;
    for (int c = 0; c < kWidth; ++c) {
      double sum = 0.0;
      for (int i = 0; i < kTile; ++i) sum += (static_cast<double>(a[i][j]) - m) * s[i][c];
      out[(c0 + c) * ldo + j] += sum;
    }
  }
}

template <bool kCenter>
void covariance_product_impl(const FloatRows& x, const double* mean, const double* v, Eigen::Index ldv,
                             Eigen::Index width, double* out, Eigen::Index ldo) {
  for (Eigen::Index r0 = 0; r0 < x.rows; r0 += 4)
    for (Eigen::Index c0 = 0; c0 < width; c0 += kCovarianceWidth) {
      switch (std::min<Eigen::Index>(kCovarianceWidth, width - c0)) {
        case 4: covariance_tile<4, kCenter>(x, mean, v, ldv, r0, c0, out, ldo); break;
        case 3: covariance_tile<3, kCenter>(x, mean, v, ldv, r0, c0, out, ldo); break;
        case 2: covariance_tile<2, kCenter>(x, mean, v, ldv, r0, c0, out, ldo); break;
        default: covariance_tile<1, kCenter>(x, mean, v, ldv, r0, c0, out, ldo);
      }
    }
}

}  // namespace

double squared_norm(const float* data, Eigen::Index count) {
  Vec8d even = {}, odd = {};
  Eigen::Index i = 0;
  for (; i + 2 * kLanes <= count; i += 2 * kLanes) {
    const Vec8d a = load8(data + i), b = load8(data + i + kLanes);
    even += a * a;
    odd += b * b;
  }
  double total = sum_lanes(even + odd);
  for (; i < count; ++i) total += static_cast<double>(data[i]) * static_cast<double>(data[i]);
  return total;
}

void row_mean(const FloatRows& x, double* mean) {
  const Eigen::Index full = x.cols / kLanes * kLanes;
  const double inverse_rows = x.rows > 0 ? 1.0 / static_cast<double>(x.rows) : 0.0;
  for (Eigen::Index j = 0; j < full; j += kLanes) {
    Vec8d sum = {};
    for (Eigen::Index r = 0; r < x.rows; ++r) sum += load8(x.row(r) + j);
    store(mean + j, sum * inverse_rows);
  }
  for (Eigen::Index j = full; j < x.cols; ++j) {
    double sum = 0.0;
    for (Eigen::Index r = 0; r < x.rows; ++r) sum += static_cast<double>(x.row(r)[j]);
    mean[j] = sum * inverse_rows;
  }
}

void gram_lower(const FloatRows& x, const double* mean, double* g, Eigen::Index ldg, std::vector<double>& copy) {
  if (x.rows == 0) return;
  if (x.rows * x.cols > kGramCopyLimit) {
    gram_lower_tiles([&](Eigen::Index i) { return x.row(i); }, x.rows, x.cols, mean, g, ldg);
    return;
  }
  // Each row is read by every tile of its row and column of the triangle: converted to double
  // once, the tiles' loads no longer convert (the same values, so the same results).
  if (copy.size() < static_cast<std::size_t>(x.rows * x.cols)) copy.resize(static_cast<std::size_t>(x.rows * x.cols));
  for (Eigen::Index r = 0; r < x.rows; ++r) {
    const float* source = x.row(r);
    double* target = copy.data() + r * x.cols;
    const Eigen::Index full = x.cols / kLanes * kLanes;
    for (Eigen::Index j = 0; j < full; j += kLanes) store(target + j, load8(source + j));
    for (Eigen::Index j = full; j < x.cols; ++j) target[j] = source[j];
  }
  const double* rows = copy.data();
  gram_lower_tiles([&](Eigen::Index i) { return rows + i * x.cols; }, x.rows, x.cols, mean, g, ldg);
}

void multiply_transposed(const FloatRows& x, const double* w, Eigen::Index width, double* out) {
  for (Eigen::Index c0 = 0; c0 < width; c0 += 4) {
    switch (std::min<Eigen::Index>(4, width - c0)) {
      case 4: multiply_transposed_panel<4>(x, w, c0, out); break;
      case 3: multiply_transposed_panel<3>(x, w, c0, out); break;
      case 2: multiply_transposed_panel<2>(x, w, c0, out); break;
      default: multiply_transposed_panel<1>(x, w, c0, out);
    }
  }
}

void multiply(const FloatRows& x, const double* v, Eigen::Index ldv, Eigen::Index width, double* out,
              Eigen::Index ldo) {
  if (x.rows == 0) return;
  for (Eigen::Index r0 = 0; r0 < x.rows; r0 += kMultiplyRows) {
    for (Eigen::Index c0 = 0; c0 < width; c0 += kMultiplyWidth) {
      switch (std::min<Eigen::Index>(kMultiplyWidth, width - c0)) {
        case 3: multiply_tile<kMultiplyRows, 3>(x, v, ldv, r0, c0, out, ldo); break;
        case 2: multiply_tile<kMultiplyRows, 2>(x, v, ldv, r0, c0, out, ldo); break;
        default: multiply_tile<kMultiplyRows, 1>(x, v, ldv, r0, c0, out, ldo);
      }
    }
  }
}

void covariance_product(const FloatRows& x, const double* mean, const double* v, Eigen::Index ldv, Eigen::Index width,
                        double* out, Eigen::Index ldo) {
  for (Eigen::Index c = 0; c < width; ++c) std::fill(out + c * ldo, out + c * ldo + x.cols, 0.0);
  if (x.rows == 0) return;
  if (mean)
    covariance_product_impl<true>(x, mean, v, ldv, width, out, ldo);
  else
    covariance_product_impl<false>(x, nullptr, v, ldv, width, out, ldo);
}

double centred_squared_norm(const FloatRows& x, const double* mean) {
  if (!mean) {
    double total = 0.0;
    for (Eigen::Index r = 0; r < x.rows; ++r) total += squared_norm(x.row(r), x.cols);
    return total;
  }
  const Eigen::Index full = x.cols / kLanes * kLanes;
  double total = 0.0;
  for (Eigen::Index r = 0; r < x.rows; ++r) {
    Vec8d acc = {};
    for (Eigen::Index j = 0; j < full; j += kLanes) {
      const Vec8d a = load8(x.row(r) + j) - load8(mean + j);
      acc += a * a;
    }
    double sum = sum_lanes(acc);
    for (Eigen::Index j = full; j < x.cols; ++j) {
      const double a = static_cast<double>(x.row(r)[j]) - mean[j];
      sum += a * a;
    }
    total += sum;
  }
  return total;
}

}  // namespace wam::pca::kernels
