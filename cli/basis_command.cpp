// wam-separability basis FILE... : rank-k steering subspace bases by streaming randomized SVD.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <set>

#include "wamsep/version.hpp"
#include "analysis/basis_file.hpp"
#include "wamsep/subspace_basis.hpp"
#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "cli/output_option.hpp"
#include "io/atomic_output.hpp"
#include "cli/option_groups.hpp"
#include "cli/option_lists.hpp"
#include "cli/progress.hpp"
#include "cli/rank_output.hpp"
#include "cli/text_table.hpp"
#include "wamsep/dump_reader.hpp"
#include "io/printable_text.hpp"

namespace wam::cli {
namespace {

constexpr int kLibraryPowerIterations = 3;  // pca/randomized_svd.cpp, kDefaultPowerIterations (recorded in the output)

const char* const kBasisUsage =
    "FILE... [-k 64] [-o OUT.h5] [options]\n\n"
    "Per (model, perturbation, task, layer or layer group, timestep): stacks the contrast rows\n"
    "d = x+ - x- (unpooled rows: row tau of pos sample i minus row tau of neg sample j, for every\n"
    "pair (i, j); a dump without rows contributes its pooled sets, one row per pair) and computes\n"
    "V (D x k), singular values, cumulative explained variance sigma_i^2 / ||A||_F^2 (uncentred),\n"
    "e^z = mean of V'd, v^z = e^z / |e^z| and the ActAdd vector a = mean of d.\n\n"
    "Memory: --memory bounds the row-block buffers. If every row of a basis fits in two buffers\n"
    "(d and neg: 2 x 4 x D bytes a row) they are read once and kept for all passes; otherwise\n"
    "three buffers (d, neg and the next block's d) stream blocks of budget / (3 x 4 x D bytes)\n"
    "rows, at least one sample's R rows, at most 1024. The randomized SVD keeps O(D x (k + p)) on\n"
    "top, whatever the number of rows; pooled sets (N x D) are read whole.\n"
    "Default 512M: with D = 2048 that is 1024-row blocks (24 MiB of buffers) for any number of rows.";


// "0-9,10-19,20-29": groups separated by ',', each an index, a range, or parts joined by '+'. A
// range selects the stored layers inside it (as --layers does); parts of a group may not overlap.
std::vector<std::vector<analysis::IndexRange>> parse_layer_groups(const std::string& text) {
  std::vector<std::vector<analysis::IndexRange>> groups;
  for (const auto& item : parse_name_list(text)) {
    std::vector<analysis::IndexRange> group;
    std::size_t start = 0;
    for (std::size_t plus; start <= item.size(); start = plus + 1) {
      plus = std::min(item.find('+', start), item.size());
      const auto part = parse_index_ranges(item.substr(start, plus - start), "--layer-groups");
      if (part.empty()) throw UsageError(fmt::format("--layer-groups: empty group in '{}'", text));
      group.insert(group.end(), part.begin(), part.end());
    }
    for (std::size_t i = 0; i < group.size(); ++i)
      for (std::size_t j = i + 1; j < group.size(); ++j)
        if (std::max(group[i].first, group[j].first) <= std::min(group[i].last, group[j].last))
          throw UsageError(fmt::format("--layer-groups: group '{}' names a layer twice", item));
    groups.push_back(std::move(group));
  }
  if (groups.empty()) throw UsageError("--layer-groups: expected groups like 0-9,10-19,20-29");
  return groups;
}

// The layer groups the jobs pool, as the summary labels them ("3+7,11,20+25+27").
std::vector<std::string> selected_layer_groups(const std::vector<analysis::BasisJob>& jobs) {
  std::vector<std::string> labels;
  for (const auto& job : jobs)
    if (std::find(labels.begin(), labels.end(), job.layer_label) == labels.end()) labels.push_back(job.layer_label);
  return labels;
}

// Every layer the groups pool, ascending.
std::vector<std::int64_t> layers_in_groups(const std::vector<analysis::BasisJob>& jobs) {
  std::set<std::int64_t> layers;
  for (const auto& job : jobs) layers.insert(job.layers.begin(), job.layers.end());
  return {layers.begin(), layers.end()};
}

std::string fraction_text(const analysis::SubspaceBasis& basis, Eigen::Index top) {
  const auto k = basis.explained_variance_cumulative.size();
  return top <= k ? fmt::format("{:.3f}", basis.explained_variance_cumulative[top - 1]) : "-";
}

// The "top n" columns of the summary: 1, 3, 16 and 64 directions where k reaches them, and k itself.
std::vector<Eigen::Index> summary_tops(int k) {
  std::vector<Eigen::Index> tops;
  for (Eigen::Index top : {1, 3, 16, 64})
    if (top <= k) tops.push_back(top);
  if (tops.empty() || tops.back() != k) tops.push_back(k);
  return tops;
}

std::string summary_text(const std::vector<analysis::BasisJob>& jobs, const std::vector<analysis::SubspaceBasis>& bases,
                         int k, bool markdown) {
  std::set<std::string> models;
  for (const auto& job : jobs) models.insert(job.model);
  const bool show_model = models.size() > 1;
  const auto tops = summary_tops(k);
  std::vector<std::string> header = {"perturbation", "task", "layers", "t", "rows", "rank"};
  for (auto top : tops) header.push_back(fmt::format("top {}", top));
  header.push_back("|e^z|");
  std::vector<bool> right(header.size(), true);
  right[0] = right[1] = false;
  if (show_model) header.insert(header.begin(), "model"), right.insert(right.begin(), false);
  TextTable table(header, right);
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    std::vector<std::string> row = {jobs[i].perturbation, jobs[i].task_label, jobs[i].layer_label,
                                    io::format_number(jobs[i].timestep), std::to_string(bases[i].n_rows), std::to_string(bases[i].rank)};
    for (auto top : tops) row.push_back(fraction_text(bases[i], top));
    row.push_back(fmt::format("{:.4g}", bases[i].ez_norm));
    if (show_model) row.insert(row.begin(), jobs[i].model);
    table.add_row(std::move(row));
  }
  return table.render(markdown);
}

// One line for the run when the rows of any basis have a numerical rank below k, or "" if none do.
std::string rank_warning(const std::vector<analysis::BasisJob>& jobs, const std::vector<analysis::SubspaceBasis>& bases, int k) {
  std::size_t count = 0, first = 0;
  Eigen::Index lowest = k;
  for (std::size_t i = 0; i < bases.size(); ++i) {
    if (bases[i].rank >= k) continue;
    if (count++ == 0) first = i;
    lowest = std::min(lowest, bases[i].rank);
  }
  if (count == 0) return "";
  const auto& job = jobs[first];
  return io::printable(fmt::format(
      "basis: {} of {} bases have rows of numerical rank < k = {} (sigma_i > {:g} sigma_1; lowest {}; first: {}, {}, layers {}, "
      "t {}, rank {} from {} rows): V's columns past a basis' rank are arbitrary directions, not the data's (column 'rank', "
      "dataset 'rank' in OUT.h5)",
      count, bases.size(), k, analysis::kRankTolerance, lowest, job.perturbation, job.task_label, job.layer_label,
      io::format_number(job.timestep), bases[first].rank, bases[first].n_rows));
}

// The basis command's options.
struct BasisCli {
  InputOptions input;
  SelectionOptions selected;
  ThreadsOption threads;
  std::string layer_groups_text, memory_text = "512M", output;
  analysis::BasisOptions basis;
  bool pool_tasks = false, markdown = false;

