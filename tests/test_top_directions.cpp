#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <thread>
#include <tuple>

#include "pca/normal_sampler.hpp"
#include "wamsep/top_directions.hpp"
#include "pca/top_eigenpairs.hpp"

using wam::pca::DirectionsOptions;
using wam::pca::top_directions;
using RowMatrix = wam::pca::RowMajorMatrixXf;

namespace {

Eigen::MatrixXf gaussian(Eigen::Index rows, Eigen::Index cols, std::uint64_t seed) {
  wam::NormalSampler sampler(seed);
  Eigen::MatrixXf m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = static_cast<float>(sampler.normal());
  return m;
}

Eigen::MatrixXd orthonormal(Eigen::Index rows, Eigen::Index cols, std::uint64_t seed) {
  const Eigen::MatrixXd g = gaussian(rows, cols, seed).cast<double>();
  return g.householderQr().householderQ() * Eigen::MatrixXd::Identity(rows, cols);
}

// Cosines of the principal angles between the column spans of two orthonormal bases.
Eigen::VectorXd principal_cosines(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return Eigen::JacobiSVD<Eigen::MatrixXd>(a.transpose() * b).singularValues();
}

double orthonormality_error(const Eigen::MatrixXd& v) {
  return (v.transpose() * v - Eigen::MatrixXd::Identity(v.cols(), v.cols())).cwiseAbs().maxCoeff();
}

struct Exact {
  Eigen::VectorXd singular_values;
  Eigen::MatrixXd V;
  double total = 0.0;
};

Exact exact_svd(const Eigen::MatrixXf& d, bool center) {
  Eigen::MatrixXd x = d.cast<double>();
  if (center) x.rowwise() -= x.colwise().mean();
  Eigen::BDCSVD<Eigen::MatrixXd> svd(x, Eigen::ComputeThinV);
  return {svd.singularValues(), svd.matrixV(), x.squaredNorm()};
}

void check_against(const wam::pca::Directions& got, const Exact& exact, int k, double tolerance) {
  for (int i = 0; i < k && i < exact.singular_values.size(); ++i) {
    INFO("singular value " << i);
    CHECK(got.singular_values(i) == Approx(exact.singular_values(i)).epsilon(tolerance));
    CHECK(got.explained_variance_ratio(i) ==
          Approx(exact.singular_values(i) * exact.singular_values(i) / exact.total).epsilon(tolerance));
  }
}

}  // namespace

TEST_CASE("top_directions recovers planted orthogonal directions", "[pca]") {
  const Eigen::MatrixXd left = orthonormal(30, 3, 1), right = orthonormal(256, 3, 2);
  const Eigen::Vector3d scales(50.0, 20.0, 5.0);
  const Eigen::MatrixXf d = (left * scales.asDiagonal() * right.transpose()).cast<float>();
  const auto got = top_directions(d, {.k = 3, .center = false});
  REQUIRE(got.V.rows() == 256);
  REQUIRE(got.V.cols() == 3);
  CHECK(got.rank == 3);
  for (int i = 0; i < 3; ++i) CHECK(got.singular_values(i) == Approx(scales(i)).epsilon(1e-5));
  CHECK(got.explained_variance_ratio.sum() == Approx(1.0).epsilon(1e-6));
  CHECK(principal_cosines(got.V, right).minCoeff() > 1.0 - 1e-10);
  CHECK(orthonormality_error(got.V) < 1e-12);
  check_against(got, exact_svd(d, false), 3, 1e-9);
}

TEST_CASE("top_directions matches an exact SVD on the tiled and the GEMM path", "[pca]") {
  for (const auto& [rows, cols] : {std::pair{30, 2048}, {64, 500}, {65, 500}, {150, 400}, {7, 9}}) {
    for (const bool center : {false, true}) {
      INFO("P = " << rows << " D = " << cols << " center = " << center);
      const Eigen::MatrixXf d = gaussian(rows, cols, 10 + rows);
      const int k = rows > 12 ? 12 : 4;  // more than 8 columns exercises the chunked product
      const auto got = top_directions(d, {.k = k, .center = center});
      const Exact exact = exact_svd(d, center);
      check_against(got, exact, k, 1e-9);
      CHECK(orthonormality_error(got.V) < 1e-12);
      CHECK(got.mean_difference.isApprox(d.cast<double>().colwise().mean().transpose(), 1e-12));
    }
  }
}

