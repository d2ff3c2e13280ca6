#include "analysis/pairwise_tables.hpp"

#include <fmt/format.h>

#include "analysis/column_table.hpp"
#include "analysis/sweep_table.hpp"
#include "analysis/transfer_tables.hpp"

namespace wam::analysis {
namespace {

const char* summary_meaning(PairSummary summary) {
  switch (summary) {
    case PairSummary::best_cell: return "the lowest over layers x timesteps";
    case PairSummary::best_layer: return "the lowest over layers of the mean over timesteps";
    case PairSummary::mean: return "the mean over layers x timesteps";
  }
  return "";
}

// One (task, task) cell of a matrix under a summary.
struct PairCell {
  const PairwiseMatrix* m = nullptr;
  Eigen::Index i = 0, j = 0;
  PairSummary summary = PairSummary::best_cell;
};

struct PairColumnNames {
  const char* first;
  const char* second;
  const char* hinge;
  const char* first_description;
  const char* second_description;
};

// The columns of a summary table (cases: of OUT_pairs.csv, with where the summary is reached).
TableSchema<PairCell> pair_schema(PairSummary summary, const PairColumnNames& names, bool has_null, bool cases) {
  const std::string name = pair_summary_name(summary);
  TableSchema<PairCell> schema{
      {"model", "the model", +[](const PairCell& c) { return c.m->model; }},
      {"perturbation", "the perturbation", +[](const PairCell& c) { return c.m->perturbation; }},
      {names.first, names.first_description, +[](const PairCell& c) { return c.m->tasks[static_cast<std::size_t>(c.i)]; }},
      {names.second, names.second_description, +[](const PairCell& c) { return c.m->tasks[static_cast<std::size_t>(c.j)]; }},
      {names.hinge, fmt::format("pooled hinge loss of the two tasks' pairs ({} summary: {})", name, summary_meaning(summary)),
       +[](const PairCell& c) { return c.m->summary(c.summary)(c.i, c.j); }}};
  if (has_null)
    schema.push_back({"p_value", fmt::format("permutation p-value of that loss against its own chance level ({} summary)", name),
                      +[](const PairCell& c) { return c.m->summary_p(c.summary)(c.i, c.j); }});
  schema.push_back({"n_pairs", "contrastive pairs of the pooled set", +[](const PairCell& c) { return std::int64_t{c.m->n_pairs(c.i, c.j)}; }});
  if (cases && summary == PairSummary::best_layer)
    schema.push_back({"best_layer", "the best layer", +[](const PairCell& c) { return std::int64_t{c.m->best_layer_index(c.i, c.j)}; }});
  if (cases && summary == PairSummary::best_cell) {
    schema.push_back({"best_layer", "the layer of the best cell", +[](const PairCell& c) { return std::int64_t{c.m->best_cell_layer(c.i, c.j)}; }});
    schema.push_back({"best_timestep", "the timestep of the best cell", +[](const PairCell& c) { return c.m->best_cell_timestep(c.i, c.j); }});
  }
  // What hinge_loss is, on every row: predict --cases groups by it.
  if (cases)
    schema.push_back({"summary", "the summary hinge_loss is (predict --cases groups by it)",
                      +[](const PairCell& c) { return std::string(pair_summary_name(c.summary)); }});
  return schema;
}

// One row per (model, perturbation, task, task) of every matrix, in matrix order.
io::ResultTable pair_rows(const std::vector<PairwiseMatrix>& matrices, PairSummary summary, const PairColumnNames& names, bool cases) {
  std::vector<PairCell> cells;
  for (const auto& m : matrices)
    for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(m.tasks.size()); ++i)
      for (Eigen::Index j = 0; j < static_cast<Eigen::Index>(m.tasks.size()); ++j) cells.push_back({&m, i, j, summary});
  const bool has_null = !matrices.empty() && matrices.front().has_null;
  return build_table(pair_schema(summary, names, has_null, cases), cells);
}

// A K x K matrix's values (symmetric: storage order does not matter).
template <class Matrix>
auto square_values(const Matrix& values) {
  using T = std::conditional_t<std::is_integral_v<typename Matrix::Scalar>, std::int64_t, double>;
  return std::vector<T>(values.data(), values.data() + values.size());
}

}  // namespace

