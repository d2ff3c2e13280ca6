#include "analysis/wa_lqr_gains.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <fmt/format.h>

#include "io/hdf5_reader.hpp"
#include "io/printable_text.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {

namespace {

InputError file_error(const std::string& path, const std::string& object, const std::string& what) {
  return InputError(io::printable(fmt::format("{}: {}: {}", path, object, what)));
}

std::string shape_text(const std::vector<std::uint64_t>& shape) {
  std::string text;
  for (auto n : shape) text += (text.empty() ? "" : " x ") + std::to_string(n);
  return text.empty() ? "a scalar" : text;
}

bool same_timestep(double a, double b) { return std::abs(a - b) <= 1e-6 * std::max({1.0, std::abs(a), std::abs(b)}); }

// values[offset ...] as a rows x cols row-major matrix.
Eigen::MatrixXd matrix_at(const std::vector<double>& values, std::size_t offset, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = values[offset + static_cast<std::size_t>(i * cols + j)];
  return m;
}

void check_finite(const io::NumericArray& array, const std::string& path, const std::string& object) {
  for (double v : array.values)
    if (!std::isfinite(v)) throw file_error(path, object, "holds a value that is not finite");
}

// Every value of the matrices at most `bound` in magnitude (README.md, "lqr": where the Riccati
// arithmetic is exact); `object` names the dataset they came from.
template <class Matrices>
void check_bounded(const Matrices& per_timestep, double bound, const std::string& path, const std::string& object) {
  for (const auto& stages : per_timestep)
    for (const auto& m : stages)
      for (Eigen::Index i = 0; i < m.size(); ++i)
        if (!(std::abs(m.data()[i]) <= bound))
          throw file_error(path, object, fmt::format("holds {:g}; expected values of magnitude at most {:g} (where lqr's arithmetic is exact)",
                                                     m.data()[i], bound));
}

// A result file's root attribute complete: must be TRUE where present (`required`: and present).
void check_complete(const io::Hdf5Reader& file, const std::string& path, bool required, const char* what) {
  const auto complete = file.boolean_attribute("/", "complete");
  if (complete && *complete) return;
  if (!complete && !required) return;
  throw file_error(path, "/", complete ? fmt::format("attribute complete = FALSE: the {} was not finished", what)
                                       : fmt::format("no attribute 'complete': not a finished {}", what));
}

// Each stage's layer once, each timestep once (within the relative 1e-6 of the matching).
void check_distinct_axes(const LatentDynamics& d) {
  for (std::size_t i = 0; i < d.layers.size(); ++i)
    for (std::size_t j = i + 1; j < d.layers.size(); ++j)
      if (d.layers[i] == d.layers[j])
        throw file_error(d.path, "/layers", fmt::format("names layer {} twice (stages {} and {}); expected L + 1 distinct layers", d.layers[i], i, j));
  for (std::size_t i = 0; i < d.timesteps.size(); ++i)
    for (std::size_t j = i + 1; j < d.timesteps.size(); ++j)
      if (same_timestep(d.timesteps[i], d.timesteps[j]))
        throw file_error(d.path, "/timesteps", fmt::format("holds timestep {} twice (positions {} and {}); expected T distinct timesteps",
                                                           io::format_number(d.timesteps[i]), i, j));
}

}  // namespace

