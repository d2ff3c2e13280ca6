#include "analysis/wa_lqr_gains.hpp"

#include <cmath>
#include <optional>
#include <fmt/format.h>

#include "analysis/result_file_checks.hpp"
#include "io/printable_text.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {

void check_wa_lqr_options(const WaLqrOptions& options) {
  check_penalty_schedule(options.schedule);
  const auto check_weight = [](Parameter parameter, double value) {
    if (!(value >= 0 && value <= kMaxStateWeight))  // NaN fails it
      throw ParameterError(parameter, fmt::format("{} is not a number in [0, {:g}] (where the Riccati arithmetic is exact)", value, kMaxStateWeight));
  };
  check_weight(Parameter::lqr_q, options.q);
  check_weight(Parameter::lqr_q_feature, options.q_feature);
  check_weight(Parameter::lqr_q_terminal, options.q_terminal);
  if (!(std::abs(options.lambda) <= kMaxSetpointStrength))
    throw ParameterError(Parameter::lqr_lambda, fmt::format("{} is not a number in [-{:g}, {:g}] (where the setpoint's arithmetic is exact)",
                                                            options.lambda, kMaxSetpointStrength, kMaxSetpointStrength));
  if (options.setpoint != Setpoint::absolute && options.setpoint != Setpoint::nominal)
    throw ParameterError(Parameter::lqr_setpoint, fmt::format("{} is not Setpoint::absolute or Setpoint::nominal", static_cast<int>(options.setpoint)));
  if (options.control != ControlMap::subspace && options.control != ControlMap::dynamics)
    throw ParameterError(Parameter::lqr_control, fmt::format("{} is not ControlMap::subspace or ControlMap::dynamics", static_cast<int>(options.control)));
}

const char* setpoint_name(Setpoint setpoint) { return setpoint == Setpoint::nominal ? "nominal" : "absolute"; }
const char* control_map_name(ControlMap control) { return control == ControlMap::dynamics ? "dynamics" : "subspace"; }

Setpoint parse_setpoint(const std::string& name) {
  for (const Setpoint s : {Setpoint::absolute, Setpoint::nominal})
    if (name == setpoint_name(s)) return s;
  throw ParameterError(Parameter::lqr_setpoint, fmt::format("'{}' is not absolute or nominal", name));
}

ControlMap parse_control_map(const std::string& name) {
  for (const ControlMap c : {ControlMap::subspace, ControlMap::dynamics})
    if (name == control_map_name(c)) return c;
  throw ParameterError(Parameter::lqr_control, fmt::format("'{}' is not subspace or dynamics", name));
}

