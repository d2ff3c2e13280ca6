#include "analysis/chance_level.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "analysis/point_scaling.hpp"
#include "analysis/significance.hpp"
#include "wamsep/top_directions.hpp"
#include "pca/top_eigenpairs.hpp"
#include "wamsep/linear_svm.hpp"

namespace wam::analysis {

const char* null_kind_name(NullKind kind) { return kind == NullKind::sign_flip ? "sign-flip" : "label-permutation"; }

bool RowPoints::paired() const {
  std::vector<char> used(rows.size(), 0);
  for (const auto& [a, b] : pairs) {
    if (used[static_cast<std::size_t>(a)] || used[static_cast<std::size_t>(b)]) return false;
    used[static_cast<std::size_t>(a)] = used[static_cast<std::size_t>(b)] = 1;
  }
  return true;
}

double RowPoints::noise_floor(const std::vector<std::pair<int, int>>& of) const {
  double total = 0;
  for (const auto& [a, b] : of) total += squared_norms[static_cast<std::size_t>(a)] + squared_norms[static_cast<std::size_t>(b)];
  return 0x1p-23 * std::sqrt(total);
}

Relabelling relabel(const RowPoints& row, NullKind kind, RandomStream& random) {
  Relabelling out{row.labels, {}};
  if (kind == NullKind::sign_flip) {
    out.pairs = row.pairs;
    for (auto& [a, b] : out.pairs)
      if (random.coin()) {
        std::swap(a, b);
        out.labels[static_cast<std::size_t>(a)] = 1;
        out.labels[static_cast<std::size_t>(b)] = -1;
      }
    return out;
  }
  for (const auto& set : row.sets) {
    std::vector<int> pool(set.pos);
    pool.insert(pool.end(), set.neg.begin(), set.neg.end());
    random.shuffle(pool);
    std::vector<int> pos(pool.begin(), pool.begin() + static_cast<std::ptrdiff_t>(set.pos.size()));
    std::vector<int> neg(pool.begin() + static_cast<std::ptrdiff_t>(set.pos.size()), pool.end());
    std::sort(pos.begin(), pos.end());
    std::sort(neg.begin(), neg.end());
    for (int i : pos) out.labels[static_cast<std::size_t>(i)] = 1;
    for (int i : neg) out.labels[static_cast<std::size_t>(i)] = -1;
    for (const auto& [p, n] : set.pairs) out.pairs.emplace_back(pos[static_cast<std::size_t>(p)], neg[static_cast<std::size_t>(n)]);
  }
  return out;
}

namespace {

Eigen::VectorXd label_vector(const std::vector<std::int8_t>& labels) {
  Eigen::VectorXd y(static_cast<Eigen::Index>(labels.size()));
  for (std::size_t i = 0; i < labels.size(); ++i) y[static_cast<Eigen::Index>(i)] = labels[i];
  return y;
}

// K = X X' of the row's points, in double (products of floats are exact in double).
Eigen::MatrixXd point_gram(const RowPoints& row) {
  const auto n = static_cast<Eigen::Index>(row.rows.size());
  Eigen::MatrixXd x(n, row.dim);
  for (Eigen::Index i = 0; i < n; ++i) x.row(i) = Eigen::Map<const Eigen::RowVectorXf>(row.rows[static_cast<std::size_t>(i)], row.dim).cast<double>();
  Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(n, n);
  gram.selfadjointView<Eigen::Lower>().rankUpdate(x);
  return gram.selfadjointView<Eigen::Lower>();
}

// The whole metric (PCA of the d_k, projection, scaling, SVM) on a relabelled row, from the Gram
// matrix of its points: with d_k = x_a - x_b, G = [d_i . d_j] and M = [x_p . d_k] are sums of
// entries of K, the principal directions are V = D' U / sigma, so the projections are M U / sigma.
double metric_from_gram(const RowPoints& row, const Eigen::MatrixXd& K, const Relabelling& relabelled,
                        const MetricOptions& options) {
  const auto& pairs = relabelled.pairs;
  const auto P = static_cast<Eigen::Index>(pairs.size()), n = K.rows();
  Eigen::MatrixXd G(P, P), M(n, P);
  for (Eigen::Index k = 0; k < P; ++k) {
    const auto [a, b] = pairs[static_cast<std::size_t>(k)];
    M.col(k) = K.col(a) - K.col(b);
  }
  for (Eigen::Index k = 0; k < P; ++k) {
    const auto [a, b] = pairs[static_cast<std::size_t>(k)];
    G.row(k) = M.row(a) - M.row(b);
  }
  if (options.pca.center) {
    const Eigen::VectorXd row_mean = G.rowwise().mean();
    const double grand = row_mean.mean();
    G = (G.colwise() - row_mean).rowwise() - row_mean.transpose();
    G.array() += grand;
    M = M.colwise() - M.rowwise().mean();
  }
  const double total = G.trace();
  const double floor = row.noise_floor(pairs);
  const double tolerance =
      std::max(8.0 * static_cast<double>(P) * std::numeric_limits<double>::epsilon() * total, floor * floor);
  const Eigen::Index k = std::min<Eigen::Index>(options.pca.k, std::min<Eigen::Index>(P, row.dim));
  const pca::TopEigenpairs top = pca::top_eigenpairs(G, k, tolerance);
  Eigen::Index rank = 0;
  while (total > 0.0 && rank < top.values.size() && top.values(rank) > tolerance) ++rank;
  Eigen::MatrixXd points =
      M * top.vectors.leftCols(rank) * top.values.head(rank).cwiseSqrt().cwiseInverse().asDiagonal();
  apply_point_transform(fit_point_transform(points, options.scaling), points);
  return svm::train_linear_svm(points, label_vector(relabelled.labels), options.svm).mean_hinge;
}

// The stream of the CV folds: an index no permutation uses.
constexpr std::uint64_t kFoldStream = ~std::uint64_t{0};

}  // namespace

void fill_chance_level(const RowPoints& row, const Eigen::MatrixXd& scaled_points, const MetricOptions& options,
                       std::uint64_t set_key, MetricResult& result) {
  const int K = options.chance.permutations;
  if (K <= 0) return;
  result.null_kind = row.paired() ? NullKind::sign_flip : NullKind::label_permutation;
  // A sign flip leaves sum d_k d_k' and so the uncentred principal subspace unchanged (up to the
  // sign of each direction, which neither the scaling nor the SVM sees): only the labels change.
  const bool same_points = result.null_kind == NullKind::sign_flip && !options.pca.center;
  Eigen::MatrixXd gram;
  if (!same_points) gram = point_gram(row);
  result.null_hinge.resize(static_cast<std::size_t>(K));
  if (options.chance.keep_null_labels) result.null_labels.reserve(static_cast<std::size_t>(K) * row.labels.size());
  for (int j = 0; j < K; ++j) {
    RandomStream random(options.chance.seed, set_key, static_cast<std::uint64_t>(j));
    const Relabelling relabelled = relabel(row, result.null_kind, random);
    result.null_hinge[static_cast<std::size_t>(j)] =
        same_points ? svm::train_linear_svm(scaled_points, label_vector(relabelled.labels), options.svm).mean_hinge
                    : metric_from_gram(row, gram, relabelled, options);
    if (options.chance.keep_null_labels)
      result.null_labels.insert(result.null_labels.end(), relabelled.labels.begin(), relabelled.labels.end());
  }
  result.null_median = quantile(result.null_hinge, 0.5);
  result.null_q05 = quantile(result.null_hinge, 0.05);
  result.p_value = permutation_p_value(result.null_hinge, result.svm.mean_hinge);
}

namespace {

// Fold of every point: pairs (paired rows) or each set's samples per side (other rows) are
// shuffled and dealt to the folds in turn; both members of a pair share its fold.
std::vector<std::int8_t> assign_folds(const RowPoints& row, int folds, RandomStream& random) {
  std::vector<std::int8_t> fold(row.rows.size(), -1);
  const auto deal = [&](std::vector<int> items, const auto& assign) {
    random.shuffle(items);
    for (std::size_t q = 0; q < items.size(); ++q) assign(items[q], static_cast<std::int8_t>(q % static_cast<std::size_t>(folds)));
  };
  if (row.paired()) {
    const auto& pairs = row.pairs;
    std::vector<int> order(pairs.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
    deal(order, [&](int k, std::int8_t f) {
      fold[static_cast<std::size_t>(pairs[static_cast<std::size_t>(k)].first)] = f;
      fold[static_cast<std::size_t>(pairs[static_cast<std::size_t>(k)].second)] = f;
    });
  }
  const auto unassigned = [&](const std::vector<int>& side) {
    std::vector<int> out;
    for (int i : side)
      if (fold[static_cast<std::size_t>(i)] < 0) out.push_back(i);
    return out;
  };
  for (const auto& set : row.sets) {
    deal(unassigned(set.pos), [&](int i, std::int8_t f) { fold[static_cast<std::size_t>(i)] = f; });
    deal(unassigned(set.neg), [&](int i, std::int8_t f) { fold[static_cast<std::size_t>(i)] = f; });
  }
  return fold;
}

}  // namespace

void fill_held_out_loss(const RowPoints& row, const pca::FloatRowTable& differences, const MetricOptions& options,
                        std::uint64_t set_key, MetricResult& result) {
  const auto& pairs = row.pairs;
  if (options.chance.cv_folds <= 0 || pairs.size() < 2) return;
  const int folds = std::min<int>(options.chance.cv_folds, static_cast<int>(pairs.size()));
  RandomStream random(options.chance.seed, set_key, kFoldStream);
  result.cv_fold = assign_folds(row, folds, random);
  const auto n = static_cast<Eigen::Index>(row.rows.size());
  double hinge = 0, correct = 0, tested = 0;
  for (int f = 0; f < folds; ++f) {
    pca::FloatRowTable training{{}, differences.cols};
    std::vector<std::pair<int, int>> training_pairs;
    for (std::size_t k = 0; k < pairs.size(); ++k)
      if (result.cv_fold[static_cast<std::size_t>(pairs[k].first)] != f && result.cv_fold[static_cast<std::size_t>(pairs[k].second)] != f) {
        training.rows.push_back(differences.rows[k]);
        training_pairs.push_back(pairs[k]);
      }
    std::vector<int> train_points, test_points;
    for (Eigen::Index i = 0; i < n; ++i) (result.cv_fold[static_cast<std::size_t>(i)] == f ? test_points : train_points).push_back(static_cast<int>(i));
    if (training.rows.empty() || test_points.empty()) continue;
    pca::DirectionsOptions pca_options = options.pca;
    pca_options.k = static_cast<int>(std::min<std::int64_t>(pca_options.k, row.dim));
    pca_options.noise_floor = row.noise_floor(training_pairs);
    const pca::Directions directions = pca::top_directions(training, pca_options);
    const Eigen::MatrixXd V = directions.V.leftCols(directions.rank);
    Eigen::MatrixXd points(n, V.cols());
    for (Eigen::Index i = 0; i < n; ++i)
      points.row(i) = Eigen::Map<const Eigen::RowVectorXf>(row.rows[static_cast<std::size_t>(i)], row.dim).cast<double>() * V;
    apply_point_transform(fit_point_transform(points, options.scaling, train_points), points);
    Eigen::MatrixXd x(static_cast<Eigen::Index>(train_points.size()), V.cols());
    Eigen::VectorXd y(x.rows());
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      x.row(i) = points.row(train_points[static_cast<std::size_t>(i)]);
      y[i] = row.labels[static_cast<std::size_t>(train_points[static_cast<std::size_t>(i)])];
    }
    const svm::SvmResult fit = svm::train_linear_svm(x, y, options.svm);
    for (int i : test_points) {
      const double margin = row.labels[static_cast<std::size_t>(i)] * (points.row(i).dot(fit.w) + fit.b);
      hinge += std::max(0.0, 1.0 - margin);
      correct += margin > 0.0 ? 1.0 : 0.0;
      tested += 1.0;
    }
  }
  if (tested == 0) return;
  result.cv_hinge = hinge / tested;
  result.cv_accuracy = correct / tested;
}

}  // namespace wam::analysis
