#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "pca/normal_sampler.hpp"
#include "wamsep/randomized_svd.hpp"

using wam::pca::MatrixRowBlockSource;
using wam::pca::randomized_svd;
using wam::pca::RandomizedSvdOptions;
using wam::pca::RowMajorMatrixXf;

namespace {

// G diag(sigma) H: G Gaussian / sqrt(rows) (near-orthonormal columns), H three Householder
// reflections, so the spectrum is close to sigma and the singular vectors are dense.
RowMajorMatrixXf planted(Eigen::Index rows, const Eigen::VectorXd& sigma, std::uint64_t seed) {
  const Eigen::Index cols = sigma.size();
  wam::NormalSampler sampler(seed);
  Eigen::MatrixXd a(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) a(i, j) = sampler.normal() / std::sqrt(double(rows)) * sigma(j);
  for (int reflection = 0; reflection < 3; ++reflection) {
    Eigen::VectorXd v(cols);
    for (auto& x : v) x = sampler.normal();
    v.normalize();
    a -= 2.0 * (a * v) * v.transpose();
  }
  return a.cast<float>();
}

struct Exact {
  Eigen::VectorXd singular_values;
  Eigen::MatrixXd V;
  double total = 0.0;
};

Exact exact_svd(const RowMajorMatrixXf& a, Eigen::Index k) {
  const Eigen::MatrixXd x = a.cast<double>();
  Eigen::BDCSVD<Eigen::MatrixXd> svd(x, Eigen::ComputeThinV);
  return {svd.singularValues().head(k), svd.matrixV().leftCols(k), x.squaredNorm()};
}

double max_relative_error(const Eigen::VectorXd& got, const Eigen::VectorXd& exact) {
  return ((got - exact).array().abs() / exact.array()).maxCoeff();
}

// Mean of cos^2 of the principal angles between two orthonormal bases of equal width.
double mean_squared_cosine(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return Eigen::JacobiSVD<Eigen::MatrixXd>(a.transpose() * b).singularValues().array().square().mean();
}

double orthonormality_error(const Eigen::MatrixXd& v) {
  return (v.transpose() * v - Eigen::MatrixXd::Identity(v.cols(), v.cols())).cwiseAbs().maxCoeff();
}

void check_accuracy(const wam::pca::RandomizedSvdResult& got, const Exact& exact) {
  const double error = max_relative_error(got.singular_values, exact.singular_values);
  const double cos2 = mean_squared_cosine(got.V, exact.V);
  INFO("max relative error of the top-k singular values " << error << ", mean cos^2 " << cos2);
  CHECK(error <= 1e-3);
  CHECK(cos2 >= 0.99);
  CHECK(got.total_squared_norm == Approx(exact.total).epsilon(1e-9));
  CHECK(orthonormality_error(got.V) < 1e-10);
}

template <class T>
T read_value(std::ifstream& in) {
  T value{};
  in.read(reinterpret_cast<char*>(&value), sizeof value);
  return value;
}

Eigen::VectorXd exponential_spectrum(Eigen::Index size) {
  return Eigen::VectorXd::LinSpaced(size, 0.0, double(size - 1)).unaryExpr([](double i) { return std::exp(-i / 20.0); });
}

}  // namespace

TEST_CASE("randomized_svd matches numpy on a harmonic spectrum at the defaults", "[rsvd][reference]") {
  const std::filesystem::path dir = std::filesystem::path(WAM_BINARY_DIR) / "scratch";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "rsvd_reference.bin";
  const std::string command = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/rsvd_reference.py " +
                              file.string();
  REQUIRE(std::system(command.c_str()) == 0);
  std::ifstream in(file, std::ios::binary);
  std::string magic(8, '\0');
  in.read(magic.data(), 8);
  REQUIRE(magic == "WAMRSVD1");
  const int cases = read_value<std::int32_t>(in);
  REQUIRE(cases >= 1);
  for (int c = 0; c < cases; ++c) {
    std::string name(static_cast<std::size_t>(read_value<std::int32_t>(in)), '\0');
    in.read(name.data(), static_cast<std::streamsize>(name.size()));
    const int rows = read_value<std::int32_t>(in), cols = read_value<std::int32_t>(in), k = read_value<std::int32_t>(in);
    RowMajorMatrixXf a(rows, cols);
    in.read(reinterpret_cast<char*>(a.data()), static_cast<std::streamsize>(sizeof(float) * rows * cols));
    Exact exact;
    exact.singular_values.resize(k);
    in.read(reinterpret_cast<char*>(exact.singular_values.data()), static_cast<std::streamsize>(sizeof(double) * k));
    exact.total = read_value<double>(in);
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> v(cols, k);
    in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(sizeof(double) * cols * k));
    exact.V = v;
    REQUIRE(in.good());

    INFO("case " << name);
    const auto got = randomized_svd(MatrixRowBlockSource(a, 1000), {.k = k});
    CHECK(got.rows == rows);
    CHECK(got.passes == 4);
    check_accuracy(got, exact);
  }
}

