// Linear soft-margin SVM: degenerate cases with hand-derived optima (also at extreme scales),
// a differential test against libsvm (tests/reference/svm_reference.py), a perturbation test
// of optimality and the per-solve time at N = 60, d = 3.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <time.h>

#include "pca/normal_sampler.hpp"
#include "wamsep/linear_svm.hpp"
#include "svm/scaled_problem.hpp"

using wam::svm::SvmResult;
using wam::svm::train_linear_svm;

namespace {

constexpr double kC = 10.0;

Eigen::MatrixXd points(std::initializer_list<std::initializer_list<double>> rows) {
  Eigen::MatrixXd X(static_cast<Eigen::Index>(rows.size()), 3);
  int i = 0;
  for (const auto& row : rows) {
    int j = 0;
    for (double v : row) X(i, j++) = v;
    ++i;
  }
  return X;
}

Eigen::VectorXd labels(std::initializer_list<double> values) {
  Eigen::VectorXd y(static_cast<Eigen::Index>(values.size()));
  int i = 0;
  for (double v : values) y[i++] = v;
  return y;
}

bool finite(const SvmResult& r) {
  return r.w.allFinite() && std::isfinite(r.b) && std::isfinite(r.objective) &&
         std::isfinite(r.mean_hinge) && std::isfinite(r.accuracy) && std::isfinite(r.duality_gap);
}

void check_optimum(const SvmResult& r, double objective) {
  CHECK(finite(r));
  CHECK(r.converged);
  CHECK(r.objective == Approx(objective).epsilon(1e-7).margin(1e-300));
}

}  // namespace

TEST_CASE("svm: no points, one class", "[svm]") {
  const SvmResult empty = train_linear_svm(Eigen::MatrixXd(0, 3), Eigen::VectorXd(0));
  CHECK(empty.converged);
  CHECK(empty.w.size() == 3);
  CHECK(empty.w.norm() == 0.0);
  CHECK(empty.objective == 0.0);
  for (double label : {1.0, -1.0}) {
    const SvmResult r = train_linear_svm(points({{1, 2, 3}, {-4, 5, 0.5}}), labels({label, label}));
    check_optimum(r, 0.0);
    CHECK(r.w.norm() == 0.0);
    CHECK(r.b == label);
    CHECK(r.mean_hinge == 0.0);
    CHECK(r.accuracy == 1.0);
  }
}

TEST_CASE("svm: identical points", "[svm]") {
  // All points at one place: w = 0; sum of hinges n+ (1 - b)+ + n- (1 + b)+ is minimised by
  // b = +-1 towards the majority (2 C n_minority), by any b in [-1, 1] on a tie (C N).
  const Eigen::MatrixXd two = points({{0.3, -1, 2}, {0.3, -1, 2}});
  const SvmResult pair = train_linear_svm(two, labels({1, -1}));
  check_optimum(pair, 2 * kC);
  CHECK(pair.w.norm() < 1e-9);
  CHECK(std::abs(pair.b) <= 1.0 + 1e-9);
  const Eigen::MatrixXd four = points({{5, 5, 5}, {5, 5, 5}, {5, 5, 5}, {5, 5, 5}});
  const SvmResult majority = train_linear_svm(four, labels({1, 1, -1, 1}));
  check_optimum(majority, 2 * kC);
  CHECK(majority.w.norm() < 1e-9);
  CHECK(majority.b == Approx(1.0).epsilon(1e-9));
  check_optimum(train_linear_svm(four, labels({1, -1, -1, 1})), 4 * kC);
  check_optimum(train_linear_svm(1e6 * four, labels({1, -1, -1, 1})), 4 * kC);
  check_optimum(train_linear_svm(1e-6 * four, labels({-1, -1, -1, 1})), 2 * kC);
  // Opposite-label twins next to separable points: the twins cost 2C whatever (w, b) as
  // long as |w'x + b| <= 1 there, which the hard-margin solution of the rest allows.
  const Eigen::MatrixXd mixed = points({{0, 0, 0}, {0, 0, 0}, {2, 0, 0}, {-2, 0, 0}});
  const SvmResult m = train_linear_svm(mixed, labels({1, -1, 1, -1}));
  check_optimum(m, 2 * kC + 0.125);  // w = (1/2, 0, 0): 0.5 |w|^2 = 1/8
}

