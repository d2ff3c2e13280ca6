// wam-separability dynamics DUMP... BASIS.h5 -o DYNAMICS.h5 : WA-LQR's latent maps by least squares from a dump.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "wamsep/version.hpp"
#include "analysis/dump_dynamics.hpp"
#include "cli/command.hpp"
#include "cli/option_groups.hpp"
#include "cli/output_option.hpp"
#include "cli/text_table.hpp"
#include "io/atomic_output.hpp"
#include "io/printable_text.hpp"

namespace wam::cli {
namespace {

const char* const kDynamicsUsage =
    "DUMP... BASIS.h5 [-o DYNAMICS.h5] [options]\n\n"
    "The latent dynamics of WA-LQR without the model: per denoising timestep t and pair of consecutive selected\n"
    "layers (stage l -> l + 1), the least-squares map dz_{l+1} ~ A~_{l,t} dz_l, dz_l = V_l'(x_l - reference) in the\n"
    "coordinates of BASIS.h5 (a `basis` output of the same perturbation and task; several tasks: a --pool-tasks basis):\n"
    "  --samples pairs   (default) each contrast pair: x+_i - x-_j of the pooled activations, the same pair at both stages\n"
    "  --samples centred every pos and neg sample minus the clean (pos) mean\n"
    "solved by column-pivoting Householder QR, with ridge lambda = ridge tr(X'X) / d_z. Per map: R^2 (centred),\n"
    "leave-one-out R^2, relative residual, rank of the samples. Writes the dynamics file `lqr` reads\n"
    "(docs/dynamics-format.md; source = least-squares, z_nominal = V_l' mean of the clean samples, /fit/...).";

std::string number(double value) {
  if (std::isnan(value)) return "nan";  // fit_dump_dynamics refuses a NaN fit: never printed as a number
  return std::isfinite(value) ? fmt::format("{:.4g}", value) : (value < 0 ? "-inf" : "inf");
}

std::string summary_text(const analysis::DumpDynamics& fit, bool markdown) {
  const auto& d = fit.dynamics;
  TextTable table({"t", "map", "samples", "per d_z", "rank", "R^2", "LOO R^2", "residual", "|A~|", "rho(A~)"},
                  {true, false, true, true, true, true, true, true, true, true});
  for (std::size_t t = 0; t < d.timesteps.size(); ++t)
    for (std::size_t l = 0; l + 1 < d.layers.size(); ++l) {
      const auto& f = fit.fits[t][l];
      const double per = static_cast<double>(f.samples) / static_cast<double>(d.dz);
      table.add_row({io::format_number(d.timesteps[t]), fmt::format("{}->{}", d.layers[l], d.layers[l + 1]), std::to_string(f.samples),
                     fmt::format("{:.3g}{}", per, per < 2 ? " (few)" : ""), std::to_string(f.rank), number(f.r2), number(f.r2_loo),
                     number(f.residual), number(Eigen::JacobiSVD<Eigen::MatrixXd>(f.A).singularValues()(0)),
                     number(Eigen::EigenSolver<Eigen::MatrixXd>(f.A, false).eigenvalues().cwiseAbs().maxCoeff())});
    }
  return table.render(markdown);
}

// The stderr warnings: too few samples per unknown, samples that do not span the space, poor fits.
std::vector<std::string> fit_warnings(const analysis::DumpDynamics& fit) {
  const auto& d = fit.dynamics;
  std::vector<std::string> warnings;
  std::size_t poor = 0, total = 0, rank_short = 0;
  double lowest = INFINITY;
  std::string where;
  for (std::size_t t = 0; t < d.timesteps.size(); ++t)
    for (std::size_t l = 0; l + 1 < d.layers.size(); ++l) {
      const auto& f = fit.fits[t][l];
      ++total;
      if (f.rank < d.dz) ++rank_short;
      if (f.r2 < 0.5) ++poor;
      if (f.r2 < lowest) {
        lowest = f.r2;
        where = fmt::format("{}->{} at t {}", d.layers[l], d.layers[l + 1], io::format_number(d.timesteps[t]));
      }
    }
  if (fit.samples < 2 * d.dz)
    warnings.push_back(fmt::format("dynamics: {} samples per map for d_z = {} unknowns per row of A~ (fewer than 2 per unknown): the "
                                   "in-sample R^2 is optimistic, trust the leave-one-out R^2 (column 'LOO R^2', /fit/r2_loo)",
                                   fit.samples, d.dz));
  if (rank_short > 0)
    warnings.push_back(fmt::format("dynamics: in {} of {} maps the samples span fewer than d_z = {} directions (column 'rank'): the ridge "
                                   "alone sets A~ along the others",
                                   rank_short, total, d.dz));
  if (poor > 0)
    warnings.push_back(fmt::format("dynamics: {} of {} maps fit poorly (R^2 < 0.5; lowest {} for {}): the stage-to-stage response of "
                                   "these samples is far from linear in the basis coordinates",
                                   poor, total, number(lowest), where));
  return warnings;
}

// The dynamics are of one (model, perturbation) and two or more stages.
void check_one_group_of_stages(const std::vector<analysis::TaskGroup>& groups) {
  if (groups.size() != 1) {
    std::string names;
    for (const auto& g : groups) names += (names.empty() ? "" : ", ") + g.model + "/" + g.perturbation;
    throw UsageError(io::printable(fmt::format("--perturbations: the selection holds {} (model, perturbation)s ({}); a dynamics file is "
                                               "of one: choose one with --perturbations",
                                               groups.size(), names)));
  }
  if (groups.front().layer_positions.size() < 2)
    throw UsageError("--layers: the dynamics need two or more layers (the stages); the selection holds one");
}

void write_dynamics_file(const std::string& output, const InputOptions& input, const SelectionOptions& selected,
                         const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                         const std::string& basis_path, const std::string& samples, const analysis::DumpDynamicsOptions& fit_options,
                         const analysis::DumpDynamics& fit, const std::vector<std::string>& warnings) {
  io::Metadata metadata = {{"tool", kToolVersion}, {"command", "dynamics"}};
  input.add_metadata(metadata);
  metadata.emplace_back("basis_file", basis_path);
  selected.add_metadata(metadata, SelectionOptions::selected_axes(dumps, groups));
  metadata.insert(metadata.end(), {
      {"samples_kind", samples},
      {"samples_meaning", fit_options.samples == analysis::DynamicsSamples::pairs
                              ? "dz_l = V_l'(x+_i - x-_j): each contrast pair's pooled activations, the same pair at both stages"
                              : "dz_l = V_l'(x_l - mean of the clean (pos) samples): every pos and neg sample"},
      {"ridge", fit_options.ridge},
      {"ridge_meaning", "A~ minimises sum |dz_{l+1} - A~ dz_l|^2 + lambda |A~|_F^2, lambda = ridge tr(X'X) / d_z"},
      {"solver", "column-pivoting Householder QR of [X; sqrt(lambda) I] (Eigen ColPivHouseholderQR)"},
      {"tasks_used", fit.tasks},
      {"warnings", warnings}});
  io::write_hdf5_file(output, analysis::dynamics_document(fit, metadata));
}

}  // namespace

int run_dynamics(const std::vector<std::string>& args) {
  InputOptions input;
  SelectionOptions selected;
  std::vector<std::string> files;
  std::string output, samples = "pairs";
  double ridge = 0.0;
  bool markdown = false;
  po::options_description options("dynamics options");
  options.add_options()("files", po::value(&files)->multitoken(), "the dump files, then the basis file");
  selected.add_to(options, "layer indices and ranges, e.g. 0-9,27: the stages, two or more (default: all stored)");
  options.add_options()("samples", po::value(&samples)->default_value(samples),
                        "pairs (contrast pairs x+ - x-) or centred (every sample minus the clean mean)")(
      "ridge", number_value(&ridge), "ridge penalty, relative to the mean eigenvalue of X'X, 0 to 1e12 (0: plain least squares)")(
      "output,o", po::value(&output), "write the dynamics file DYNAMICS.h5")(
      "markdown", po::bool_switch(&markdown), "print the summary as a Markdown table");
  input.add_containment_to(options);
  po::variables_map values;
  if (!parse_options("dynamics", kDynamicsUsage, options, "files", args, values)) return kExitOk;
  analysis::DumpDynamicsOptions fit_options;
  if (samples == "pairs") fit_options.samples = analysis::DynamicsSamples::pairs;
  else if (samples == "centred") fit_options.samples = analysis::DynamicsSamples::centred;
  else throw UsageError(fmt::format("--samples: '{}' is not pairs or centred", samples));
  if (!(ridge >= 0 && ridge <= analysis::kMaxRidge))  // NaN fails it
    throw UsageError(fmt::format("--ridge: {} is not a number in [0, {:g}] (where the fit's arithmetic is exact)", ridge, analysis::kMaxRidge));
  fit_options.ridge = ridge;
  if (files.size() < 2)
    throw UsageError(fmt::format("dynamics: expected DUMP... BASIS.h5, {} file{} given (see 'wam-separability dynamics --help')",
                                 files.size(), files.size() == 1 ? "" : "s"));
  const std::string basis_path = files.back();
  input.files.assign(files.begin(), files.end() - 1);
  input.containment.check();
  const auto selection = selected.selection();
  if (values.count("output")) check_output_option(output, OutputKind::file);
  io::refuse_output_over_input("-o", output, {""}, files);

  const auto dumps = input.open_dumps();
  validate_result_files({basis_path}, kBasisFileKind, input.containment);
  const auto groups = analysis::select_task_groups(dumps, selection);
  check_one_group_of_stages(groups);
  const auto fit = analysis::fit_dump_dynamics(dumps, groups.front(), basis_path, fit_options);
  const auto warnings = fit_warnings(fit);
  for (const auto& warning : warnings) fmt::print(stderr, "wam-separability: warning: {}\n", io::printable(warning));

  if (!output.empty()) write_dynamics_file(output, input, selected, dumps, groups, basis_path, samples, fit_options, fit, warnings);
  fmt::print("{}", summary_text(fit, markdown));
  fmt::print("\n{} / {} / task {}: {} timesteps x {} maps, d_z = {}, {} samples ({}) per map ({} unknowns per row of A~, d_z^2 = {} in all), ridge {}.\n"
             "R^2: centred, in sample; LOO R^2: leave-one-out (what the map predicts for a sample it did not see); residual: "
             "|dz_{{l+1}} - A~ dz_l|_F / |dz_{{l+1}}|_F; |A~|: spectral norm; rho: spectral radius.\n",
             io::printable(fit.dynamics.model), io::printable(fit.dynamics.perturbation), io::printable(fit.dynamics.task),
             fit.dynamics.timesteps.size(), fit.dynamics.layers.size() - 1, fit.dynamics.dz, fit.samples, samples, fit.dynamics.dz,
             fit.dynamics.dz * fit.dynamics.dz, io::format_number(ridge));
  return kExitOk;
}

}  // namespace wam::cli