TEST_CASE("top_directions reads strided blocks of a larger matrix", "[pca]") {
  const Eigen::MatrixXf big = gaussian(40, 600, 13);
  for (const auto& [rows, cols] : {std::pair{30, 600}, {5, 600}, {40, 17}, {1, 9}}) {
    INFO("P = " << rows << " D = " << cols);
    const auto block = big.topLeftCorner(rows, cols);  // outer stride 40
    const Eigen::MatrixXf copy = block;
    const auto strided = top_directions(block, {.k = 3, .center = true});
    const auto contiguous = top_directions(copy, {.k = 3, .center = true});
    CHECK(strided.V == contiguous.V);
    CHECK(strided.singular_values == contiguous.singular_values);
    check_against(strided, exact_svd(copy, true), std::min(3, rows - 1), 1e-9);
  }
}

TEST_CASE("top_directions pads a rank-deficient basis deterministically", "[pca]") {
  SECTION("fewer rows than k") {
    const Eigen::MatrixXf d = gaussian(2, 100, 3);
    const auto got = top_directions(d, {.k = 3, .center = false});
    CHECK(got.rank == 2);
    CHECK(got.singular_values(2) == 0.0);
    CHECK(got.explained_variance_ratio(2) == 0.0);
    CHECK(got.explained_variance_ratio.head(2).sum() == Approx(1.0));
    CHECK(orthonormality_error(got.V) < 1e-12);
  }
  SECTION("identical rows") {
    const Eigen::MatrixXf d = gaussian(1, 64, 4).replicate(12, 1);
    const auto uncentred = top_directions(d, {.k = 3, .center = false});
    CHECK(uncentred.rank == 1);
    CHECK(uncentred.singular_values(0) == Approx(std::sqrt(12.0) * d.row(0).cast<double>().norm()));
    CHECK(uncentred.singular_values.tail(2).isZero());
    CHECK(uncentred.cos_pc1_mean_difference == Approx(1.0));
    CHECK(orthonormality_error(uncentred.V) < 1e-12);
    const auto centred = top_directions(d, {.k = 3, .center = true});
    CHECK(centred.rank == 0);
    CHECK(centred.singular_values.isZero());
    CHECK(orthonormality_error(centred.V) < 1e-12);
  }
  SECTION("zero matrix and no rows are finite") {
    for (const Eigen::Index rows : {Eigen::Index{5}, Eigen::Index{0}}) {
      const Eigen::MatrixXf d = Eigen::MatrixXf::Zero(rows, 40);
      for (const bool center : {false, true}) {
        const auto got = top_directions(d, {.k = 3, .center = center});
        CHECK(got.rank == 0);
        CHECK(got.V.allFinite());
        CHECK(got.singular_values.isZero());
        CHECK(got.explained_variance_ratio.isZero());
        CHECK(got.mean_difference.isZero());
        CHECK(got.cos_pc1_mean_difference == 0.0);
        CHECK(orthonormality_error(got.V) < 1e-12);
      }
    }
  }
  SECTION("the completion is a function of the input only") {
    const Eigen::MatrixXf d = gaussian(2, 100, 5);
    const auto a = top_directions(d, {.k = 5});
    const auto b = top_directions(d, {.k = 5});
    CHECK(a.V == b.V);
  }
}

namespace {

// Contrast rows d = pos - neg of a pooled set whose perturbation is an exact shift along one
// direction (zero on four massive nuisance axes of ~300): rank 1 up to the float rounding of the
// subtraction, like tests/faults/rank1_pooled_slab.h5. 48 rows: above kDenseEigenRows (Lanczos).
Eigen::MatrixXf rank_one_contrasts(std::uint64_t seed) {
  const Eigen::Index rows = 48, cols = 512;
  wam::NormalSampler sampler(seed);
  Eigen::VectorXf shift = gaussian(cols, 1, seed + 1).col(0);
  shift.head(4).setZero();
  shift *= 0.2f / shift.norm() * std::sqrt(static_cast<float>(cols));
  Eigen::MatrixXf d(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const float amount = static_cast<float>(1.0 + 0.1 * sampler.normal());
    for (Eigen::Index j = 0; j < cols; ++j) {
      const float neg = static_cast<float>(sampler.normal() * (j < 4 ? 300.0 : 1.0));
      const float pos = neg + amount * shift(j);
      d(i, j) = pos - neg;
    }
  }
  return d;
}

}  // namespace

