// Generative model (documented in data/FORMAT.md, "Synthetic dumps"). For perturbation p, task k
// in group g, layer l, timestep t and sample n, with layer scale s_l growing with depth:
//   x+ = s_l (m_k + U_l diag(spectrum) z_n + sum_h sigma_{k,h} w_{n,h} u_h + eps e) + massive offsets
//   x- = x+ - s_l (strength(l, t) u_g + eps_d e')
// u_h are orthonormal group directions; sigma_{k,h} is small for the task's own group and large
// for the others, so pooled tasks of different groups do not separate. Tasks in no group get no
// shift. Unpooled rows add per-row variation (and a decaying contrast subspace W on the negative
// side); the pooled sets are then the exact means of the rows.
#include "analysis/synthetic_dump.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <fmt/format.h>
#include <set>
#include <sstream>

#include "io/dump_writer.hpp"
#include "wamsep/error.hpp"
#include "io/read_limits.hpp"
#include "pca/normal_sampler.hpp"

namespace wam::analysis {
namespace {

constexpr int kLatentRank = 16;
constexpr int kContrastRank = 64;
constexpr double kOwnSpread = 0.12;    // sample spread along the task's own direction
constexpr double kOtherSpread = 1.5;   // sample spread along other groups' directions
constexpr double kSampleNoise = 0.05;  // isotropic per-dimension variation of x
constexpr double kPairNoise = 0.02;    // per-dimension noise between x+ and its x-
constexpr double kRowNoise = 0.1;

Eigen::MatrixXd gaussian(NormalSampler& rng, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = rng.normal();
  return m;
}

Eigen::MatrixXf gaussian_f(NormalSampler& rng, Eigen::Index rows, Eigen::Index cols, double scale) {
  Eigen::MatrixXf m(rows, cols);
  float* data = m.data();
  for (Eigen::Index i = 0; i < rows * cols; ++i) data[i] = static_cast<float>(scale * rng.normal());
  return m;
}

Eigen::MatrixXd orthonormal_columns(NormalSampler& rng, Eigen::Index rows, Eigen::Index cols) {
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(gaussian(rng, rows, cols));
  return qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
}

double layer_scale(const SyntheticDumpSpec& spec, int l) {
  return 1.0 + 3.0 * (spec.layers > 1 ? double(l) / (spec.layers - 1) : 1.0);
}

int group_of(const SyntheticDumpSpec& spec, int task) {
  for (std::size_t g = 0; g < spec.groups.size(); ++g)
    for (int member : spec.groups[g])
      if (member == task) return static_cast<int>(g);
  return -1;
}

}  // namespace

void check_synthetic_spec(const SyntheticDumpSpec& spec) {
  auto require = [](bool ok, Parameter parameter, const std::string& detail) {
    if (!ok) throw ParameterError(parameter, detail);
  };
  require(spec.tasks >= 1 && spec.tasks <= 10000, Parameter::synth_tasks, "expected 1 to 10000");
  require(spec.layers >= 1 && spec.layers <= 4096, Parameter::synth_layers, "expected 1 to 4096");
  require(spec.timesteps >= 1 && spec.timesteps <= 4096, Parameter::synth_timesteps, "expected 1 to 4096");
  require(spec.pairs >= 1, Parameter::synth_pairs, "expected at least 1");
  require(spec.rows >= 0, Parameter::synth_rows, "expected 0 or more");
  require(spec.perturbations.size() >= 1, Parameter::synth_perturbations, "expected at least one name");
  for (const auto& p : spec.perturbations)
    require(!p.empty() && p.find('/') == std::string::npos, Parameter::synth_perturbations, fmt::format("bad name '{}'", p));
  const int needed = static_cast<int>(spec.groups.size() * spec.perturbations.size()) + kLatentRank + 2;
  require(spec.dim >= needed, Parameter::synth_dim, fmt::format("expected at least {} for {} groups", needed, spec.groups.size()));
  require(spec.strength >= 0 && std::isfinite(spec.strength), Parameter::synth_strength, "expected a finite value >= 0");
  require(!spec.model.empty(), Parameter::synth_model, "expected a non-empty name");
  require(!spec.module.empty(), Parameter::synth_module, "expected a non-empty name (action, video, ...)");
  const double value_bytes = spec.dtype == "float16" ? 2 : spec.dtype == "float32" ? 4 : spec.dtype == "float64" ? 8 : 0;
  require(value_bytes > 0, Parameter::synth_dtype,
          fmt::format("'{}' is not supported; expected float16, float32 or float64", spec.dtype));
  // Every dataset within the readers' shape-bomb cap, so that synth never writes a dump they refuse.
  const double pooled = double(spec.pairs) * spec.layers * spec.timesteps * spec.dim * value_bytes;
  const double limit = static_cast<double>(io::max_declared_bytes());
  require(pooled <= limit, Parameter::synth_pairs,
          fmt::format("pos would be {} x {} x {} x {} values ({:.3g} bytes), over the readers' limit of {:.3g} bytes "
                      "(WAM_MAX_DATASET_BYTES)", spec.pairs, spec.layers, spec.timesteps, spec.dim, pooled, limit));
  require(pooled * std::max(spec.rows, 1) <= limit, Parameter::synth_rows,
          fmt::format("pos_rows would be {} x {} x {} x {} x {} values ({:.3g} bytes), over the readers' limit of "
                      "{:.3g} bytes (WAM_MAX_DATASET_BYTES)", spec.pairs, spec.layers, spec.timesteps, spec.rows, spec.dim,
                      pooled * spec.rows, limit));
}

double planted_strength(const SyntheticDumpSpec& spec, int layer_position, int timestep_position) {
  const double x = spec.layers > 1 ? double(layer_position) / (spec.layers - 1) : 1.0;
  const double tau = spec.timesteps > 1 ? double(timestep_position) / (spec.timesteps - 1) : 0.0;
  const double ramp = 1.0 / (1.0 + std::exp(-(x - 0.25) * 14.0));
  const double late = std::max(0.0, (x - 0.75) / 0.25);
  return spec.strength * ramp * (1.0 - 0.35 * late * late) * (1.0 - 0.3 * tau);
}

std::vector<std::vector<int>> parse_groups(const std::string& text, int tasks) {
  std::vector<std::vector<int>> groups;
  std::set<int> seen;
  std::stringstream groups_stream(text);
  std::string group_text;
  while (std::getline(groups_stream, group_text, ';')) {
    std::vector<int> group;
    std::stringstream members(group_text);
    std::string member;
    while (std::getline(members, member, ',')) {
      std::size_t used = 0;
      int task = -1;
      try {
        task = std::stoi(member, &used);
      } catch (...) {
        used = 0;
      }
      if (used == 0 || used != member.size() || task < 0 || task >= tasks || !seen.insert(task).second)
        throw ParameterError(Parameter::synth_groups,
                             fmt::format("'{}' is not a new task index in 0..{} (groups look like \"0,2,4;1,3\")", member,
                                         tasks - 1));
      group.push_back(task);
    }
    if (!group.empty()) groups.push_back(group);
  }
  return groups;
}

void write_synthetic_dump(const std::string& path, const SyntheticDumpSpec& spec,
                          const std::function<void(std::int64_t, std::int64_t)>& progress) {
  check_synthetic_spec(spec);
  const int L = spec.layers, T = spec.timesteps, N = spec.pairs, D = spec.dim, R = spec.rows, K = spec.tasks;
  const int G = static_cast<int>(spec.groups.size());
  const int P = static_cast<int>(spec.perturbations.size());
  std::vector<int> layer_indices(L);
  std::vector<double> timestep_values(T);
  for (int l = 0; l < L; ++l) layer_indices[l] = l;
  for (int t = 0; t < T; ++t) timestep_values[t] = t;
  io::DumpWriter writer(path, spec.model, spec.module, layer_indices, timestep_values, {spec.dtype, spec.gzip, spec.checksum});
  writer.set_attribute("", "synth_seed", static_cast<std::int64_t>(spec.seed));
  writer.set_attribute("", "synth_command", spec.command);
  std::string groups_text;
  for (const auto& group : spec.groups) groups_text += (groups_text.empty() ? "" : ";") + fmt::format("{}", fmt::join(group, ","));
  writer.set_attribute("", "truth_groups", groups_text);

  NormalSampler setup(NormalSampler::derive(spec.seed, 0));
  const Eigen::MatrixXd task_means = gaussian(setup, D, K) * 0.5;
  std::vector<Eigen::MatrixXd> directions(P), contrast(P);
  for (int p = 0; p < P; ++p) {
    const Eigen::MatrixXd basis = orthonormal_columns(setup, D, G + std::min(kContrastRank, D - G));
    directions[p] = basis.leftCols(G);
    contrast[p] = basis.rightCols(basis.cols() - G);
  }
  Eigen::MatrixXd all_directions(D, G * P);
  for (int p = 0; p < P; ++p) all_directions.middleCols(p * G, G) = directions[p];
  if (G * P > 0) all_directions = Eigen::HouseholderQR<Eigen::MatrixXd>(all_directions).householderQ() * Eigen::MatrixXd::Identity(D, G * P);
  Eigen::VectorXd spectrum(kLatentRank), contrast_scale(contrast[0].cols());
  for (int j = 0; j < kLatentRank; ++j) spectrum[j] = 3.0 / std::sqrt(1.0 + j);
  for (Eigen::Index j = 0; j < contrast_scale.size(); ++j) contrast_scale[j] = 0.6 / std::pow(1.0 + j, 0.7);
  Eigen::VectorXf massive = Eigen::VectorXf::Zero(D);
  const int massive_dims[4] = {7 % D, D / 3, D / 2 + 5 < D ? D / 2 + 5 : 0, D - 11 >= 0 ? D - 11 : 0};
  const float massive_values[4] = {40.f, -30.f, 25.f, 60.f};
  for (int i = 0; i < 4; ++i) massive[massive_dims[i]] = massive_values[i];

  for (int p = 0; p < P; ++p)
    for (int k = 0; k < K; ++k) {
      const std::string task = fmt::format("task_{}", k);
      writer.add_task(spec.perturbations[p], task, N, N, D, R);
      const int g = group_of(spec, k);
      std::vector<double> strength(static_cast<std::size_t>(L) * T, 0.0);
      for (int l = 0; l < L; ++l)
        for (int t = 0; t < T; ++t) strength[l * T + t] = g >= 0 ? planted_strength(spec, l, t) : 0.0;
      writer.set_attribute(spec.perturbations[p] + "/" + task, "truth_group", static_cast<std::int64_t>(g));
      writer.set_attribute(spec.perturbations[p] + "/" + task, "truth_strength", strength,
                           {std::uint64_t(L), std::uint64_t(T)});
    }

  const std::int64_t total = std::int64_t(L) * T * P * K;
  std::int64_t done = 0;
  Eigen::MatrixXf pos(D, N), neg(D, N), rows_pos(D, std::max(R, 1)), rows_neg(D, std::max(R, 1));
  for (int l = 0; l < L; ++l) {
    NormalSampler layer_rng(NormalSampler::derive(spec.seed, 1000 + l));
    // Natural variation orthogonal to every perturbation direction: how separable a task is
    // along its direction is then set by the planted spreads alone, at any D.
    Eigen::MatrixXd variation = gaussian(layer_rng, D, kLatentRank) * (1.0 / std::sqrt(double(D)));
    variation -= all_directions * (all_directions.transpose() * variation);
    const Eigen::MatrixXf U = (variation * spectrum.asDiagonal()).cast<float>();
    const double scale = layer_scale(spec, l);
    for (int t = 0; t < T; ++t)
      for (int p = 0; p < P; ++p)
        for (int k = 0; k < K; ++k) {
          // Per-sample latents are fixed across layers and timesteps: the same inputs seen deeper.
          NormalSampler sample_rng(NormalSampler::derive(spec.seed, 1'000'000 + std::uint64_t(p) * K + k));
          const Eigen::MatrixXf z = gaussian_f(sample_rng, kLatentRank, N, 1.0);
          const Eigen::MatrixXf w = gaussian_f(sample_rng, std::max(G, 1), N, 1.0);
          const int g = group_of(spec, k);
          Eigen::MatrixXd spread_dirs = directions[p];
          for (int h = 0; h < G; ++h) spread_dirs.col(h) *= (h == g ? kOwnSpread : kOtherSpread);
          Eigen::VectorXd mean = task_means.col(k) - directions[p] * (directions[p].transpose() * task_means.col(k));
          NormalSampler slab_rng(NormalSampler::derive(spec.seed, ((std::uint64_t(l) * T + t) * P + p) * K + k + (1ULL << 40)));
          pos = U * z + gaussian_f(slab_rng, D, N, kSampleNoise);
          if (G > 0) pos += spread_dirs.cast<float>() * w.topRows(G);
          pos.colwise() += mean.cast<float>();
          pos *= static_cast<float>(scale);
          pos.colwise() += massive;
          const double s = g >= 0 ? planted_strength(spec, l, t) : 0.0;
          Eigen::VectorXf shift = Eigen::VectorXf::Zero(D);
          if (g >= 0) shift = (directions[p].col(g) * (s * scale)).cast<float>();
          neg = pos + gaussian_f(slab_rng, D, N, kPairNoise * scale);
          neg.colwise() -= shift;
          if (R > 0) {
            const Eigen::MatrixXf row_basis = U * static_cast<float>(0.3 * scale);
            const Eigen::MatrixXf W = g >= 0 ? Eigen::MatrixXf((contrast[p] * contrast_scale.asDiagonal() * scale).cast<float>())
                                             : Eigen::MatrixXf::Zero(D, contrast[p].cols());
            for (int n = 0; n < N; ++n) {
              rows_pos = row_basis * gaussian_f(slab_rng, kLatentRank, R, 1.0) + gaussian_f(slab_rng, D, R, kRowNoise * scale);
              rows_pos.colwise() += pos.col(n);
              rows_neg = rows_pos + W * gaussian_f(slab_rng, W.cols(), R, 1.0) + gaussian_f(slab_rng, D, R, kPairNoise * scale);
              rows_neg.colwise() -= shift;
              writer.write_rows(spec.perturbations[p], fmt::format("task_{}", k), io::Side::pos, n, l, t, rows_pos.data());
              writer.write_rows(spec.perturbations[p], fmt::format("task_{}", k), io::Side::neg, n, l, t, rows_neg.data());
              pos.col(n) = rows_pos.rowwise().mean();
              neg.col(n) = rows_neg.rowwise().mean();
            }
          }
          const std::string task = fmt::format("task_{}", k);
          writer.write_pooled(spec.perturbations[p], task, io::Side::pos, l, t, pos.data());
          writer.write_pooled(spec.perturbations[p], task, io::Side::neg, l, t, neg.data());
          if (progress) progress(++done, total);
        }
  }
  writer.commit();
}

}  // namespace wam::analysis