TEST_CASE("randomized_svd matches an exact SVD on an exponential spectrum", "[rsvd]") {
  const RowMajorMatrixXf a = planted(5000, exponential_spectrum(512), 1);
  const auto got = randomized_svd(MatrixRowBlockSource(a), {.k = 64});
  check_accuracy(got, exact_svd(a, 64));
}

TEST_CASE("randomized_svd does not depend on threads or block size", "[rsvd]") {
  const Eigen::VectorXd harmonic = Eigen::VectorXd::LinSpaced(512, 1.0, 512.0).cwiseInverse();
  const RowMajorMatrixXf a = planted(5000, harmonic, 2);
  const auto reference = randomized_svd(MatrixRowBlockSource(a, 4096), {.k = 64, .threads = 1});
  for (const Eigen::Index block_rows : {Eigen::Index{100}, Eigen::Index{777}, Eigen::Index{4096}}) {
    const auto single = randomized_svd(MatrixRowBlockSource(a, block_rows), {.k = 64, .threads = 1});
    for (const int threads : {2, 4}) {
      INFO("block rows " << block_rows << ", threads " << threads);
      const auto got = randomized_svd(MatrixRowBlockSource(a, block_rows), {.k = 64, .threads = threads});
      CHECK(got.V == single.V);  // bitwise
      CHECK(got.singular_values == single.singular_values);
      CHECK(got.total_squared_norm == single.total_squared_norm);
    }
    INFO("block rows " << block_rows);
    CHECK(max_relative_error(single.singular_values, reference.singular_values) <= 1e-6);
    CHECK(mean_squared_cosine(single.V, reference.V) >= 1.0 - 1e-6);
    CHECK(single.total_squared_norm == Approx(reference.total_squared_norm).epsilon(1e-12));
  }
}

TEST_CASE("randomized_svd on low rank, narrow and degenerate matrices", "[rsvd]") {
  SECTION("rank below k: the exact part is recovered, the rest is orthonormal filler") {
    Eigen::VectorXd sigma = Eigen::VectorXd::Zero(128);
    sigma.head(10) = Eigen::VectorXd::LinSpaced(10, 10.0, 1.0);
    const RowMajorMatrixXf a = planted(2000, sigma, 3);
    const auto got = randomized_svd(MatrixRowBlockSource(a, 300), {.k = 16});
    const Exact exact = exact_svd(a, 16);
    CHECK(max_relative_error(got.singular_values.head(10), exact.singular_values.head(10)) <= 1e-5);
    CHECK(got.singular_values.tail(6).maxCoeff() <= 1e-3 * got.singular_values(0));
    CHECK(mean_squared_cosine(got.V.leftCols(10), exact.V.leftCols(10)) >= 1.0 - 1e-8);
    CHECK(orthonormality_error(got.V) < 1e-10);
  }
  SECTION("k + p >= columns: one pass spans everything and is exact") {
    const RowMajorMatrixXf a = planted(700, Eigen::VectorXd::LinSpaced(20, 20.0, 1.0), 4);
    const auto got = randomized_svd(MatrixRowBlockSource(a, 64), {.k = 12});  // k + p = 22 > 20
    CHECK(got.passes == 1);
    const Exact exact = exact_svd(a, 12);
    CHECK(max_relative_error(got.singular_values, exact.singular_values) <= 1e-5);
    CHECK(mean_squared_cosine(got.V, exact.V) >= 1.0 - 1e-8);
    CHECK(orthonormality_error(got.V) < 1e-10);
  }
  SECTION("the zero matrix and an empty one give zeros and an orthonormal basis") {
    for (const Eigen::Index rows : {Eigen::Index{50}, Eigen::Index{0}}) {
      const RowMajorMatrixXf a = RowMajorMatrixXf::Zero(rows, 40);
      const auto got = randomized_svd(MatrixRowBlockSource(a, 16), {.k = 5, .oversampling = 5, .threads = 2});
      CHECK(got.rows == rows);
      CHECK(got.singular_values.isZero());
      CHECK(got.total_squared_norm == 0.0);
      CHECK(got.V.allFinite());
      CHECK(orthonormality_error(got.V) < 1e-10);
    }
  }
  SECTION("explicit power iterations set the number of passes") {
    const RowMajorMatrixXf a = planted(1000, exponential_spectrum(200), 5);
    for (const int q : {0, 1, 5}) {
      const auto got = randomized_svd(MatrixRowBlockSource(a), {.k = 10, .power_iterations = q});
      CHECK(got.passes == q + 1);
      CHECK(orthonormality_error(got.V) < 1e-10);
    }
  }
}