TEST_CASE("svm: one sample per class, duplicates, a collapsed class", "[svm]") {
  // p, q with delta = |p - q|: hard margin w = 2 (p - q) / delta^2 (objective 2 / delta^2)
  // while the multiplier 2 / delta^2 <= C, else alpha = C: objective 2C - C^2 delta^2 / 2.
  const Eigen::RowVector3d p(1.0, 0.5, -0.25), q(0.2, 0.1, 0.15);
  const double delta2 = (p - q).squaredNorm();  // 0.96 > 2 / C
  Eigen::MatrixXd X(2, 3);
  X << p, q;
  const SvmResult far = train_linear_svm(X, labels({1, -1}));
  check_optimum(far, 2.0 / delta2);
  CHECK((far.w.transpose() - 2.0 * (p - q) / delta2).norm() < 1e-7);
  CHECK(far.b == Approx(-far.w.dot((p + q).transpose()) / 2).margin(1e-7));
  CHECK(far.mean_hinge < 1e-9);
  CHECK(far.accuracy == 1.0);
  const Eigen::MatrixXd close = 0.2 * X;  // delta^2 = 0.0384 < 2 / C
  const SvmResult near = train_linear_svm(close, labels({1, -1}));
  check_optimum(near, 2 * kC - 0.5 * kC * kC * 0.04 * delta2);
  CHECK((near.w.transpose() - kC * 0.2 * (p - q)).norm() < 1e-7);
  for (double scale : {1e-6, 1e-3, 1e3, 1e6}) {  // the same formulas at extreme scales
    INFO("scale " << scale);
    const double e2 = delta2 * scale * scale;
    check_optimum(train_linear_svm(scale * X, labels({1, -1})),
                  2.0 / e2 <= kC ? 2.0 / e2 : 2 * kC - 0.5 * kC * kC * e2);
  }
  // Duplicating points splits their multipliers and leaves the optimum alone.
  Eigen::MatrixXd dup(5, 3);
  dup << p, p, p, q, q;
  check_optimum(train_linear_svm(dup, labels({1, 1, 1, -1, -1})), 2.0 / delta2);
  // Three positives at one point, negatives on and beyond the margin: w = e1, b = 0.
  const Eigen::MatrixXd collapsed =
      points({{1, 0, 0}, {1, 0, 0}, {1, 0, 0}, {-1, 0, 0}, {-2, 0, 0}, {-3, 1, 0}, {-1.5, -2, 1}});
  const SvmResult c = train_linear_svm(collapsed, labels({1, 1, 1, -1, -1, -1, -1}));
  check_optimum(c, 0.5);
  CHECK((c.w - Eigen::Vector3d(1, 0, 0)).norm() < 1e-7);
  CHECK(std::abs(c.b) < 1e-7);
  for (double scale : {1e3, 1e6}) {  // w = e1 / scale: the multipliers shrink, stay <= C
    INFO("scale " << scale);
    const SvmResult big = train_linear_svm(scale * collapsed, labels({1, 1, 1, -1, -1, -1, -1}));
    check_optimum(big, 0.5 / (scale * scale));
    CHECK((scale * big.w - Eigen::Vector3d(1, 0, 0)).norm() < 1e-7);
  }
}

TEST_CASE("svm: invalid input is reported, not thrown", "[svm]") {
  Eigen::MatrixXd X = points({{1, 2, 3}, {0, 1, 0}});
  X(1, 2) = std::numeric_limits<double>::quiet_NaN();
  const SvmResult r = train_linear_svm(X, labels({1, -1}));
  CHECK_FALSE(r.converged);
  CHECK(finite(r));
  const SvmResult mismatch = train_linear_svm(points({{1, 2, 3}}), labels({1, -1}));
  CHECK_FALSE(mismatch.converged);
  CHECK(finite(mismatch));
  wam::svm::SvmOptions none;
  none.max_iterations = 0;
  const Eigen::MatrixXd Y = points({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 1}, {2, 0, 1}});
  const SvmResult cut = train_linear_svm(Y, labels({1, -1, 1, -1, 1}), none);
  CHECK_FALSE(cut.converged);  // still at w = 0, b = 0
  CHECK(finite(cut));
  CHECK(cut.objective == Approx(5 * kC));
  CHECK(cut.duality_gap == Approx(1.0));
}

