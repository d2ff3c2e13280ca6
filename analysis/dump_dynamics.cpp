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

std::string map_label(int from, int to) { return fmt::format("{}->{}", from, to); }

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

  StageQuery query;
  query.model = d.model;
  query.perturbation = d.perturbation;
  query.task = d.task;
  query.layers = d.layers;
  query.timesteps = d.timesteps;
  query.dim = file.dim;
  query.with_V = true;
  query.stage_source = fmt::format("a stage of {}", file.path);
  result.bases = read_stage_bases(basis_path, query);
  d.dz = d.du = result.bases.front().front().V.cols();

  const std::size_t L = stages.size() - 1;
  for (std::size_t t = 0; t < d.timesteps.size(); ++t) {
    const int tp = group.timestep_positions[t];
    std::vector<Eigen::MatrixXd> samples;  // per stage: rows dz
    d.z_nominal.emplace_back();
    for (std::size_t s = 0; s < stages.size(); ++s) {
      const Eigen::MatrixXd& V = result.bases[t][s].V;
      std::vector<Eigen::MatrixXd> pos, neg;
      Eigen::Index n_pos = 0, rows = 0;
      for (std::size_t entry : group.entries) {
        pos.push_back(projected(dumps, entry, io::Side::pos, stages[s], tp, V));
        neg.push_back(projected(dumps, entry, io::Side::neg, stages[s], tp, V));
        n_pos += pos.back().rows();
      }
      Eigen::VectorXd clean = Eigen::VectorXd::Zero(d.dz);
      for (const auto& z : pos) clean += z.colwise().sum().transpose();
      clean /= static_cast<double>(n_pos);
      if (!clean.allFinite())
        throw InputError(io::printable(fmt::format("{}: perturbation '{}', task '{}', layer {}, timestep {}: the clean samples' mean "
                                                   "in the basis coordinates is not finite",
                                                   file.path, d.perturbation, d.task, d.layers[s], io::format_number(d.timesteps[t]))));
      d.z_nominal[t].push_back(clean);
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
      samples.push_back(std::move(Z));
    }
    d.A.emplace_back();
    result.fits.emplace_back();
    for (std::size_t l = 0; l < L; ++l) {
      LinearMapFit fit = fit_linear_map(samples[l], samples[l + 1], options.ridge);
      if (fit.underdetermined)
        throw InputError(io::printable(fmt::format(
            "{}: perturbation '{}', task '{}', layers {}, timestep {}: {} {} samples of rank {} for d_z = {} unknowns per row of "
            "A~: underdetermined (the least-squares map would fit noise); give more {} or a ridge > 0",
            file.path, d.perturbation, d.task, map_label(d.layers[l], d.layers[l + 1]), io::format_number(d.timesteps[t]), fit.samples,
            dynamics_samples_name(options.samples), fit.rank, d.dz, options.samples == DynamicsSamples::pairs ? "pairs" : "samples")));
      if (!fit.A.allFinite() || !std::isfinite(fit.residual) || std::isnan(fit.r2) || std::isnan(fit.r2_loo))
        throw InputError(io::printable(fmt::format(
            "{}: perturbation '{}', task '{}', layers {}, timestep {}: the least-squares map is not finite (A~, R^2 or residual); "
            "expected samples and a ridge whose products stay in double's range",
            file.path, d.perturbation, d.task, map_label(d.layers[l], d.layers[l + 1]), io::format_number(d.timesteps[t]))));
      result.samples = fit.samples;
      d.A[t].push_back(fit.A);
      result.fits[t].push_back(std::move(fit));
    }
  }
  return result;
}

io::Hdf5Document dynamics_document(const DumpDynamics& fit, const io::Metadata& metadata) {
  const LatentDynamics& d = fit.dynamics;
  io::Hdf5Document document;
  for (const auto& [key, value] : metadata) document.attribute("/", key, value);
  document.attribute("/", "format", std::string("wam-separability dynamics"));
  document.attribute("/", "format_version", std::int64_t{1});
  document.attribute("/", "model", d.model);
  document.attribute("/", "perturbation", d.perturbation);
  document.attribute("/", "task", d.task);
  document.attribute("/", "source", d.source);
  document.attribute("/", "samples", fit.samples);
  const std::uint64_t T = d.timesteps.size(), L = d.layers.size() - 1, k = static_cast<std::uint64_t>(d.dz);
  document.dataset("/", "layers", {L + 1}, std::vector<std::int64_t>(d.layers.begin(), d.layers.end()),
                   "the stages' layer indices (stage l is the output of block layers[l])");
  document.dataset("/", "timesteps", {T}, d.timesteps, "the denoising timesteps, as in the dump");
  std::vector<double> A, z, r2, r2_loo, residual;
  std::vector<std::int64_t> rank, samples;
  for (std::uint64_t t = 0; t < T; ++t) {
    for (std::uint64_t l = 0; l < L; ++l) {
      const Eigen::MatrixXd& a = d.A[t][l];
      for (Eigen::Index i = 0; i < a.rows(); ++i)
        for (Eigen::Index j = 0; j < a.cols(); ++j) A.push_back(a(i, j));
      const LinearMapFit& f = fit.fits[t][l];
      r2.push_back(f.r2);
      r2_loo.push_back(f.r2_loo);
      residual.push_back(f.residual);
      rank.push_back(static_cast<std::int64_t>(f.rank));
      samples.push_back(f.samples);
    }
    for (std::uint64_t s = 0; s <= L; ++s) z.insert(z.end(), d.z_nominal[t][s].data(), d.z_nominal[t][s].data() + k);
  }
  document.dataset("/", "A", {T, L, k, k}, std::move(A),
                   "A~[t, l]: least-squares map of the latent deviation from stage l to stage l + 1 (A[t, l] @ dz_l ~ dz_{l+1})");
  document.dataset("/", "z_nominal", {T, L + 1, k}, std::move(z), "V_l' (mean of the clean (pos) samples' pooled activations) per stage");
  document.group("/fit");
  std::vector<std::string> maps;
  for (std::uint64_t l = 0; l < L; ++l) maps.push_back(map_label(d.layers[l], d.layers[l + 1]));
  document.dataset("/fit", "timesteps", {T}, d.timesteps, "the timestep of each row of the fit's tables");
  document.dataset("/fit", "maps", {L}, std::move(maps), "the layers each map goes between (stage l -> stage l + 1)");
  const std::vector<std::string> axes = {"timesteps", "maps"};
  document.dataset("/fit", "r2", {T, L}, std::move(r2),
                   "centred R^2 of the fit: 1 - |dz_{l+1} - A~ dz_l|^2 / sum |dz_{l+1} - mean|^2 over the samples", axes);
  document.dataset("/fit", "r2_loo", {T, L}, std::move(r2_loo),
                   "leave-one-out R^2: the same with each residual e_i / (1 - h_ii) (-inf: a sample alone fixes a direction)", axes);
  document.dataset("/fit", "residual", {T, L}, std::move(residual), "relative residual |dz_{l+1} - A~ dz_l|_F / |dz_{l+1}|_F", axes);
  document.dataset("/fit", "rank", {T, L}, std::move(rank), "numerical rank of the stage-l samples dz_l (d_z: every direction seen)", axes);
  document.dataset("/fit", "samples", {T, L}, std::move(samples), "samples behind each fit (d_z unknowns per row of A~)", axes);
  return document;
}

}  // namespace wam::analysis