namespace {

// A source whose blocks disagree with its declared shape.
class InconsistentSource final : public wam::pca::RowBlockSource {
 public:
  InconsistentSource(Eigen::Index declared_rows, Eigen::Index block_cols) : declared_rows_(declared_rows), block_(4, block_cols) {
    block_.setOnes();
  }
  Eigen::Index rows() const override { return declared_rows_; }
  Eigen::Index cols() const override { return 6; }
  void for_each_block(const BlockVisitor& visit) const override {
    visit(block_);
    visit(block_);
  }

 private:
  Eigen::Index declared_rows_;
  RowMajorMatrixXf block_;
};

}  // namespace

TEST_CASE("randomized_svd rejects sources that break their contract", "[rsvd]") {
  for (const int threads : {1, 2}) {
    CHECK_THROWS_AS(randomized_svd(InconsistentSource(8, 5), {.k = 2, .threads = threads}), std::invalid_argument);
    CHECK_THROWS_AS(randomized_svd(InconsistentSource(9, 6), {.k = 2, .threads = threads}), std::runtime_error);
    CHECK_NOTHROW(randomized_svd(InconsistentSource(8, 6), {.k = 2, .threads = threads}));
  }
}

namespace {

// Blocks of an in-memory matrix whose next block is "prepared" (copied into a second buffer) by
// whoever the consumer lets run prepare_next; optionally the preparation of one block fails.
class PrefetchingSource final : public wam::pca::RowBlockSource {
 public:
  PrefetchingSource(const RowMajorMatrixXf& a, Eigen::Index block_rows, Eigen::Index failing_block = -1)
      : a_(a), block_rows_(block_rows), failing_block_(failing_block) {}
  Eigen::Index rows() const override { return a_.rows(); }
  Eigen::Index cols() const override { return a_.cols(); }
  void for_each_block(const BlockVisitor& visit) const override {
    for_each_block_with_prefetch([&](const auto& block, const auto& prepare_next) {
      visit(block);
      if (prepare_next) prepare_next();
    });
  }
  void for_each_block_with_prefetch(const PrefetchVisitor& visit) const override {
    const Eigen::Index blocks = (a_.rows() + block_rows_ - 1) / block_rows_;
    RowMajorMatrixXf current = block(0), next;
    for (Eigen::Index b = 0; b < blocks; ++b) {
      bool prepared = false;
      std::function<void()> prepare_next;
      if (b + 1 < blocks) prepare_next = [&, b] {
          if (prepared) throw std::logic_error("prepare_next called twice");
          prepared = true;
          if (b + 1 == failing_block_) throw std::runtime_error("block unreadable");
          next = block(b + 1);
        };
      visit(current, prepare_next);
      if (prepare_next && !prepared) prepare_next();
      ++visited_blocks;
      current.swap(next);
    }
  }
  mutable int visited_blocks = 0;

 private:
  RowMajorMatrixXf block(Eigen::Index b) const {
    return a_.middleRows(b * block_rows_, std::min(block_rows_, a_.rows() - b * block_rows_));
  }
  const RowMajorMatrixXf& a_;
  Eigen::Index block_rows_, failing_block_;
};

}  // namespace

TEST_CASE("randomized_svd lets its threads prepare the next block: same result and its errors passed on",
          "[rsvd]") {
  const RowMajorMatrixXf a = planted(300, Eigen::VectorXd::LinSpaced(40, 40.0, 1.0), 7);
  const auto reference = randomized_svd(MatrixRowBlockSource(a, 64), {.k = 5, .threads = 1});
  for (const int threads : {1, 2, 3}) {
    const PrefetchingSource source(a, 64);
    const auto got = randomized_svd(source, {.k = 5, .threads = threads});
    CHECK(source.visited_blocks == 5 * got.passes);
    CHECK(got.singular_values == reference.singular_values);  // bitwise: the same blocks in the same order
    CHECK(got.V == reference.V);
    CHECK_THROWS_WITH(randomized_svd(PrefetchingSource(a, 64, 3), {.k = 5, .threads = threads}), "block unreadable");
  }
}

TEST_CASE("randomized_svd rejects bad arguments", "[rsvd]") {
  const RowMajorMatrixXf a = RowMajorMatrixXf::Ones(10, 6);
  const MatrixRowBlockSource source(a);
  CHECK_THROWS_AS(randomized_svd(source, {.k = 0}), std::invalid_argument);
  CHECK_THROWS_AS(randomized_svd(source, {.k = 7}), std::invalid_argument);
  CHECK_THROWS_AS(randomized_svd(source, {.k = 2, .oversampling = -1}), std::invalid_argument);
  CHECK_THROWS_AS(randomized_svd(source, {.k = 2, .power_iterations = -2}), std::invalid_argument);
  CHECK_THROWS_AS(randomized_svd(source, {.k = 2, .threads = 0}), std::invalid_argument);
}