LatentDynamics read_latent_dynamics(const std::string& path) {
  const io::Hdf5Reader file(path, "a dynamics file (docs/dynamics-format.md)");
  const auto format = file.string_attribute("/", "format");
  if (format != "wam-separability dynamics")
    throw file_error(path, "/", "attribute 'format' is not 'wam-separability dynamics': not a dynamics file (docs/dynamics-format.md)");
  const auto version = file.number_attribute("/", "format_version");
  if (version != 1.0) throw file_error(path, "/", "attribute 'format_version' is not 1");
  check_complete(file, path, false, "dynamics file");
  LatentDynamics d;
  d.path = path;
  d.model = file.string_attribute("/", "model").value_or("");
  d.perturbation = file.string_attribute("/", "perturbation").value_or("");
  d.task = file.string_attribute("/", "task").value_or("");
  d.source = file.string_attribute("/", "source").value_or("");

  const auto layers = file.numbers("/layers");
  if (layers.shape.size() != 1 || layers.shape[0] < 2)
    throw file_error(path, "/layers", fmt::format("is {}; expected L + 1 >= 2 layer indices", shape_text(layers.shape)));
  for (double v : layers.values) {
    if (v != std::floor(v) || v < 0 || v > 1e6) throw file_error(path, "/layers", "holds a value that is not a layer index");
    d.layers.push_back(static_cast<int>(v));
  }
  const auto timesteps = file.numbers("/timesteps");
  if (timesteps.shape.size() != 1 || timesteps.shape[0] < 1)
    throw file_error(path, "/timesteps", fmt::format("is {}; expected T >= 1 timesteps", shape_text(timesteps.shape)));
  check_finite(timesteps, path, "/timesteps");
  d.timesteps = timesteps.values;
  check_distinct_axes(d);
  const std::uint64_t T = timesteps.shape[0], L = layers.shape[0] - 1;

  const auto A = file.numbers("/A");
  if (A.shape.size() != 4 || A.shape[0] != T || A.shape[1] != L || A.shape[2] != A.shape[3] || A.shape[2] < 1)
    throw file_error(path, "/A", fmt::format("is {}; expected T x L x d_z x d_z = {} x {} x d_z x d_z", shape_text(A.shape), T, L));
  check_finite(A, path, "/A");
  d.dz = static_cast<Eigen::Index>(A.shape[2]);
  d.du = d.dz;
  const std::size_t a_block = static_cast<std::size_t>(d.dz * d.dz);
  d.A.resize(T);
  for (std::uint64_t t = 0; t < T; ++t)
    for (std::uint64_t l = 0; l < L; ++l) d.A[t].push_back(matrix_at(A.values, (t * L + l) * a_block, d.dz, d.dz));

  if (file.exists("/B")) {
    const auto B = file.numbers("/B");
    if (B.shape.size() != 4 || B.shape[0] != T || B.shape[1] != L || B.shape[2] != A.shape[2] || B.shape[3] < 1)
      throw file_error(path, "/B", fmt::format("is {}; expected T x L x d_z x d_u = {} x {} x {} x d_u", shape_text(B.shape), T, L, d.dz));
    check_finite(B, path, "/B");
    d.du = static_cast<Eigen::Index>(B.shape[3]);
    d.B.resize(T);
    for (std::uint64_t t = 0; t < T; ++t)
      for (std::uint64_t l = 0; l < L; ++l)
        d.B[t].push_back(matrix_at(B.values, (t * L + l) * static_cast<std::size_t>(d.dz * d.du), d.dz, d.du));
  }
  if (file.exists("/z_nominal")) {
    const auto z = file.numbers("/z_nominal");
    if (z.shape.size() != 3 || z.shape[0] != T || z.shape[1] != L + 1 || z.shape[2] != A.shape[2])
      throw file_error(path, "/z_nominal", fmt::format("is {}; expected T x (L + 1) x d_z = {} x {} x {}", shape_text(z.shape), T, L + 1, d.dz));
    check_finite(z, path, "/z_nominal");
    d.z_nominal.resize(T);
    for (std::uint64_t t = 0; t < T; ++t)
      for (std::uint64_t l = 0; l <= L; ++l)
        d.z_nominal[t].push_back(matrix_at(z.values, (t * (L + 1) + l) * static_cast<std::size_t>(d.dz), d.dz, 1).col(0));
  }
  if (file.exists("/A_inputs")) {
    const auto maps = file.numbers("/A_inputs");
    if (maps.shape.size() != 5 || maps.shape[0] < 1 || maps.shape[1] != T || maps.shape[2] != L || maps.shape[3] != A.shape[2] ||
        maps.shape[4] != A.shape[2])
      throw file_error(path, "/A_inputs", fmt::format("is {}; expected N x T x L x d_z x d_z = N x {} x {} x {} x {}", shape_text(maps.shape),
                                                      T, L, d.dz, d.dz));
    check_finite(maps, path, "/A_inputs");
    d.A_inputs.resize(maps.shape[0]);
    for (std::uint64_t n = 0; n < maps.shape[0]; ++n) {
      d.A_inputs[n].resize(T);
      for (std::uint64_t t = 0; t < T; ++t)
        for (std::uint64_t l = 0; l < L; ++l) d.A_inputs[n][t].push_back(matrix_at(maps.values, ((n * T + t) * L + l) * a_block, d.dz, d.dz));
    }
  }
  return d;
}