TEST_CASE("top_eigenpairs falls back to the dense solver on rank-1 input above the Lanczos size", "[pca]") {
  for (std::uint64_t seed : {21, 22, 23, 24}) {
    INFO("seed " << seed);
    const Eigen::MatrixXd d = rank_one_contrasts(seed).cast<double>();
    REQUIRE(d.rows() > wam::pca::kDenseEigenRows);
    const Eigen::MatrixXd gram = d * d.transpose();
    const double floor = 8.0 * static_cast<double>(d.rows()) * std::numeric_limits<double>::epsilon() * gram.trace();
    Eigen::MatrixXd work = gram;
    wam::pca::TopEigenpairs top;
    REQUIRE_NOTHROW(top = wam::pca::top_eigenpairs(work, 3, floor));
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> dense(gram);
    const Eigen::Index n = gram.rows();
    REQUIRE(top.values.size() == 3);
    CHECK(top.values(0) == Approx(dense.eigenvalues()(n - 1)).epsilon(1e-12));
    CHECK(std::abs(top.vectors.col(0).dot(dense.eigenvectors().col(n - 1))) == Approx(1.0).epsilon(1e-10));
    CHECK(top.values(1) <= floor);  // the rest is rounding

    const auto got = top_directions(rank_one_contrasts(seed), {.k = 3});
    CHECK(got.rank == 1);
    check_against(got, exact_svd(rank_one_contrasts(seed), false), 1, 1e-9);
    CHECK(orthonormality_error(got.V) < 1e-12);
  }
}

TEST_CASE("top_directions sign convention", "[pca]") {
  Eigen::MatrixXf d = gaussian(30, 512, 6);
  d.rowwise() += 0.3f * gaussian(1, 512, 7).row(0);
  for (const bool center : {false, true}) {
    const auto got = top_directions(d, {.k = 3, .center = center});
    CHECK(got.V.col(0).dot(got.mean_difference) > 0.0);
    CHECK(got.cos_pc1_mean_difference == Approx(got.V.col(0).dot(got.mean_difference) / got.mean_difference.norm()));
    for (int c = 1; c < 3; ++c) {
      Eigen::Index largest = 0;
      got.V.col(c).cwiseAbs().maxCoeff(&largest);
      CHECK(got.V(largest, c) > 0.0);
    }
    // Flipping every direction flips the mean difference: PC1 follows it, the others keep their sign.
    const auto flipped = top_directions(-d, {.k = 3, .center = center});
    CHECK((flipped.V.col(0) + got.V.col(0)).norm() < 1e-9);
    CHECK((flipped.V.rightCols(2) - got.V.rightCols(2)).norm() < 1e-9);
  }
}

TEST_CASE("top_directions centring", "[pca]") {
  // A large common offset along e_0 and spread along e_1: uncentred PC1 is the offset, centred PC1 the spread.
  Eigen::MatrixXf d = 0.01f * gaussian(20, 50, 8);
  for (int i = 0; i < 20; ++i) {
    d(i, 0) += 10.0f;
    d(i, 1) += static_cast<float>(i % 2 == 0 ? 1.0 : -1.0);
  }
  const auto uncentred = top_directions(d, {.k = 2, .center = false});
  const auto centred = top_directions(d, {.k = 2, .center = true});
  CHECK(std::abs(uncentred.V(0, 0)) > 0.999);
  CHECK(std::abs(centred.V(1, 0)) > 0.999);
  CHECK(centred.mean_difference.isApprox(uncentred.mean_difference));
  // Centring inside equals decomposing explicitly centred data (whose mean is ~0).
  Eigen::MatrixXf explicit_centred = (d.cast<double>().rowwise() - d.cast<double>().colwise().mean()).cast<float>();
  const auto reference = top_directions(explicit_centred, {.k = 2, .center = false});
  CHECK(centred.singular_values.isApprox(reference.singular_values, 1e-5));
  CHECK(principal_cosines(centred.V, reference.V).minCoeff() > 1.0 - 1e-8);
}

TEST_CASE("top_directions rejects bad arguments", "[pca]") {
  const Eigen::MatrixXf d = gaussian(4, 6, 9);
  CHECK_THROWS_AS(top_directions(d, {.k = 0}), std::invalid_argument);
  CHECK_THROWS_AS(top_directions(d, {.k = 7}), std::invalid_argument);
  Eigen::MatrixXf bad = d;
  bad(2, 3) = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(top_directions(bad, {.k = 2}), std::invalid_argument);
  bad(2, 3) = std::numeric_limits<float>::infinity();
  CHECK_THROWS_AS(top_directions(bad, {.k = 2}), std::invalid_argument);
}

