#include "analysis/dump_dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numeric>

#include "analysis/pairing.hpp"
#include "io/printable_text.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {

namespace {

using RowMajorFloats = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// One side's pooled activations at a slab, projected on V: n x k, in double.
Eigen::MatrixXd projected(const io::DumpSet& dumps, std::size_t entry, io::Side side, int layer_position, int timestep_position,
                          const Eigen::MatrixXd& V) {
  const auto& e = dumps.entries()[entry];
  const std::int64_t n = side == io::Side::pos ? e.n_pos : e.n_neg;
  RowMajorFloats values(n, e.dim);
  dumps.read_pooled(entry, side, layer_position, timestep_position, values.data());
  return values.cast<double>() * V;
}

// One stage's slab of the dump: the layer and timestep positions, the stage and the timestep's index.
struct StageSlab {
  int layer_position, timestep_position;
  std::size_t stage, t;
};

// The samples dz of one stage (rows, in the basis coordinates V) of every task of the group; the
// clean samples' mean appended to d.z_nominal[t].
Eigen::MatrixXd stage_samples(const io::DumpSet& dumps, const TaskGroup& group, const StageSlab& slab, const Eigen::MatrixXd& V,
                              const DumpDynamicsOptions& options, LatentDynamics& d) {
  const auto& file = dumps.file_of(dumps.entries()[group.entries.front()]);
  std::vector<Eigen::MatrixXd> pos, neg;
  Eigen::Index n_pos = 0, rows = 0;
  for (std::size_t entry : group.entries) {
    pos.push_back(projected(dumps, entry, io::Side::pos, slab.layer_position, slab.timestep_position, V));
    neg.push_back(projected(dumps, entry, io::Side::neg, slab.layer_position, slab.timestep_position, V));
    n_pos += pos.back().rows();
  }
  Eigen::VectorXd clean = Eigen::VectorXd::Zero(d.dz);
  for (const auto& z : pos) clean += z.colwise().sum().transpose();
  clean /= static_cast<double>(n_pos);
  if (!clean.allFinite())
    throw InputError(io::printable(fmt::format("{}: perturbation '{}', task '{}', layer {}, timestep {}: the clean samples' mean "
                                               "in the basis coordinates is not finite",
                                               file.path, d.perturbation, d.task, d.layers[slab.stage], io::format_number(d.timesteps[slab.t]))));
  d.z_nominal[slab.t].push_back(clean);
  std::vector<Eigen::RowVectorXd> list;
  for (std::size_t e = 0; e < group.entries.size(); ++e) {
    if (options.samples == DynamicsSamples::pairs) {
      for (const auto& [i, j] : contrast_pairs(dumps.entries()[group.entries[e]]).pairs) list.push_back(pos[e].row(i) - neg[e].row(j));
    } else {
      for (Eigen::Index i = 0; i < pos[e].rows(); ++i) list.push_back(pos[e].row(i) - clean.transpose());
      for (Eigen::Index j = 0; j < neg[e].rows(); ++j) list.push_back(neg[e].row(j) - clean.transpose());
    }
  }
  Eigen::MatrixXd Z(static_cast<Eigen::Index>(list.size()), d.dz);
  for (const auto& row : list) Z.row(rows++) = row;
  return Z;
}

// The least-squares map from stage l's samples to stage l + 1's at timestep t; InputError naming
// d's dump (d.path) and the stage when it is underdetermined or not finite.
LinearMapFit fitted_map(const Eigen::MatrixXd& from, const Eigen::MatrixXd& to, const DumpDynamicsOptions& options, const LatentDynamics& d,
                        std::size_t t, std::size_t l) {
  LinearMapFit fit = fit_linear_map(from, to, options.ridge);
  if (fit.underdetermined)
    throw InputError(io::printable(fmt::format(
        "{}: perturbation '{}', task '{}', layers {}, timestep {}: {} {} samples of rank {} for d_z = {} unknowns per row of "
        "A~: underdetermined (the least-squares map would fit noise); give more {} or a ridge > 0",
        d.path, d.perturbation, d.task, map_label(d.layers[l], d.layers[l + 1]), io::format_number(d.timesteps[t]), fit.samples,
        dynamics_samples_name(options.samples), fit.rank, d.dz, options.samples == DynamicsSamples::pairs ? "pairs" : "samples")));
  if (!fit.A.allFinite() || !std::isfinite(fit.residual) || std::isnan(fit.r2) || std::isnan(fit.r2_loo))
    throw InputError(io::printable(fmt::format(
        "{}: perturbation '{}', task '{}', layers {}, timestep {}: the least-squares map is not finite (A~, R^2 or residual); "
        "expected samples and a ridge whose products stay in double's range",
        d.path, d.perturbation, d.task, map_label(d.layers[l], d.layers[l + 1]), io::format_number(d.timesteps[t]))));
  return fit;
}

}  // namespace

const char* dynamics_samples_name(DynamicsSamples samples) { return samples == DynamicsSamples::pairs ? "pairs" : "centred"; }

std::string pooled_task_label(const io::DumpSet& dumps, const TaskGroup& group) {
  std::string label;
  for (std::size_t entry : group.entries) label += (label.empty() ? "" : "+") + dumps.entries()[entry].task;
  return label;
}

DumpDynamics fit_dump_dynamics(const io::DumpSet& dumps, const TaskGroup& group, const std::string& basis_path,
                               const DumpDynamicsOptions& options) {
  if (group.entries.empty() || group.layer_positions.size() < 2) throw std::invalid_argument("fit_dump_dynamics: two layers and a task needed");
  const auto& file = dumps.file_of(dumps.entries()[group.entries.front()]);
  std::vector<int> stages = group.layer_positions;  // positions, by ascending layer index
  std::sort(stages.begin(), stages.end(), [&](int a, int b) { return file.layers.at(a) < file.layers.at(b); });
  stages.erase(std::unique(stages.begin(), stages.end()), stages.end());

  DumpDynamics result;
  LatentDynamics& d = result.dynamics;
  d.path = file.path;
  d.model = group.model;
  d.perturbation = group.perturbation;
  d.task = pooled_task_label(dumps, group);
  d.source = "least-squares";
  for (int p : stages) d.layers.push_back(file.layers.at(p));
  for (int p : group.timestep_positions) d.timesteps.push_back(file.timesteps.at(p));
  for (std::size_t entry : group.entries) result.tasks.push_back(dumps.entries()[entry].task);

  StageQuery query = stage_query(d);  // k: the basis file's (d_z is not known yet)
  query.dim = file.dim;
  query.with_V = true;
  result.bases = read_stage_bases(basis_path, query);
  d.dz = d.du = result.bases.front().front().V.cols();

  for (std::size_t t = 0; t < d.timesteps.size(); ++t) {
    std::vector<Eigen::MatrixXd> samples;  // per stage: rows dz
    d.z_nominal.emplace_back();
    for (std::size_t s = 0; s < stages.size(); ++s) {
      const StageSlab slab{stages[s], group.timestep_positions[t], s, t};
      samples.push_back(stage_samples(dumps, group, slab, result.bases[t][s].V, options, d));
    }
    d.A.emplace_back();
    result.fits.emplace_back();
    for (std::size_t l = 0; l + 1 < stages.size(); ++l) {
      LinearMapFit fit = fitted_map(samples[l], samples[l + 1], options, d, t, l);
      result.samples = fit.samples;
      d.A[t].push_back(fit.A);
      result.fits[t].push_back(std::move(fit));
    }
  }
  return result;
}

}  // namespace wam::analysis