  void add_to(po::options_description& options) {
    input.add_files_to(options, true);
    selected.add_to(options, "layer indices and ranges, e.g. 0-9,27 (a range selects the stored layers inside it): one basis per "
                             "layer (default: all stored)");
    options.add_options()("layer-groups", po::value(&layer_groups_text),
        "pool the rows of several layers, real indices, e.g. 0-9,10-19,20-29 (',' between groups, '+' joins parts); a range "
        "pools the stored layers inside it")(
        "pool-tasks", po::bool_switch(&pool_tasks), "one basis per perturbation from all selected tasks' rows")(
        ",k", po::value(&basis.svd.k)->default_value(basis.svd.k), "rank k of each basis")(
        "oversampling", po::value(&basis.svd.oversampling)->default_value(basis.svd.oversampling), "oversampling p")(
        "power-iterations", po::value(&basis.svd.power_iterations)->default_value(basis.svd.power_iterations),
        fmt::format("power iterations q: at most q + 1 passes over the rows, fewer once the Krylov basis spans all D columns (-1: the library default, q = {})", kLibraryPowerIterations).c_str())(
        "seed", seed_value(basis.svd.seed, "--seed"), "random seed of the test matrix");
    threads.add_to(options);
    options.add_options()(
        "memory", po::value(&memory_text)->default_value(memory_text), "budget for the row-block buffers, e.g. 512M, 2G (K/M/G = 1024^n bytes)")(
        "output,o", po::value(&output), "write the bases to OUT.h5")(
        "markdown", po::bool_switch(&markdown), "print the summary as a Markdown table");
    input.add_containment_to(options);
  }
};

// OUT.h5's root attributes: the inputs, the selection and the options that determine the bases.
io::Metadata basis_metadata(const BasisCli& cli, const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                            const std::vector<analysis::BasisJob>& jobs, const std::vector<analysis::SubspaceBasis>& bases,
                            bool grouped, const std::string& warning) {
  const auto& svd = cli.basis.svd;
  io::Metadata metadata = {{"tool", kToolVersion}, {"command", "basis"}};
  cli.input.add_metadata(metadata);
  auto axes = SelectionOptions::selected_axes(dumps, groups);
  if (grouped) axes.layers = layers_in_groups(jobs);
  cli.selected.add_metadata(metadata, axes);
  const std::int64_t power_iterations = svd.power_iterations >= 0 ? svd.power_iterations : kLibraryPowerIterations;
  metadata.insert(metadata.end(), {
      {"layer_groups", cli.layer_groups_text.empty() ? std::string("none") : cli.layer_groups_text},
      {"layer_groups_selected", grouped ? io::Value(selected_layer_groups(jobs)) : io::Value("none")},
      {"pool_tasks", cli.pool_tasks},
      {"k", std::int64_t{svd.k}},
      {"oversampling", std::int64_t{svd.oversampling}},
      {"power_iterations", power_iterations},
      {"passes", std::int64_t{bases.empty() ? 0 : bases.front().passes}},
      {"seed", svd.seed},
      {"memory", cli.memory_text},
      {"memory_bytes", cli.basis.memory_bytes},
      {"rows", "d = x+ - x-: unpooled row tau of pos sample i minus row tau of neg sample j per pair (i, j); pooled sets where a dump has no rows"},
      {"pairing", "explicit pairs if present; by index if N+ = N-; else cyclic (k mod N+, k mod N-)"},
      {"explained_variance", "cumulative sigma_i^2 / ||A||_F^2, uncentred"},
      {"rank_tolerance", analysis::kRankTolerance},
      {"rank", "numerical rank of each basis' rows, at most k: singular values above rank_tolerance x sigma_1; V's columns past it are arbitrary"},
      {"warnings", warning.empty() ? std::vector<std::string>{} : std::vector<std::string>{warning}}});
  return metadata;
}

}  // namespace