namespace {

struct Problem {
  std::string name;
  Eigen::MatrixXd X;
  Eigen::VectorXd y;
  double C = 0.0, primal = 0.0, dual = 0.0;
  bool libsvm_converged = false;
};

std::vector<Problem> read_problems(const std::string& path) {
  std::ifstream in(path);
  std::string word;
  int count = 0;
  in >> word >> count;
  std::vector<Problem> problems;
  for (int k = 0; k < count && in; ++k) {
    Problem pb;
    int N = 0, d = 0, ok = 0;
    in >> word >> pb.name >> N >> d >> pb.C >> pb.primal >> pb.dual >> ok;
    pb.libsvm_converged = ok != 0;
    pb.X.resize(N, d);
    pb.y.resize(N);
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j < d; ++j) in >> pb.X(i, j);
      in >> pb.y[i];
    }
    if (in) problems.push_back(std::move(pb));
  }
  return problems;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

TEST_CASE("svm: matches libsvm's optimum on random problems", "[svm][reference]") {
  const std::string out = std::string(WAM_BINARY_DIR) + "/svm_reference_problems.txt";
  const std::string command = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR +
                              "/tests/reference/svm_reference.py " + out;
  REQUIRE(std::system(command.c_str()) == 0);
  const std::vector<Problem> problems = read_problems(out);
  REQUIRE(problems.size() >= 150);
  double worst = -std::numeric_limits<double>::infinity(), worst_gap = 0.0;
  std::string worst_name;
  std::vector<double> seconds;
  int capped = 0;
  for (const Problem& pb : problems) {
    wam::svm::SvmOptions options;
    options.C = pb.C;
    const auto t0 = std::chrono::steady_clock::now();
    const SvmResult r = train_linear_svm(pb.X, pb.y, options);
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    const double relative = (r.objective - pb.primal) / std::max(pb.primal, 1e-300);
    INFO(pb.name << ": ours " << r.objective << " libsvm " << pb.primal << " (dual " << pb.dual
                 << ") gap " << r.duality_gap << " iterations " << r.iterations);
    CHECK(finite(r));
    CHECK(r.converged);
    CHECK(relative <= 1e-4);
    CHECK(r.objective >= pb.dual * (1 - 1e-9));  // weak duality against libsvm's alphas
    if (relative > worst) worst = relative, worst_name = pb.name;
    worst_gap = std::max(worst_gap, r.duality_gap);
    capped += !pb.libsvm_converged;
  }
  WARN(problems.size() << " problems (" << capped << " where libsvm hit its iteration cap): "
       << "worst (ours - libsvm) / libsvm = " << worst << " (" << worst_name << "), worst "
       << "duality gap " << worst_gap << ", median solve " << 1e6 * median(seconds) << " us");
}

namespace {

// Two clouds of N / 2 points, centres `separation` standard deviations apart, unit RMS.
// Draws come from the project's own sampler: std::normal_distribution differs between standard libraries.
void two_clouds(wam::NormalSampler& rng, int N, double separation, Eigen::MatrixXd& X,
                Eigen::VectorXd& y) {
  const Eigen::Vector3d shift =
      Eigen::Vector3d::NullaryExpr([&] { return rng.normal(); }).normalized();
  X.resize(N, 3);
  y.resize(N);
  for (int i = 0; i < N; ++i) {
    y[i] = i < N / 2 ? 1.0 : -1.0;
    for (int j = 0; j < 3; ++j) X(i, j) = rng.normal() * (1.0 + j) / 3.0;
    X.row(i) += 0.5 * y[i] * separation * shift.transpose();
  }
  X /= std::sqrt(X.squaredNorm() / N);
}

double objective(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const Eigen::VectorXd& w,
                 double b) {
  const Eigen::ArrayXd margins = y.array() * ((X * w).array() + b);
  return 0.5 * w.squaredNorm() + kC * (1.0 - margins).max(0.0).sum();
}

}  // namespace