namespace {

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

// What the options need of the dynamics file, and its values within where the arithmetic is exact.
void check_dynamics(const LatentDynamics& dynamics, const WaLqrOptions& options) {
  if (options.setpoint == Setpoint::nominal && dynamics.z_nominal.empty())
    throw file_error(dynamics.path, "/z_nominal", "missing: a nominal-relative setpoint needs the nominal latent trajectory");
  if (options.control == ControlMap::dynamics && dynamics.B.empty())
    throw file_error(dynamics.path, "/B", "missing: the dynamics' control map needs B~ in the file");
  check_bounded(dynamics.A, kMaxMapValue, dynamics.path, "/A");
  if (options.control == ControlMap::dynamics) check_bounded(dynamics.B, kMaxMapValue, dynamics.path, "/B");
  check_bounded(dynamics.z_nominal, kMaxLatentValue, dynamics.path, "/z_nominal");
}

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

// Timestep t's problem without r (the maps and weights) and its setpoints beta* (and v^z' z_nominal).
LqrProblem timestep_problem(const LatentDynamics& dynamics, const std::vector<StageBasis>& bases, const WaLqrOptions& options, std::size_t t,
                            WaLqrGains& gains) {
  const std::size_t L = dynamics.layers.size() - 1;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(dynamics.dz, dynamics.dz);
  LqrProblem problem;
  problem.A = dynamics.A[t];
  problem.B = options.control == ControlMap::dynamics ? dynamics.B[t] : std::vector<Eigen::MatrixXd>(L, I);
  for (std::size_t l = 0; l <= L; ++l) {
    const Eigen::VectorXd& v = bases[l].vz;
    const Eigen::MatrixXd weight = options.q * I + options.q_feature * v * v.transpose();
    problem.Q.push_back(l == L ? options.q_terminal * weight : weight);
    const double base = options.setpoint == Setpoint::nominal ? v.dot(dynamics.z_nominal[t][l]) : 0.0;
    gains.beta_target.push_back(base + options.lambda * bases[l].ez_norm);
    if (!dynamics.z_nominal.empty()) gains.beta_nominal.push_back(v.dot(dynamics.z_nominal[t][l]));
    if (!std::isfinite(gains.beta_target.back()) || (!gains.beta_nominal.empty() && !std::isfinite(gains.beta_nominal.back())))
      throw gains_error(dynamics, t, std::nullopt, 0.0, l, "the setpoint beta* is not finite");
  }
  for (std::size_t l = 0; l < L; ++l) gains.open_radius.push_back(largest_radius(problem.A[l]));
  return problem;
}

// The gains of chunk tau at timestep t, appended to gains' arrays.
void solve_chunk(const LatentDynamics& dynamics, const Eigen::VectorXd& v0, LqrProblem& problem, std::size_t t, std::size_t tau,
                 WaLqrGains& gains) {
  const double r = gains.penalties[tau];
  problem.r = r;
  LqrSolution solution;
  try {
    solution = solve_lqr(problem);
  } catch (const LqrNotFinite& e) {
    throw gains_error(dynamics, t, tau, r, e.stage,
                      fmt::format("the Riccati recursion's {} is not finite", e.quantity == "K" ? "gain K_l" : "cost-to-go P_l"));
  }
  gains.feature_cost.push_back(v0.dot(solution.P.front() * v0));
  if (!std::isfinite(gains.feature_cost.back())) throw gains_error(dynamics, t, tau, r, 0, "the feature cost v^z' P_0 v^z is not finite");
  for (std::size_t l = 0; l < gains.L; ++l) {
    const Eigen::MatrixXd& k = solution.K[l];
    for (Eigen::Index i = 0; i < k.rows(); ++i)
      for (Eigen::Index j = 0; j < k.cols(); ++j) gains.K.push_back(k(i, j));
    gains.gain_norm.push_back(Eigen::JacobiSVD<Eigen::MatrixXd>(k).singularValues()(0));
    gains.radius.push_back(spectral_radius(problem.A[l], problem.B[l], k));
    if (!std::isfinite(gains.gain_norm.back()) || !std::isfinite(gains.radius.back()))
      throw gains_error(dynamics, t, tau, r, l, "the gain's norm or the closed loop's spectral radius is not finite");
  }
}

}  // namespace

WaLqrGains compute_wa_lqr_gains(const LatentDynamics& dynamics, const std::vector<std::vector<StageBasis>>& bases,
                                const WaLqrOptions& options) {
  check_wa_lqr_options(options);
  check_dynamics(dynamics, options);
  WaLqrGains gains;
  gains.penalties = control_penalties(options.schedule);
  gains.T = dynamics.timesteps.size();
  gains.H = gains.penalties.size();
  gains.L = dynamics.layers.size() - 1;
  gains.dz = dynamics.dz;
  gains.du = options.control == ControlMap::dynamics ? dynamics.du : dynamics.dz;
  for (std::size_t t = 0; t < gains.T; ++t) {
    LqrProblem problem = timestep_problem(dynamics, bases[t], options, t, gains);
    for (std::size_t tau = 0; tau < gains.H; ++tau) solve_chunk(dynamics, bases[t][0].vz, problem, t, tau, gains);
  }
  return gains;
}

}  // namespace wam::analysis
