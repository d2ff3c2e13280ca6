// wam-separability lqr BASIS.h5 DYNAMICS.h5 : WA-LQR gains per (timestep, action chunk, block).
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "analysis/gains_file.hpp"
#include "analysis/wa_lqr_gains.hpp"
#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "cli/output_option.hpp"
#include "cli/text_table.hpp"
#include "io/atomic_output.hpp"
#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"
#include "wamsep/version.hpp"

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
    "B~ = I_{d_z} (--control subspace: additive control restricted to span V) or the file's B (--control dynamics).\n"
    "Action chunks: tau counts the sampler calls of an episode (one call per action chunk; wamsep's\n"
    "steering.episode() sets tau = 0, 1, ... per call), so --chunks must be at least the sampler calls per\n"
    "episode and --tau-r is in sampler calls: with the default tau_R = 1 the fifth call's penalty is e^4 ~ 55 x\n"
    "R_init (and its gains that much weaker); raise --tau-r, or --r-final to cap r, to steer the later calls.";

// Every value printed is finite (compute_wa_lqr_gains refuses others); "nan" rather than "-nan" all the same.
std::string number(double value) { return std::isnan(value) ? std::string("nan") : fmt::format("{:.4g}", value); }

std::string summary_text(const analysis::LatentDynamics& dynamics, const analysis::WaLqrGains& gains, bool markdown) {
  TextTable blocks({"t", "tau", "r", "stage", "layers", "|K|", "rho(A~)", "rho(A~ - B~K)"}, {true, true, true, true, false, true, true, true});
  TextTable chunks({"t", "tau", "r", "cost v'P_0 v", "max |K|", "max rho(A~ - B~K)"}, {true, true, true, true, true, true});
  for (std::size_t t = 0; t < dynamics.timesteps.size(); ++t) {
    const std::string timestep = io::format_number(dynamics.timesteps[t]);
    for (std::size_t tau = 0; tau < gains.H; ++tau) {
      const auto norms = gains.gain_norm.begin() + static_cast<std::ptrdiff_t>(gains.map_at(t, tau, 0));
      const auto radii = gains.radius.begin() + static_cast<std::ptrdiff_t>(gains.map_at(t, tau, 0));
      const auto L = static_cast<std::ptrdiff_t>(gains.L);
      for (std::size_t l = 0; l < gains.L; ++l)
        blocks.add_row({timestep, std::to_string(tau), number(gains.penalties[tau]), std::to_string(l),
                        analysis::map_label(dynamics.layers[l], dynamics.layers[l + 1]), number(gains.gain_norm[gains.map_at(t, tau, l)]),
                        number(gains.open_radius[gains.open_at(t, l)]), number(gains.radius[gains.map_at(t, tau, l)])});
      chunks.add_row({timestep, std::to_string(tau), number(gains.penalties[tau]), number(gains.feature_cost[gains.chunk_at(t, tau)]),
                      number(*std::max_element(norms, norms + L)), number(*std::max_element(radii, radii + L))});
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
  // ParameterError: --r-init, --r-final, --tau-r, --chunks, --q, --q-feature, --q-terminal, --lambda, then --setpoint, --control.
  analysis::check_wa_lqr_options(lqr);
  lqr.setpoint = analysis::parse_setpoint(setpoint);
  lqr.control = analysis::parse_control_map(control);
  if (files.size() != 2)
    throw UsageError(fmt::format("lqr: expected two files, BASIS.h5 and DYNAMICS.h5, not {} (see 'wam-separability lqr --help')", files.size()));
  if (values.count("output")) check_output_option(output, OutputKind::file);
  io::refuse_output_over_input("-o", output, {""}, files);
  containment.check();
  validate_result_files({files[1]}, kDynamicsFileKind, containment);
  validate_result_files({files[0]}, kBasisFileKind, containment);

  const auto dynamics = analysis::read_latent_dynamics(files[1]);
  analysis::StageQuery query = analysis::stage_query(dynamics);
  // lqr matches bases by perturbation and task only: a dynamics file fitted from one model's
  // trajectories may be paired with the bases of a dump of another name (a renamed export).
  query.model.clear();
  if (!perturbation.empty()) query.perturbation = perturbation;
  if (!task.empty()) query.task = task;
  const auto bases = analysis::read_stage_bases(files[0], query);
  const auto gains = analysis::compute_wa_lqr_gains(dynamics, bases, lqr);
  if (!output.empty()) {
    io::Metadata metadata = {{"tool", kToolVersion}, {"command", "lqr"}};
    for (auto& entry : analysis::gains_metadata(files[0], dynamics, query, lqr)) metadata.push_back(std::move(entry));
    io::write_hdf5_file(output, analysis::gains_document(dynamics, bases, gains, metadata));
  }
  fmt::print("{}", summary_text(dynamics, gains, markdown));
  fmt::print("\n{} timesteps x {} chunks x {} blocks, d_z = {}; |K|: spectral norm; cost v'P_0 v: the optimal cost of a unit "
             "deviation along v^z at stage 0 (times alpha^2); rho: spectral radius.\n",
             gains.T, gains.H, gains.L, dynamics.dz);
  return kExitOk;
}

}  // namespace wam::cli