TEST_CASE("svm: no perturbation of the solution lowers the objective", "[svm]") {
  wam::NormalSampler rng(11);
  for (int k = 0; k < 30; ++k) {
    Eigen::MatrixXd X;
    Eigen::VectorXd y;
    two_clouds(rng, 20 + 10 * k, 0.25 * k, X, y);
    const SvmResult r = train_linear_svm(X, y);
    REQUIRE(r.converged);
    CHECK(objective(X, y, r.w, r.b) == Approx(r.objective).epsilon(1e-12));
    double worst = 0.0;
    for (int trial = 0; trial < 300; ++trial) {
      const double size = std::pow(10.0, -1 - trial % 7);
      const Eigen::Vector3d dw = size * Eigen::Vector3d::NullaryExpr([&] { return rng.normal(); });
      const double db = size * rng.normal();
      worst = std::max(worst, (r.objective - objective(X, y, r.w + dw, r.b + db)) / r.objective);
    }
    INFO("problem " << k << ": objective " << r.objective);
    CHECK(worst <= 1e-7);
  }
}

// Speed is measured by bench/, never by a unit test; this checks convergence on many problems.
TEST_CASE("svm: converges on 2000 two-cloud problems at N = 60, d = 3", "[svm]") {
  wam::NormalSampler rng(7);
  const int problems = 2000;
  int unconverged = 0;
  double worst_gap = 0.0;
  Eigen::MatrixXd X;
  Eigen::VectorXd y;
  for (int k = 0; k < problems; ++k) {
    two_clouds(rng, 60, 4.0 * (k % 9) / 8.0, X, y);
    const SvmResult r = train_linear_svm(X, y);
    unconverged += !r.converged;
    worst_gap = std::max(worst_gap, r.duality_gap);
  }
  CHECK(unconverged == 0);
  CHECK(worst_gap <= 1e-7);
}

// The CLI accepts C up to kMaxExactC: there the solver still certifies its optimum, which on
// separable points is the hard margin's (C no longer matters) and elsewhere as good as at 1e12.
// Beyond it (1e307 and up crashed in the C continuation) the result is finite, and converged only
// with a finite certificate.
TEST_CASE("svm: exact at the largest accepted C, finite and honest beyond", "[svm]") {
  wam::NormalSampler rng(13);
  Eigen::MatrixXd X;
  Eigen::VectorXd y;
  for (int k = 0; k < 40; ++k) {
    two_clouds(rng, 60, 4.0 * (k % 9) / 8.0 + (k % 2 == 0 ? 6.0 : 0.0), X, y);
    INFO("problem " << k);
    wam::svm::SvmOptions at_bound, below;
    at_bound.C = wam::svm::kMaxExactC;
    below.C = 1e12;
    const SvmResult r = train_linear_svm(X, y, at_bound), s = train_linear_svm(X, y, below);
    REQUIRE(finite(r));
    CHECK(r.converged);
    CHECK(r.duality_gap <= 1e-7);
    CHECK(s.converged);
    CHECK(r.mean_hinge == Approx(s.mean_hinge).margin(1e-9));
    if (s.mean_hinge == 0.0) CHECK(r.objective == Approx(s.objective).epsilon(1e-7));  // hard margin
    if (k >= 2) continue;  // the continuation path up to 1e308 costs about a second a problem
    for (double huge : {1e307, std::numeric_limits<double>::max()}) {
      wam::svm::SvmOptions options;
      options.C = huge;
      const SvmResult h = train_linear_svm(X, y, options);
      INFO("C = " << huge << ": objective " << h.objective << " gap " << h.duality_gap);
      CHECK(finite(h));
      if (h.converged) CHECK(h.duality_gap <= options.tolerance);
    }
  }
}

