// wam-separability lqr BASIS.h5 DYNAMICS.h5 : WA-LQR gains per (timestep, action chunk, block).
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "wamsep/version.hpp"
#include "analysis/wa_lqr_gains.hpp"
#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "cli/output_option.hpp"
#include "cli/text_table.hpp"
#include "io/atomic_output.hpp"
#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"

namespace wam::cli {
namespace {

const char* const kLqrUsage =
    "BASIS.h5 DYNAMICS.h5 [-o GAINS.h5] [options]\n\n"
    "Per denoising timestep t and action chunk tau = 0 .. H_a - 1: the L-step LQR over the blocks\n"
    "  min sum_l (dz_l' Q_l dz_l + du_l' r(tau) du_l) + dz_L' Q_L dz_L,  dz_{l+1} = A~_l dz_l + B~_l du_l,\n"
    "with A~ from DYNAMICS.h5 (docs/dynamics-format.md), Q_l = q I + q_feature v_l v_l' (v_l = v^z of stage l's\n"
    "basis in BASIS.h5), Q_L = q_terminal Q, r(tau) = min(R_final, R_init exp(tau / tau_R)), solved by backward\n"
    "Riccati recursion: gains K_{l,t,tau}. At run time u_l = K_l alpha_l v^z_l (alpha = beta* - v^z' z), added\n"
    "at stage l + 1 in activation space as V_{l+1} u_l; beta* = lambda |e^z| (--setpoint absolute) or\n"
    "v^z' z_nominal + lambda |e^z| (--setpoint nominal: relative to the nominal inputs' feature strength).\n"
    "B~ = I_{d_z} (--control subspace: additive control restricted to span V) or the file's B (--control dynamics).";

void check_weight(const char* option, double value) {
  if (!(value >= 0 && value <= analysis::kMaxStateWeight))  // NaN fails it
    throw UsageError(fmt::format("{}: {} is not a number in [0, {:g}] (where the Riccati arithmetic is exact)", option, value,
                                 analysis::kMaxStateWeight));
}

// Every value printed is finite (compute_wa_lqr_gains refuses others); "nan" rather than "-nan" all the same.
std::string number(double value) { return std::isnan(value) ? std::string("nan") : fmt::format("{:.4g}", value); }

std::string summary_text(const analysis::LatentDynamics& dynamics, const analysis::WaLqrGains& gains, bool markdown) {
  TextTable blocks({"t", "tau", "r", "stage", "layers", "|K|", "rho(A~)", "rho(A~ - B~K)"}, {true, true, true, true, false, true, true, true});
  TextTable chunks({"t", "tau", "r", "cost v'P_0 v", "max |K|", "max rho(A~ - B~K)"}, {true, true, true, true, true, true});
  for (std::size_t t = 0; t < dynamics.timesteps.size(); ++t) {
    const std::string timestep = io::format_number(dynamics.timesteps[t]);
    for (std::size_t tau = 0; tau < gains.penalties.size(); ++tau) {
      const auto& norms = gains.gain_norm[t][tau];
      const auto& radii = gains.radius[t][tau];
      for (std::size_t l = 0; l < norms.size(); ++l)
        blocks.add_row({timestep, std::to_string(tau), number(gains.penalties[tau]), std::to_string(l),
                        fmt::format("{}->{}", dynamics.layers[l], dynamics.layers[l + 1]), number(norms[l]),
                        number(gains.open_radius[t][l]), number(radii[l])});
      chunks.add_row({timestep, std::to_string(tau), number(gains.penalties[tau]), number(gains.feature_cost[t][tau]),
                      number(*std::max_element(norms.begin(), norms.end())), number(*std::max_element(radii.begin(), radii.end()))});
    }
  }
  return blocks.render(markdown) + "\n" + chunks.render(markdown);
}

}  // namespace

int run_lqr(const std::vector<std::string>& args) {
  std::vector<std::string> files;
  std::string output, perturbation, task, setpoint = "absolute", control = "subspace";
  analysis::WaLqrOptions lqr;
  bool markdown = false;
  ContainmentOptions containment;
  po::options_description options("lqr options");
  options.add_options()("files", po::value(&files)->multitoken(), "the basis file and the dynamics file")(
      "perturbation", po::value(&perturbation), "the bases' perturbation (default: the dynamics file's)")(
      "task", po::value(&task), "the bases' task label, e.g. task_0 or task_0+task_1 (default: the dynamics file's)")(
      "q", number_value(&lqr.q), "state weight q: Q_l = q I + q_feature v^z v^z', 0 to 1e12")(
      "q-feature", number_value(&lqr.q_feature), "extra state weight along v^z, 0 to 1e12")(
      "q-terminal", number_value(&lqr.q_terminal), "terminal weight: Q_L = q_terminal (q I + q_feature v^z v^z'), 0 to 1e12")(
      "r-init", number_value(&lqr.schedule.r_init), "control penalty R_init of chunk 0, 1e-12 to 1e12")(
      "r-final", number_value(&lqr.schedule.r_final), "saturation R_final of the control penalty, R_init to 1e12")(
      "tau-r", number_value(&lqr.schedule.tau_r), "chunks tau_R per e-fold of the control penalty, 1e-12 to 1e12")(
      "chunks", po::value(&lqr.schedule.chunks)->default_value(lqr.schedule.chunks), "number of action chunks H_a, 1 to 100000")(
      "lambda", number_value(&lqr.lambda), "setpoint strength: beta* = lambda |e^z| (+ the nominal strength), -1e12 to 1e12")(
      "setpoint", po::value(&setpoint)->default_value(setpoint), "absolute or nominal (beta* relative to the nominal inputs' v^z' z)")(
      "control", po::value(&control)->default_value(control), "subspace (B~ = I) or dynamics (B~ from the dynamics file)")(
      "output,o", po::value(&output), "write the gains to GAINS.h5")(
      "markdown", po::bool_switch(&markdown), "print the summary as Markdown tables");
  containment.add_to(options);
  po::variables_map values;
  if (!parse_options("lqr", kLqrUsage, options, "files", args, values)) return kExitOk;
  analysis::check_penalty_schedule(lqr.schedule);  // ParameterError: --r-init, --r-final, --tau-r, --chunks
  check_weight("--q", lqr.q);
  check_weight("--q-feature", lqr.q_feature);
  check_weight("--q-terminal", lqr.q_terminal);
  if (!(std::abs(lqr.lambda) <= analysis::kMaxSetpointStrength))
    throw UsageError(fmt::format("--lambda: {} is not a number in [-{:g}, {:g}] (where the setpoint's arithmetic is exact)", lqr.lambda,
                                 analysis::kMaxSetpointStrength, analysis::kMaxSetpointStrength));
  if (setpoint == "absolute") lqr.setpoint = analysis::Setpoint::absolute;
  else if (setpoint == "nominal") lqr.setpoint = analysis::Setpoint::nominal;
  else throw UsageError(fmt::format("--setpoint: '{}' is not absolute or nominal", setpoint));
  if (control == "subspace") lqr.control = analysis::ControlMap::subspace;
  else if (control == "dynamics") lqr.control = analysis::ControlMap::dynamics;
  else throw UsageError(fmt::format("--control: '{}' is not subspace or dynamics", control));
  if (files.size() != 2)
    throw UsageError(fmt::format("lqr: expected two files, BASIS.h5 and DYNAMICS.h5, not {} (see 'wam-separability lqr --help')", files.size()));
  if (values.count("output")) check_output_option(output, OutputKind::file);
  io::refuse_output_over_input("-o", output, {""}, files);
  containment.check();
  validate_result_files({files[1]}, kDynamicsFileKind, containment);
  validate_result_files({files[0]}, kBasisFileKind, containment);

  const auto dynamics = analysis::read_latent_dynamics(files[1]);
  const auto bases = analysis::read_stage_bases(files[0], dynamics, perturbation, task);
  const auto gains = analysis::compute_wa_lqr_gains(dynamics, bases, lqr);
  if (!output.empty()) {
    io::Metadata metadata = {
        {"tool", kToolVersion}, {"command", "lqr"}, {"basis_file", files[0]}, {"dynamics_file", files[1]},
        {"model", dynamics.model}, {"perturbation", perturbation.empty() ? dynamics.perturbation : perturbation},
        {"task", task.empty() ? dynamics.task : task}, {"dynamics_source", dynamics.source},
        {"q", lqr.q}, {"q_feature", lqr.q_feature},
        {"q_terminal", lqr.q_terminal}, {"r_init", lqr.schedule.r_init},
        {"r_final", lqr.schedule.r_final}, {"tau_r", lqr.schedule.tau_r},
        {"chunks", std::int64_t{lqr.schedule.chunks}}, {"lambda", lqr.lambda},
        {"setpoint", setpoint}, {"control", control},
        {"stage_cost", "dz_l' Q_l dz_l + du_l' r(tau) I du_l, Q_l = q I + q_feature vz_l vz_l', Q_L = q_terminal Q"},
        {"penalty", "r(tau) = min(r_final, r_init exp(tau / tau_r))"},
        {"controller", "u_l = K_l alpha_l vz_l, alpha_l = beta_target_l - vz_l' z_l, added at stage l + 1 as V_{l+1} u_l"}};
    io::write_hdf5_file(output, analysis::gains_document(dynamics, bases, lqr, gains, metadata));
  }
  fmt::print("{}", summary_text(dynamics, gains, markdown));
  fmt::print("\n{} timesteps x {} chunks x {} blocks, d_z = {}; |K|: spectral norm; cost v'P_0 v: the optimal cost of a unit "
             "deviation along v^z at stage 0 (times alpha^2); rho: spectral radius.\n",
             dynamics.timesteps.size(), gains.penalties.size(), dynamics.layers.size() - 1, dynamics.dz);
  return kExitOk;
}

}  // namespace wam::cli