std::vector<std::vector<StageBasis>> read_stage_bases(const std::string& path, const StageQuery& query) {
  const io::Hdf5Reader file(path, "a basis file (wam-separability basis)");
  if (file.string_attribute("/", "command") != "basis")
    throw file_error(path, "/", "attribute 'command' is not 'basis': not a wam-separability basis output");
  check_complete(file, path, true, "basis output");
  const std::string& perturbation = query.perturbation;
  const std::string& task = query.task;
  const auto paths = file.strings("/index/path");
  const auto perturbations = file.strings("/index/perturbation");
  const auto tasks = file.strings("/index/task");
  const auto layer_groups = file.strings("/index/layer_group");
  const auto timesteps = file.numbers("/index/timestep").values;
  if (perturbations.size() != paths.size() || tasks.size() != paths.size() || timesteps.size() != paths.size() ||
      layer_groups.size() != paths.size())
    throw file_error(path, "/index", "its datasets differ in length");
  struct Candidate {
    std::size_t index;
    std::vector<int> layers;
  };
  std::vector<Candidate> candidates;
  const auto models = query.model.empty() ? std::vector<std::string>{} : file.strings("/index/model");
  if (!query.model.empty() && models.size() != paths.size()) throw file_error(path, "/index", "its datasets differ in length");
  for (std::size_t i = 0; i < paths.size(); ++i) {
    if (!query.model.empty() && models[i] != query.model) continue;
    if (!perturbation.empty() && perturbations[i] != perturbation) continue;
    if (!task.empty() && tasks[i] != task) continue;
    Candidate c{i, {}};
    const auto layers = file.numbers(paths[i] + "/layers");
    if (layers.shape.size() != 1 || layers.shape[0] < 1)
      throw file_error(path, paths[i] + "/layers", fmt::format("is {}; expected one or more layer indices", shape_text(layers.shape)));
    for (double v : layers.values) {
      if (v != std::floor(v) || v < 0 || v > 1e6) throw file_error(path, paths[i] + "/layers", "holds a value that is not a layer index");
      c.layers.push_back(static_cast<int>(v));
    }
    candidates.push_back(std::move(c));
  }
  const std::string selection = fmt::format("{}perturbation '{}', task '{}'", query.model.empty() ? "" : fmt::format("model '{}', ", query.model),
                                            perturbation.empty() ? "any" : perturbation, task.empty() ? "any" : task);
  Eigen::Index k = query.k;
  std::string k_source = query.k_source;
  std::vector<std::vector<StageBasis>> bases(query.timesteps.size());
  for (std::size_t t = 0; t < query.timesteps.size(); ++t) {
    for (const int layer : query.layers) {
      std::vector<std::size_t> found;
      for (const auto& c : candidates)
        if (same_timestep(timesteps[c.index], query.timesteps[t]) && std::find(c.layers.begin(), c.layers.end(), layer) != c.layers.end())
          found.push_back(c.index);
      const std::string stage = fmt::format("{}, layer {}, timestep {}", selection, layer, io::format_number(query.timesteps[t]));
      if (found.empty()) throw file_error(path, "/index", fmt::format("no basis for {} ({})", stage, query.stage_source));
      if (found.size() > 1)
        throw file_error(path, "/index", fmt::format("{} bases match {} ({} and {}): choose the perturbation and task", found.size(), stage,
                                                     paths[found[0]], paths[found[1]]));
      StageBasis basis;
      basis.path = paths[found.front()];
      basis.layer_group = layer_groups[found.front()];
      const auto vz = file.numbers(basis.path + "/vz");
      if (k < 0 && vz.shape.size() == 1) {
        k = static_cast<Eigen::Index>(vz.shape[0]);
        k_source = fmt::format("the k of {}", basis.path);
      }
      if (vz.shape.size() != 1 || static_cast<Eigen::Index>(vz.shape[0]) != k)
        throw file_error(path, basis.path + "/vz", fmt::format("is {}; {} is {} (a basis of another k?)", shape_text(vz.shape),
                                                              k_source.empty() ? "the expected d_z" : k_source, k));
      check_finite(vz, path, basis.path + "/vz");
      basis.vz = Eigen::Map<const Eigen::VectorXd>(vz.values.data(), k);
      const auto ez_norm = file.numbers(basis.path + "/ez_norm");
      if (!(ez_norm.shape.empty() || (ez_norm.shape.size() == 1 && ez_norm.shape[0] == 1)) || ez_norm.values.size() != 1)
        throw file_error(path, basis.path + "/ez_norm", fmt::format("is {}; expected one number, |e^z|", shape_text(ez_norm.shape)));
      basis.ez_norm = ez_norm.values.front();
      if (!(basis.ez_norm >= 0 && basis.ez_norm <= kMaxLatentValue))
        throw file_error(path, basis.path + "/ez_norm", fmt::format("is {:g}; expected |e^z|, a finite number from 0 to {:g}", basis.ez_norm,
                                                                   kMaxLatentValue));
      // v^z = e^z / |e^z|: a unit vector, or zero where |e^z| = 0 (subspace_basis.hpp).
      const double vz_norm = basis.vz.norm();
      if (basis.ez_norm > 0 ? std::abs(vz_norm - 1.0) > 1e-6 : vz_norm != 0.0)
        throw file_error(path, basis.path + "/vz",
                         fmt::format("has norm {:g}; expected v^z = e^z / |e^z|, a unit vector ({} with ez_norm {:g})", vz_norm,
                                     basis.ez_norm > 0 ? "norm 1" : "zero", basis.ez_norm));
      if (query.with_V) {
        const auto V = file.numbers(basis.path + "/V");
        if (V.shape.size() != 2 || static_cast<Eigen::Index>(V.shape[1]) != k || static_cast<Eigen::Index>(V.shape[0]) < k ||
            (query.dim >= 0 && static_cast<Eigen::Index>(V.shape[0]) != query.dim))
          throw file_error(path, basis.path + "/V",
                           fmt::format("is {}; expected D x k = {} x {} (k <= D)", shape_text(V.shape), query.dim >= 0 ? std::to_string(query.dim) : "D", k));
        check_finite(V, path, basis.path + "/V");
        basis.V = matrix_at(V.values, 0, static_cast<Eigen::Index>(V.shape[0]), k);
        // Orthonormal columns (float32: to ~1e-7; the coordinates z = V'x and the lifted overlaps assume it).
        const double off = (basis.V.transpose() * basis.V - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff();
        if (!(off <= 1e-3))
          throw file_error(path, basis.path + "/V", fmt::format("has columns that are not orthonormal (|V'V - I| up to {:.3g}); expected "
                                                                "a basis' orthonormal V", off));
      }
      bases[t].push_back(std::move(basis));
    }
  }
  return bases;
}

std::vector<std::vector<StageBasis>> read_stage_bases(const std::string& path, const LatentDynamics& dynamics,
                                                      std::string perturbation, std::string task) {
  StageQuery query;
  query.perturbation = perturbation.empty() ? dynamics.perturbation : perturbation;
  query.task = task.empty() ? dynamics.task : task;
  query.layers = dynamics.layers;
  query.timesteps = dynamics.timesteps;
  query.k = dynamics.dz;
  query.k_source = "the dynamics file's d_z";
  return read_stage_bases(path, query);
}

namespace {

// InputError for a non-finite quantity of the gains: names the dynamics file, the timestep, the
// chunk and the stage, and why it happens.
InputError gains_error(const LatentDynamics& d, std::size_t t, std::optional<std::size_t> tau, double r, std::optional<std::size_t> stage,
                       const std::string& what) {
  std::string where = fmt::format("timestep {}", io::format_number(d.timesteps[t]));
  if (tau) where += fmt::format(", chunk {} (r = {:g})", *tau, r);
  if (stage) where += fmt::format(", stage {} (layer {})", *stage, d.layers[*stage]);
  return file_error(d.path, where,
                    what + ": the maps' growth over the stages with these weights leaves double's range; expected dynamics whose "
                           "products over the horizon stay finite (smaller |A~|, fewer stages, smaller state weights q, or a "
                           "larger control penalty)");
}

double largest_radius(const Eigen::MatrixXd& A) { return Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues().cwiseAbs().maxCoeff(); }

}  // namespace

WaLqrGains compute_wa_lqr_gains(const LatentDynamics& dynamics, const std::vector<std::vector<StageBasis>>& bases,
                                const WaLqrOptions& options) {
  if (options.setpoint == Setpoint::nominal && dynamics.z_nominal.empty())
    throw file_error(dynamics.path, "/z_nominal", "missing: a nominal-relative setpoint needs the nominal latent trajectory");
  if (options.control == ControlMap::dynamics && dynamics.B.empty())
    throw file_error(dynamics.path, "/B", "missing: the dynamics' control map needs B~ in the file");
  check_bounded(dynamics.A, kMaxMapValue, dynamics.path, "/A");
  if (options.control == ControlMap::dynamics) check_bounded(dynamics.B, kMaxMapValue, dynamics.path, "/B");
  check_bounded(dynamics.z_nominal, kMaxLatentValue, dynamics.path, "/z_nominal");
  const auto check_weight = [](double value, const char* name) {
    if (!(value >= 0 && value <= kMaxStateWeight))
      throw std::invalid_argument(fmt::format("compute_wa_lqr_gains: {} = {} is outside [0, {:g}]", name, value, kMaxStateWeight));
  };
  check_weight(options.q, "q");
  check_weight(options.q_feature, "q_feature");
  check_weight(options.q_terminal, "q_terminal");
  if (!(std::abs(options.lambda) <= kMaxSetpointStrength))
    throw std::invalid_argument(fmt::format("compute_wa_lqr_gains: lambda = {} is outside [-{:g}, {:g}]", options.lambda,
                                            kMaxSetpointStrength, kMaxSetpointStrength));
  WaLqrGains gains;
  gains.penalties = control_penalties(options.schedule);
  const std::size_t T = dynamics.timesteps.size(), L = dynamics.layers.size() - 1;
  const Eigen::Index dz = dynamics.dz;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(dz, dz);
  for (std::size_t t = 0; t < T; ++t) {
    LqrProblem problem;
    problem.A = dynamics.A[t];
    problem.B = options.control == ControlMap::dynamics ? dynamics.B[t] : std::vector<Eigen::MatrixXd>(L, I);
    std::vector<double> target, nominal;
    for (std::size_t l = 0; l <= L; ++l) {
      const Eigen::VectorXd& v = bases[t][l].vz;
      const Eigen::MatrixXd weight = options.q * I + options.q_feature * v * v.transpose();
      problem.Q.push_back(l == L ? options.q_terminal * weight : weight);
      const double base = options.setpoint == Setpoint::nominal ? v.dot(dynamics.z_nominal[t][l]) : 0.0;
      target.push_back(base + options.lambda * bases[t][l].ez_norm);
      if (!dynamics.z_nominal.empty()) nominal.push_back(v.dot(dynamics.z_nominal[t][l]));
      if (!std::isfinite(target.back()) || (!nominal.empty() && !std::isfinite(nominal.back())))
        throw gains_error(dynamics, t, std::nullopt, 0.0, l, "the setpoint beta* is not finite");
    }
    gains.beta_target.push_back(std::move(target));
    if (!nominal.empty()) gains.beta_nominal.push_back(std::move(nominal));
    std::vector<double> open;
    for (std::size_t l = 0; l < L; ++l) open.push_back(largest_radius(problem.A[l]));
    gains.open_radius.push_back(std::move(open));
    gains.solutions.emplace_back();
    gains.feature_cost.emplace_back();
    gains.gain_norm.emplace_back();
    gains.radius.emplace_back();
    for (std::size_t tau = 0; tau < gains.penalties.size(); ++tau) {
      const double r = gains.penalties[tau];
      problem.r = r;
      LqrSolution solution;
      try {
        solution = solve_lqr(problem);
      } catch (const LqrNotFinite& e) {
        throw gains_error(dynamics, t, tau, r, e.stage,
                          fmt::format("the Riccati recursion's {} is not finite", e.quantity == "K" ? "gain K_l" : "cost-to-go P_l"));
      }
      const Eigen::VectorXd& v0 = bases[t][0].vz;
      gains.feature_cost[t].push_back(v0.dot(solution.P.front() * v0));
      if (!std::isfinite(gains.feature_cost[t].back()))
        throw gains_error(dynamics, t, tau, r, 0, "the feature cost v^z' P_0 v^z is not finite");
      std::vector<double> norms, radii;
      for (std::size_t l = 0; l < L; ++l) {
        norms.push_back(Eigen::JacobiSVD<Eigen::MatrixXd>(solution.K[l]).singularValues()(0));
        radii.push_back(spectral_radius(problem.A[l], problem.B[l], solution.K[l]));
        if (!std::isfinite(norms.back()) || !std::isfinite(radii.back()))
          throw gains_error(dynamics, t, tau, r, l, "the gain's norm or the closed loop's spectral radius is not finite");
      }
      gains.gain_norm[t].push_back(std::move(norms));
      gains.radius[t].push_back(std::move(radii));
      gains.solutions[t].push_back(std::move(solution));
    }
  }
  return gains;
}

io::Hdf5Document gains_document(const LatentDynamics& dynamics, const std::vector<std::vector<StageBasis>>& bases,
                                const WaLqrOptions& options, const WaLqrGains& gains, const io::Metadata& metadata) {
  io::Hdf5Document document;
  for (const auto& [key, value] : metadata) document.attribute("/", key, value);
  document.attribute("/", "format", std::string("wam-separability gains"));
  document.attribute("/", "format_version", std::int64_t{1});
  const std::uint64_t T = dynamics.timesteps.size(), H = gains.penalties.size(), L = dynamics.layers.size() - 1;
  const auto dz = static_cast<std::uint64_t>(dynamics.dz);
  const auto du = static_cast<std::uint64_t>(options.control == ControlMap::dynamics ? dynamics.du : dynamics.dz);
  document.dataset("/", "layers", {L + 1}, std::vector<std::int64_t>(dynamics.layers.begin(), dynamics.layers.end()),
                   "the block index of each stage (stage l is the output of block layers[l])");
  document.dataset("/", "timesteps", {T}, dynamics.timesteps, "the denoising timesteps, as in the dynamics file");
  document.dataset("/", "r", {H}, gains.penalties, "control penalty r(tau) = min(R_final, R_init exp(tau / tau_R)) per action chunk");
  std::vector<std::int64_t> chunks(H);
  std::iota(chunks.begin(), chunks.end(), std::int64_t{0});
  document.dataset("/", "chunks", {H}, std::move(chunks), "the action chunk tau of each penalty");
  std::vector<double> K, cost, norm, radius, open, vz, ez_norm, target, nominal;
  std::vector<std::string> paths;
  for (std::uint64_t t = 0; t < T; ++t) {
    for (std::uint64_t tau = 0; tau < H; ++tau) {
      for (std::uint64_t l = 0; l < L; ++l) {
        const Eigen::MatrixXd& k = gains.solutions[t][tau].K[l];
        for (Eigen::Index i = 0; i < k.rows(); ++i)
          for (Eigen::Index j = 0; j < k.cols(); ++j) K.push_back(k(i, j));
        norm.push_back(gains.gain_norm[t][tau][l]);
        radius.push_back(gains.radius[t][tau][l]);
      }
      cost.push_back(gains.feature_cost[t][tau]);
    }
    open.insert(open.end(), gains.open_radius[t].begin(), gains.open_radius[t].end());
    for (std::uint64_t l = 0; l <= L; ++l) {
      vz.insert(vz.end(), bases[t][l].vz.data(), bases[t][l].vz.data() + dz);
      ez_norm.push_back(bases[t][l].ez_norm);
      paths.push_back(bases[t][l].path);
      target.push_back(gains.beta_target[t][l]);
      if (!gains.beta_nominal.empty()) nominal.push_back(gains.beta_nominal[t][l]);
    }
  }
  document.dataset("/", "K", {T, H, L, du, dz}, std::move(K),
                   "feedback gains: u_l = -K delta z_l, applied at stage l + 1 (docs/dynamics-format.md)");
  document.dataset("/", "vz", {T, L + 1, dz}, std::move(vz), "feature direction v^z = e^z / |e^z| of each stage's basis");
  document.dataset("/", "ez_norm", {T, L + 1}, std::move(ez_norm), "|e^z| of each stage's basis", {"timesteps", "layers"});
  document.dataset("/", "beta_target", {T, L + 1}, std::move(target), "the setpoint beta* of the feature strength v^z' z", {"timesteps", "layers"});
  if (!nominal.empty())
    document.dataset("/", "beta_nominal", {T, L + 1}, std::move(nominal), "v^z' z of the nominal trajectory (the dynamics file's z_nominal)",
                     {"timesteps", "layers"});
  document.dataset("/", "basis_path", {T * (L + 1)}, std::move(paths), "the basis file's group of each (timestep, stage), row-major [t][stage]");
  document.dataset("/", "feature_cost", {T, H}, std::move(cost), "closed-loop cost per unit alpha^2 from the first stage: v^z' P_0 v^z",
                   {"timesteps", "chunks"});
  document.dataset("/", "gain_norm", {T, H, L}, std::move(norm), "spectral norm of each gain K");
  document.dataset("/", "spectral_radius", {T, H, L}, std::move(radius), "spectral radius of the closed-loop map A - B K");
  document.dataset("/", "open_loop_spectral_radius", {T, L}, std::move(open), "spectral radius of the open-loop map A~");
  return document;
}

}  // namespace wam::analysis
