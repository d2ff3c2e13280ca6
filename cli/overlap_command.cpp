// wam-separability overlap DYNAMICS.h5... -o OUT : Fig. 6b, the overlap of the maps' top right singular subspaces.
#include <fmt/format.h>

#include "wamsep/version.hpp"
#include "analysis/dynamics_overlap.hpp"
#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "cli/output_option.hpp"
#include "cli/text_table.hpp"
#include "io/atomic_output.hpp"
#include "io/output_set.hpp"
#include "io/printable_text.hpp"

namespace wam::cli {
namespace {

const char* const kOverlapUsage =
    "DYNAMICS.h5... [--top 16] [--sources files|inputs] [--bases BASIS.h5] [-o OUT] [options]\n\n"
    "Per timestep t and map l (stage l -> l + 1): the top-r right singular vectors W of each source's A~_{l,t} and,\n"
    "for every pair of sources, the mean squared cosine of the principal angles between their spans (SVD of W_a' W_b):\n"
    "1 for the same directions, r / n on average for random r-dim subspaces of R^n (the chance level printed).\n"
    "Sources: each file's /A (--sources files, the default for several files: e.g. one file per task), or each\n"
    "per-input map of the files' /A_inputs (--sources inputs, the default for one file). Files of different tasks hold\n"
    "maps in different bases' coordinates: --bases BASIS.h5 (their basis output) lifts each W to activation space as\n"
    "V_l W and compares there; without it they are refused. The files' model, perturbation, layers and timesteps must\n"
    "match. -o OUT writes OUT.csv (a row per timestep, map and pair of sources), OUT.h5 and OUT.json.";

// The dynamics files, read and checked against the options: --top within every d_z, two or more
// sources, and one task's coordinates unless --bases lifts them.
std::vector<analysis::LatentDynamics> read_overlap_inputs(const std::vector<std::string>& files, const analysis::OverlapOptions& options,
                                                          const std::string& bases) {
  std::vector<analysis::LatentDynamics> dynamics;
  for (const auto& file : files) {
    dynamics.push_back(analysis::read_latent_dynamics(file));
    if (options.top > dynamics.back().dz)
      throw UsageError(io::printable(fmt::format("--top: {} is more than d_z = {} of {}", options.top, dynamics.back().dz, file)));
    if (options.sources == analysis::OverlapSources::inputs && !dynamics.back().A_inputs.empty() && files.size() == 1 &&
        dynamics.back().A_inputs.size() < 2)
      throw InputError(io::printable(fmt::format("{}: /A_inputs: holds one input; the overlap needs two or more", file)));
  }
  for (const auto& d : dynamics)
    if (bases.empty() && d.task != dynamics.front().task)
      throw InputError(io::printable(fmt::format(
          "{}: / attribute 'task': is '{}' but {}'s is '{}': their maps are in different bases' coordinates; give --bases BASIS.h5 "
          "(the basis output of both tasks) to compare them in activation space",
          d.path, d.task, dynamics.front().path, dynamics.front().task)));
  return dynamics;
}

void write_overlap_outputs(const std::string& output, const analysis::DynamicsOverlap& overlap, const std::vector<std::string>& files,
                           int top, const std::string& sources, const std::string& bases, const std::string& warning) {
  io::Metadata metadata = {{"tool", kToolVersion}, {"command", "overlap"}, {"files", files},
                           {"top", std::int64_t{top}}, {"sources", sources}, {"bases", bases.empty() ? std::string("none") : bases},
                           {"compared_in", overlap.lifted ? std::string("activation space (V_l W)") : std::string("latent coordinates")},
                           {"space_dim", std::int64_t{overlap.space_dim}}, {"chance", overlap.chance},
                           {"dynamics_model", overlap.model}, {"dynamics_perturbation", overlap.perturbation},
                           {"overlap", "mean squared cosine of the principal angles between the top-r right singular subspaces of two maps A~"},
                           {"warnings", warning.empty() ? std::vector<std::string>{} : std::vector<std::string>{warning}}};
  const auto table = analysis::overlap_table(overlap);
  const auto document = analysis::overlap_document(overlap);
  io::OutputSet set;
  set.csv(output + ".csv", table);
  set.hdf5(output + ".h5", table, metadata, &document);
  set.json(output + ".json", nullptr, metadata, {output + ".csv", output + ".h5"});
  set.write();
}

void print_overlap_summary(const analysis::DynamicsOverlap& overlap, int top, const std::string& sources, bool markdown) {
  TextTable summary({"t", "map", "sources", "mean overlap", "min", "max", "chance r/n"}, {true, false, true, true, true, true, true});
  const auto N = static_cast<Eigen::Index>(overlap.sources.size());
  for (std::size_t t = 0; t < overlap.timesteps.size(); ++t)
    for (std::size_t l = 0; l + 1 < overlap.layers.size(); ++l) {
      const Eigen::MatrixXd& m = overlap.overlap[t][l];
      double low = 1.0, high = 0.0;
      for (Eigen::Index a = 0; a < N; ++a)
        for (Eigen::Index b = 0; b < N; ++b)
          if (a != b) low = std::min(low, m(a, b)), high = std::max(high, m(a, b));
      summary.add_row({io::format_number(overlap.timesteps[t]), fmt::format("{}->{}", overlap.layers[l], overlap.layers[l + 1]),
                       std::to_string(N), fmt::format("{:.4f}", overlap.mean_off_diagonal[t][l]), fmt::format("{:.4f}", low),
                       fmt::format("{:.4f}", high), fmt::format("{:.4f}", overlap.chance)});
    }
  fmt::print("{}", summary.render(markdown));
  fmt::print("\noverlap: mean squared cosine of the principal angles between the top-{} right singular subspaces of A~, over the {} "
             "pair{} of different sources ({}); compared in {} (n = {}): chance r/n = {:.4f}.\n",
             top, N * (N - 1) / 2, N == 2 ? "" : "s", sources, overlap.lifted ? "activation space, lifted by the bases' V" : "the latent coordinates",
             overlap.space_dim, overlap.chance);
}

}  // namespace

int run_overlap(const std::vector<std::string>& args) {
  std::vector<std::string> files;
  std::string output, bases, sources;
  int top = 16;
  bool markdown = false;
  ContainmentOptions containment;
  po::options_description options("overlap options");
  options.add_options()("files", po::value(&files)->multitoken(), "the dynamics files")(
      "top", po::value(&top)->default_value(top), "r: the right singular vectors kept per map")(
      "sources", po::value(&sources), "files (each file's /A) or inputs (each per-input map of /A_inputs); default: inputs for one "
                                      "file, files for several")(
      "bases", po::value(&bases), "the basis output of the files' tasks: compare in activation space (needed when their tasks differ)")(
      "output,o", po::value(&output), "write OUT.csv, OUT.h5 and OUT.json (the options and what each file holds)")(
      "markdown", po::bool_switch(&markdown), "print the summary as a Markdown table");
  containment.add_to(options);
  po::variables_map values;
  if (!parse_options("overlap", kOverlapUsage, options, "files", args, values)) return kExitOk;
  if (files.empty()) throw UsageError("overlap: no dynamics file given (see 'wam-separability overlap --help')");
  analysis::OverlapOptions overlap_options;
  if (sources.empty()) sources = files.size() == 1 ? "inputs" : "files";
  if (sources == "files") overlap_options.sources = analysis::OverlapSources::files;
  else if (sources == "inputs") overlap_options.sources = analysis::OverlapSources::inputs;
  else throw UsageError(fmt::format("--sources: '{}' is not files or inputs", sources));
  if (overlap_options.sources == analysis::OverlapSources::files && files.size() < 2)
    throw UsageError("--sources: files compares two or more files' /A; one file given (--sources inputs compares its per-input maps)");
  if (top < 1) throw UsageError(fmt::format("--top: expected 1 or more singular vectors, got {}", top));
  overlap_options.top = top;
  overlap_options.bases_path = bases;
  const std::vector<std::string> suffixes = {".csv", ".h5", ".json"};
  output = output_prefix(output, suffixes);
  if (values.count("output")) check_output_option(output, OutputKind::prefix, suffixes);
  std::vector<std::string> inputs = files;
  if (!bases.empty()) inputs.push_back(bases);
  io::refuse_output_over_input("-o", output, suffixes, inputs);
  containment.check();
  validate_result_files(files, kDynamicsFileKind, containment);
  if (!bases.empty()) validate_result_files({bases}, kBasisFileKind, containment);

  const auto overlap = analysis::compute_dynamics_overlap(read_overlap_inputs(files, overlap_options, bases), overlap_options);
  std::string warning;
  if (!overlap.lifted && top >= overlap.dz)
    warning = fmt::format("overlap: --top {} >= d_z = {}: every map's top-{} right singular subspace is the whole latent space, so every "
                          "overlap is 1 whatever the maps; choose --top below d_z",
                          top, overlap.dz, top);
  if (!warning.empty()) fmt::print(stderr, "wam-separability: warning: {}\n", warning);
  if (!output.empty()) write_overlap_outputs(output, overlap, files, top, sources, bases, warning);
  print_overlap_summary(overlap, top, sources, markdown);
  return kExitOk;
}

}  // namespace wam::cli