int run_basis(const std::vector<std::string>& args) {
  BasisCli cli;
  po::options_description options("basis options");
  cli.add_to(options);
  po::variables_map values;
  if (!parse_options("basis", kBasisUsage, options, "files", args, values)) return kExitOk;
  auto& basis = cli.basis;
  basis.svd.threads = cli.threads.threads;
  const auto& svd = basis.svd;
  basis.memory_bytes = parse_memory_size(cli.memory_text);
  analysis::check_basis_options(basis);  // ParameterError: -k, --oversampling, --power-iterations, --threads
  cli.input.containment.check();
  const bool grouped = values.count("layer-groups") > 0;  // given, even as "": parse_layer_groups refuses an empty list
  if (grouped && values.count("layers")) throw UsageError("--layer-groups: give either --layers or --layer-groups, not both");
  const auto layer_groups = grouped ? parse_layer_groups(cli.layer_groups_text) : std::vector<std::vector<analysis::IndexRange>>{};
  const auto selection = cli.selected.selection();

  if (values.count("output")) check_output_option(cli.output, OutputKind::file);
  io::refuse_output_over_input("-o", cli.output, {""}, cli.input.files);
  const auto dumps = cli.input.open_dumps();
  for (const auto& file : dumps.files())
    if (svd.k > file.dim) throw UsageError(fmt::format("-k: {} is more than the width D = {} of {}", svd.k, file.dim, file.path));
  const auto groups = analysis::select_task_groups(dumps, selection);
  const auto jobs = analysis::plan_basis_jobs(dumps, groups, layer_groups, cli.pool_tasks);
  Progress progress("basis", "rows", "all passes");
  const auto bases = analysis::run_basis_sweep(
      dumps, jobs, basis, run_context(cli.threads.threads, [&](std::int64_t done, std::int64_t total) { progress.update(done, total); }));
  progress.finish();
  if (!this_rank_writes()) return kExitOk;  // rank 0 of an MPI job writes and prints

  const std::string warning = rank_warning(jobs, bases, svd.k);
  if (!warning.empty()) fmt::print(stderr, "wam-separability: warning: {}\n", warning);
  if (!cli.output.empty())
    io::write_hdf5_file(cli.output, analysis::basis_document(jobs, bases, basis_metadata(cli, dumps, groups, jobs, bases, !layer_groups.empty(), warning)));
  fmt::print("{}", summary_text(jobs, bases, svd.k, cli.markdown));
  fmt::print("\nvariance captured by the top {} directions: cumulative sigma_i^2 / ||A||_F^2 of the rows d "
             "(uncentred). k = {}, p = {}, q = {}, {} passes over the rows per basis.\n",
             fmt::join(summary_tops(svd.k), " / "), svd.k, svd.oversampling, svd.power_iterations >= 0 ? svd.power_iterations : kLibraryPowerIterations,
             bases.empty() ? 0 : bases.front().passes);
  return kExitOk;
}

}  // namespace wam::cli