std::vector<MatrixArray> pairwise_matrix_arrays(const PairwiseMatrix& m) {
  const auto K = static_cast<std::uint64_t>(m.tasks.size());
  const std::vector<std::string> square{"tasks", "tasks"};
  std::vector<MatrixArray> arrays{
      {{"", "tasks", {K}, m.tasks, "the tasks: the labels of the task axes of this group's matrices", {}}},
      {{"", "layers", {m.layers.size()}, std::vector<std::int64_t>(m.layers.begin(), m.layers.end()),
        "the layers: the labels of the layer axis of hinge", {}}},
      {{"", "timesteps", {m.timesteps.size()}, m.timesteps, "the timesteps: the labels of the timestep axis of hinge", {}}},
      {{"", "hinge", {K, K, m.layers.size(), m.timesteps.size()}, m.hinge,
        "pooled hinge loss of tasks[i] and tasks[j] (i = j: the task alone) at layers[l], timesteps[t]",
        {"tasks", "tasks", "layers", "timesteps"}}},
      {{"", "best_layer_hinge", {K, K}, square_values(m.best_layer),
        "pooled hinge loss, best-layer summary: the lowest over layers of the mean over timesteps", square}},
      {{"", "best_layer_index", {K, K}, square_values(m.best_layer_index), "the layer (a value of layers) where best_layer_hinge is reached",
        square}},
      {{"", "mean_hinge", {K, K}, square_values(m.mean), "pooled hinge loss, mean over layers x timesteps", square}},
      {{"", "best_cell_hinge", {K, K}, square_values(m.best_cell), "pooled hinge loss, best-cell summary: the lowest over layers x timesteps",
        square}},
      {{"", "best_cell_layer", {K, K}, square_values(m.best_cell_layer), "the layer (a value of layers) where best_cell_hinge is reached",
        square},
       false},
      {{"", "best_cell_timestep", {K, K}, square_values(m.best_cell_timestep), "the timestep where best_cell_hinge is reached", square},
       false},
      {{"", "n_pairs", {K, K}, square_values(m.n_pairs), "contrastive pairs of the pooled set", square}, false}};
  if (m.has_null)
    for (const auto which : {PairSummary::best_cell, PairSummary::best_layer, PairSummary::mean}) {
      const std::string name = pair_summary_name(which);
      arrays.push_back({{"", name + "_p", {K, K}, square_values(m.summary_p(which)),
                         fmt::format("permutation p-value of the {} summary against its own chance level", name), square}});
    }
  return arrays;
}

io::ResultTable pair_cases_table(const std::vector<PairwiseMatrix>& matrices, PairSummary summary) {
  return pair_rows(matrices, summary,
                   {"source_task", "target_task", "hinge_loss", "the task whose directions would steer",
                    "the task steered (= source_task: the task alone)"},
                   true);
}

PairwiseTables pairwise_tables(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, double alpha, const PairwiseRun& run) {
  PairwiseTables tables;
  tables.rows = sweep_table(dumps, groups, run.sets, run.results, alpha, TaskColumns::pair);
  const PairColumnNames names{"task_a", "task_b", "pooled_hinge_loss", "the first task", "the second task (= task_a: the task alone)"};
  tables.best_layer = pair_rows(run.matrices, PairSummary::best_layer, names, false);
  tables.mean = pair_rows(run.matrices, PairSummary::mean, names, false);
  tables.best_cell = pair_rows(run.matrices, PairSummary::best_cell, names, false);
  tables.pairs = pair_cases_table(run.matrices, PairSummary::best_cell);
  const auto transfer = transfer_rows(dumps, groups, run);
  const auto links = transfer_links(transfer, alpha, kDefaultTransferResidual);
  const auto transfer_sets = transfer_groups(links);
  tables.transfer = transfer_table(transfer);
  tables.transfer_groups = transfer_group_table(transfer_sets, links);
  tables.transfer_text = transfer_group_text(transfer_sets, links, alpha, kDefaultTransferResidual);
  auto& document = tables.matrices;
  for (const auto& m : run.matrices) {
    // Names as given: a model holding '/' nests deeper, so the group also names its model and perturbation.
    const std::string base = "/pairwise/" + m.model + "/" + m.perturbation;
    document.group(base);
    document.attribute(base, "model", m.model);
    document.attribute(base, "perturbation", m.perturbation);
    for (auto& array : pairwise_matrix_arrays(m))
      if (array.in_file)
        document.dataset(base, std::move(array.dataset.name), std::move(array.dataset.shape), std::move(array.dataset.values),
                         std::move(array.dataset.description), std::move(array.dataset.axes));
  }
  return tables;
}

}  // namespace wam::analysis