TEST_CASE("top_directions is deterministic and thread safe", "[pca]") {
  const Eigen::MatrixXf a = gaussian(30, 2048, 11), b = gaussian(25, 1000, 12);
  const auto a_ref = top_directions(a), b_ref = top_directions(b);
  bool same_a = true, same_b = true;
  std::thread other([&] {
    for (int i = 0; i < 50; ++i) same_b = same_b && top_directions(b).V == b_ref.V;
  });
  for (int i = 0; i < 50; ++i) same_a = same_a && top_directions(a).V == a_ref.V;
  other.join();
  CHECK(same_a);
  CHECK(same_b);
}

namespace {

template <class T>
T read_value(std::ifstream& in) {
  T value{};
  in.read(reinterpret_cast<char*>(&value), sizeof value);
  return value;
}

}  // namespace

TEST_CASE("top_directions matches numpy's SVD", "[pca][reference]") {
  const std::filesystem::path dir = std::filesystem::path(WAM_BINARY_DIR) / "scratch";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "pca_reference.bin";
  const std::string command = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/pca_reference.py " +
                              file.string();
  REQUIRE(std::system(command.c_str()) == 0);
  std::ifstream in(file, std::ios::binary);
  std::string magic(8, '\0');
  in.read(magic.data(), 8);
  REQUIRE(magic == "WAMPCA01");
  const int cases = read_value<std::int32_t>(in);
  REQUIRE(cases >= 9);
  for (int c = 0; c < cases; ++c) {
    std::string name(static_cast<std::size_t>(read_value<std::int32_t>(in)), '\0');
    in.read(name.data(), static_cast<std::streamsize>(name.size()));
    const int rows = read_value<std::int32_t>(in), cols = read_value<std::int32_t>(in);
    const int k = read_value<std::int32_t>(in);
    const bool center = read_value<std::int32_t>(in) != 0;
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> d(rows, cols);
    in.read(reinterpret_cast<char*>(d.data()), static_cast<std::streamsize>(sizeof(float) * rows * cols));
    Eigen::VectorXd s(std::min(rows, cols));
    in.read(reinterpret_cast<char*>(s.data()), static_cast<std::streamsize>(sizeof(double) * s.size()));
    const double total = read_value<double>(in);
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> v(cols, k);
    in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(sizeof(double) * cols * k));
    REQUIRE(in.good());

    // Every route on every case: the one the size picks, and each forced (where it applies).
    using Route = DirectionsOptions::Route;
    for (const Route route : {Route::by_size, Route::gram, Route::covariance, Route::krylov}) {
      INFO("case " << name << ", route " << static_cast<int>(route));
      const auto got = top_directions(Eigen::MatrixXf(d), {.k = k, .center = center, .route = route});
      if (route == Route::covariance) CHECK(got.method == wam::pca::PcaMethod::covariance);
      // Krylov keeps only a certified answer: on these cases it always is.
      if (route == Route::krylov) CHECK(got.method == wam::pca::PcaMethod::krylov);
      for (int i = 0; i < k; ++i) {
        INFO("component " << i);
        CHECK(got.singular_values(i) == Approx(s(i)).epsilon(1e-6));
        CHECK(got.explained_variance_ratio(i) == Approx(s(i) * s(i) / total).epsilon(1e-6));
      }
      CHECK(orthonormality_error(got.V) < 1e-12);
      // The subspace is defined where the spectrum has a gap after component k.
      const double gap = s.size() > k ? 1.0 - s(k) / s(k - 1) : 1.0;
      if (gap > 1e-3) CHECK(principal_cosines(got.V, v).minCoeff() >= 1.0 - 1e-8);
      // Per component, wherever that singular value is isolated.
      for (int i = 0; i < k; ++i) {
        const double below = i + 1 < s.size() ? s(i + 1) : 0.0, above = i > 0 ? s(i - 1) : 2.0 * s(0);
        if (s(i) - below > 1e-3 * s(i) && above - s(i) > 1e-3 * s(i))
          CHECK(std::abs(got.V.col(i).dot(v.col(i))) >= 1.0 - 1e-8);
      }
      const double cosine = std::abs(got.V.col(0).dot(got.mean_difference)) / got.mean_difference.norm();
      CHECK(got.cos_pc1_mean_difference == Approx(cosine).epsilon(1e-12));
    }
  }
}