// solve_scaled's fast path for n <= 4 (svm/small_solver.cpp) against its general path, on the
// problems the permutation null solves most: random labels (many points inside the margin), and
// two-cloud problems. Both must certify; their objectives agree within the certificate's
// tolerance, and the fast path's certificate checks out independently (alpha in the box,
// y' alpha = 0, P(theta) - D(alpha) within tolerance by kkt_polish.cpp's P and D).
TEST_CASE("svm: the small-problem fast path agrees with the general path", "[svm]") {
  using namespace wam::svm::detail;
  wam::NormalSampler rng(17);
  const double tolerance = 1e-7;
  for (int k = 0; k < 400; ++k) {
    const int N = 10 + (k * 37) % 191, d = 1 + k % 3;
    ScaledProblem pb;
    pb.c = k % 5 == 0 ? 1e3 : kC;
    pb.positives = N / 2 + k % 3;
    pb.Z.resize(N, d + 1);
    const double separation = k % 4 == 0 ? 0.5 * (k % 9) : 0.0;
    for (int i = 0; i < N; ++i) {
      const double y = i < pb.positives ? 1.0 : -1.0;
      for (int j = 0; j < d; ++j) pb.Z(i, j) = y * rng.normal() + (j == 0 ? 0.5 * separation : 0.0);
      pb.Z(i, d) = y;
    }
    pb.Z.leftCols(d) /= std::sqrt(pb.Z.leftCols(d).squaredNorm() / N);
    INFO("problem " << k << ": N " << N << " d " << d << " c " << pb.c);
    ScaledSolution fast;
    REQUIRE(solve_small(pb, tolerance, 200000, fast));
    const ScaledSolution general = solve_scaled(pb, tolerance, 200000, false);
    REQUIRE(general.primal - general.dual <= tolerance * general.primal);
    CHECK(std::abs(fast.primal - general.primal) <= tolerance * general.primal);
    const Eigen::VectorXd margins = pb.Z * fast.theta;
    CHECK(primal_objective(pb, fast.theta, margins) == Approx(fast.primal).epsilon(1e-12));
    Eigen::VectorXd alpha = fast.alpha;
    CHECK(alpha.minCoeff() >= 0.0);
    CHECK(alpha.maxCoeff() <= pb.c);
    CHECK(std::abs(pb.Z.col(d).dot(alpha)) <= 1e-9 * std::max(1.0, alpha.sum()));
    const double dual = project_and_dual(pb, alpha);
    CHECK(dual == Approx(fast.dual).epsilon(1e-9));
    CHECK(fast.primal - dual <= tolerance * fast.primal);
  }
}

// The metric at rollout-sized sets: every pass of the solver over the points is linear in N
// (smoothed_cg / small_solver: margins, gradients, line searches), and the number of iterations
// stays bounded as N grows (measured: bench/scaling.py and the README's "Scaling" section); the
// duality gap still certifies each answer, and the fast path agrees with the general one.
TEST_CASE("svm: large N is certified, with an iteration count that does not grow with N", "[svm]") {
  using namespace wam::svm::detail;
  wam::NormalSampler rng(23);
  std::map<int, int> most_iterations;
  for (const int N : {100, 300, 1000, 3000}) {
    for (int k = 0; k < 12; ++k) {
      Eigen::MatrixXd X;
      Eigen::VectorXd y;
      two_clouds(rng, N, 4.0 * (k % 6) / 5.0, X, y);
      INFO("N " << N << " problem " << k);
      const SvmResult r = train_linear_svm(X, y);
      CHECK(r.converged);
      CHECK(r.duality_gap <= 1e-7);
      most_iterations[N] = std::max(most_iterations[N], r.iterations);
      if (k % 4 == 0) {  // against the general path on the same rescaled problem
        ScaledProblem pb;
        pb.c = kC;
        pb.positives = static_cast<int>((y.array() > 0).count());
        pb.Z.resize(N, 4);
        const Eigen::RowVectorXd centre = X.colwise().mean();
        const double s = std::sqrt((X.rowwise() - centre).squaredNorm() / N);
        for (int i = 0, pos = 0, neg = pb.positives; i < N; ++i) {
          const int row = y[i] > 0 ? pos++ : neg++;
          pb.Z.row(row).head(3) = y[i] * (X.row(i) - centre) / s;
          pb.Z(row, 3) = y[i];
        }
        pb.c = kC * s * s;
        ScaledSolution fast;
        REQUIRE(solve_small(pb, 1e-7, 200000, fast));
        const ScaledSolution general = solve_scaled(pb, 1e-7, 200000, false);
        CHECK(std::abs(fast.primal - general.primal) <= 1e-7 * general.primal);
      }
    }
  }
  for (const auto& [N, iterations] : most_iterations) INFO("N = " << N << ": at most " << iterations << " iterations");
  CHECK(most_iterations[3000] <= 2 * most_iterations[100] + 20);
  CHECK(most_iterations[3000] <= 250);
}
