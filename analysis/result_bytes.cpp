#include "analysis/result_bytes.hpp"

namespace wam::analysis {

void write_metric_result(ByteWriter& out, const MetricResult& r) {
  out.matrix(r.svm.w);
  out.value(r.svm.b);
  out.value(r.svm.objective);
  out.value(r.svm.mean_hinge);
  out.value(r.svm.accuracy);
  out.value(r.svm.duality_gap);
  out.value(r.svm.iterations);
  out.value(r.svm.converged);
  out.matrix(r.explained_variance_ratio);
  out.value(r.cos_pc1_mean_difference);
  out.value(r.scale);
  out.value(r.pca_rank);
  out.value(r.components);
  out.value(r.pca_method);
  out.value(r.pca_gap);
  out.value(r.pca_gap_flat);
  out.value(r.n_pairs);
  out.value(r.n_pos);
  out.value(r.n_neg);
  out.matrix(r.points);
  out.vector(r.labels);
  out.value(r.null_kind);
  out.vector(r.null_hinge);
  out.value(r.null_median);
  out.value(r.null_q05);
  out.value(r.p_value);
  out.vector(r.null_labels);
  out.value(r.cv_hinge);
  out.value(r.cv_accuracy);
  out.vector(r.cv_fold);
  const auto& c = r.contrast;
  out.value(c.mean_norm);
  out.value(c.observed.consistency);
  out.value(c.observed.effect_size);
  out.value(c.observed.shift_to_spread);
  out.value(c.p_consistency);
  out.value(c.p_effect_size);
  out.value(c.p_shift_to_spread);
  out.value(c.scheme);
  out.value(c.flips);
  out.matrix(c.mean);
  out.text(c.note);
  out.value(static_cast<std::int64_t>(r.transfers.size()));
  for (const auto& t : r.transfers) {
    out.value(t.cosine);
    out.value(t.norm_ratio);
    out.value(t.gamma);
    out.value(t.residual);
    out.value(t.residual_unit);
    out.value(t.p_cosine);
    out.value(t.scheme);
    out.value(t.flips);
    out.text(t.note);
  }
}

MetricResult read_metric_result(ByteReader& in) {
  MetricResult r;
  r.svm.w = in.matrix<Eigen::VectorXd>();
  r.svm.b = in.value<double>();
  r.svm.objective = in.value<double>();
  r.svm.mean_hinge = in.value<double>();
  r.svm.accuracy = in.value<double>();
  r.svm.duality_gap = in.value<double>();
  r.svm.iterations = in.value<int>();
  r.svm.converged = in.value<bool>();
  r.explained_variance_ratio = in.matrix<Eigen::VectorXd>();
  r.cos_pc1_mean_difference = in.value<double>();
  r.scale = in.value<double>();
  r.pca_rank = in.value<int>();
  r.components = in.value<int>();
  r.pca_method = in.value<pca::PcaMethod>();
  r.pca_gap = in.value<double>();
  r.pca_gap_flat = in.value<bool>();
  r.n_pairs = in.value<std::int64_t>();
  r.n_pos = in.value<std::int64_t>();
  r.n_neg = in.value<std::int64_t>();
  r.points = in.matrix<Eigen::MatrixXf>();
  r.labels = in.vector<std::int8_t>();
  r.null_kind = in.value<NullKind>();
  r.null_hinge = in.vector<double>();
  r.null_median = in.value<double>();
  r.null_q05 = in.value<double>();
  r.p_value = in.value<double>();
  r.null_labels = in.vector<std::int8_t>();
  r.cv_hinge = in.value<double>();
  r.cv_accuracy = in.value<double>();
  r.cv_fold = in.vector<std::int8_t>();
  auto& c = r.contrast;
  c.mean_norm = in.value<double>();
  c.observed.consistency = in.value<double>();
  c.observed.effect_size = in.value<double>();
  c.observed.shift_to_spread = in.value<double>();
  c.p_consistency = in.value<double>();
  c.p_effect_size = in.value<double>();
  c.p_shift_to_spread = in.value<double>();
  c.scheme = in.value<FlipScheme>();
  c.flips = in.value<std::int64_t>();
  c.mean = in.matrix<Eigen::VectorXf>();
  c.note = in.text();
  r.transfers.resize(static_cast<std::size_t>(in.value<std::int64_t>()));
  for (auto& t : r.transfers) {
    t.cosine = in.value<double>();
    t.norm_ratio = in.value<double>();
    t.gamma = in.value<double>();
    t.residual = in.value<double>();
    t.residual_unit = in.value<double>();
    t.p_cosine = in.value<double>();
    t.scheme = in.value<FlipScheme>();
    t.flips = in.value<std::int64_t>();
    t.note = in.text();
  }
  return r;
}

void write_subspace_basis(ByteWriter& out, const SubspaceBasis& b) {
  out.matrix(b.V);
  out.matrix(b.singular_values);
  out.matrix(b.explained_variance_cumulative);
  out.matrix(b.ez);
  out.matrix(b.vz);
  out.value(b.ez_norm);
  out.value(b.rank);
  out.matrix(b.actadd);
  out.value(b.total_squared_norm);
  out.value(b.n_rows);
  out.value(b.passes);
  out.text(b.row_source);
  out.value(b.block_rows);
}

SubspaceBasis read_subspace_basis(ByteReader& in) {
  SubspaceBasis b;
  b.V = in.matrix<Eigen::MatrixXd>();
  b.singular_values = in.matrix<Eigen::VectorXd>();
  b.explained_variance_cumulative = in.matrix<Eigen::VectorXd>();
  b.ez = in.matrix<Eigen::VectorXd>();
  b.vz = in.matrix<Eigen::VectorXd>();
  b.ez_norm = in.value<double>();
  b.rank = in.value<Eigen::Index>();
  b.actadd = in.matrix<Eigen::VectorXd>();
  b.total_squared_norm = in.value<double>();
  b.n_rows = in.value<std::int64_t>();
  b.passes = in.value<int>();
  b.row_source = in.text();
  b.block_rows = in.value<Eigen::Index>();
  return b;
}

}  // namespace wam::analysis