namespace {

// The same answer from two routes: singular values, ratios, the subspace, PC1's sign and cosine.
void check_routes_agree(const wam::pca::Directions& a, const wam::pca::Directions& b, int k) {
  for (int i = 0; i < k; ++i) {
    CHECK(a.singular_values(i) == Approx(b.singular_values(i)).epsilon(1e-9));
    CHECK(a.explained_variance_ratio(i) == Approx(b.explained_variance_ratio(i)).epsilon(1e-9));
  }
  CHECK(principal_cosines(a.V, b.V).minCoeff() >= 1.0 - 1e-10);
  CHECK(a.V.col(0).dot(b.V.col(0)) > 0.0);
  CHECK(a.cos_pc1_mean_difference == Approx(b.cos_pc1_mean_difference).epsilon(1e-9).margin(1e-7));
  CHECK(a.rank == b.rank);
}

}  // namespace

TEST_CASE("top_directions: the matrix-free route agrees with the Gram route, wide and tall", "[pca]") {
  using Route = DirectionsOptions::Route;
  static_assert(wam::pca::kKrylovRows < 700);
  // (P, D): wide above kKrylovRows, tall (more pairs than columns), and pure noise (a clustered
  // spectrum, where the certificate takes the most products).
  for (const auto [rows, cols, signal] : {std::tuple{700, 1024, 1.0}, std::tuple{900, 200, 1.0}, std::tuple{700, 512, 0.0}}) {
    Eigen::MatrixXf d = gaussian(rows, cols, 31);
    const Eigen::MatrixXf planted = gaussian(rows, 4, 32) * Eigen::Vector4f(30, 15, 8, 4).asDiagonal() * gaussian(4, cols, 33);
    d += static_cast<float>(signal) * planted;
    d.rowwise() += static_cast<float>(signal) * 2.0f * gaussian(1, cols, 34).row(0);
    const RowMatrix rm = d;
    for (const bool center : {false, true}) {
      INFO("P = " << rows << " D = " << cols << " signal " << signal << " center = " << center);
      const auto gram = top_directions(rm, {.k = 3, .center = center, .route = Route::gram});
      const auto krylov = top_directions(rm, {.k = 3, .center = center, .route = Route::krylov});
      REQUIRE(gram.method == wam::pca::PcaMethod::gram);
      REQUIRE(krylov.method == wam::pca::PcaMethod::krylov);
      check_routes_agree(krylov, gram, 3);
      const auto chosen = top_directions(rm, {.k = 3, .center = center});
      // By size: Krylov first; it keeps a planted spectrum, the explicit route (Gram for P <= D,
      // covariance for P > D) may take pure noise where the certificate would cost more.
      if (signal > 0.0) CHECK(chosen.method == wam::pca::PcaMethod::krylov);
      if (chosen.method != wam::pca::PcaMethod::krylov)
        CHECK(chosen.method == (rows > cols ? wam::pca::PcaMethod::covariance : wam::pca::PcaMethod::gram));
      check_routes_agree(chosen, gram, 3);
      // Deterministic: the same bits again, and from another thread.
      wam::pca::Directions other;
      std::thread([&] { other = top_directions(rm, {.k = 3, .center = center, .route = Route::krylov}); }).join();
      CHECK(other.V == krylov.V);
      CHECK(other.singular_values == krylov.singular_values);
    }
  }
}

TEST_CASE("top_directions: the matrix-free route on rank-deficient input", "[pca]") {
  using Route = DirectionsOptions::Route;
  // Rank 2 (and a few exact duplicates) above kKrylovRows rows: the Krylov basis runs out of
  // directions; two real directions, the third a completion, as the Gram route says.
  const Eigen::MatrixXf d = gaussian(240, 2, 41) * gaussian(2, 300, 42);
  const RowMatrix rm = d;
  for (const bool center : {false, true}) {
    const auto gram = top_directions(rm, {.k = 3, .center = center, .route = Route::gram});
    const auto krylov = top_directions(rm, {.k = 3, .center = center, .route = Route::krylov});
    CHECK(gram.rank == 2);
    CHECK(krylov.rank == gram.rank);
    CHECK(orthonormality_error(krylov.V) < 1e-12);
    for (int i = 0; i < gram.rank; ++i) CHECK(krylov.singular_values(i) == Approx(gram.singular_values(i)).epsilon(1e-9));
    CHECK(principal_cosines(krylov.V.leftCols(gram.rank), gram.V.leftCols(gram.rank)).minCoeff() >= 1.0 - 1e-10);
    CHECK(krylov.singular_values(2) == 0.0);
  }
}
