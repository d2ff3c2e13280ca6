#include "analysis/sweep_table.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <stdexcept>

#include "analysis/pairing.hpp"
#include "analysis/significance.hpp"
#include "wamsep/matrix_types.hpp"

namespace wam::analysis {
namespace {

// The widest row's number of principal directions, min(k, D): rows of dumps narrower than k
// (D < k) and rank-deficient rows use fewer, and their per-direction cells are padded with 0 (no
// variance, no weight) up to it.
std::size_t table_components(const SweepResults& results) {
  std::size_t k = 0;
  for (const auto& set : results.results)
    for (const auto& r : set) k = std::max(k, static_cast<std::size_t>(r.explained_variance_ratio.size()));
  return k;
}

}  // namespace

std::string task_set_name(const io::DumpSet& dumps, const TaskSet& set) {
  std::string name;
  for (std::size_t e : set.entries) name += (name.empty() ? "" : "+") + dumps.entries()[e].task;
  return name;
}

bool has_null(const SweepResults& results) {
  for (const auto& set : results.results)
    for (const auto& r : set) return !r.null_hinge.empty();
  return false;
}

bool has_held_out_loss(const SweepResults& results) {
  for (const auto& set : results.results)
    for (const auto& r : set) return !r.cv_fold.empty();
  return false;
}

namespace {

using SweepColumn = ColumnSpec<SweepRow>;

TableSchema<SweepRow> identity_schema(TaskColumns columns) {
  TableSchema<SweepRow> schema{
      {"model", "the model (the dump's model attribute)", +[](const SweepRow& r) { return *r.model; }},
      {"perturbation", "the perturbation (/perturbations/<name> in the dump)", +[](const SweepRow& r) { return *r.perturbation; }}};
  if (columns == TaskColumns::single) {
    schema.push_back({"task", "the task", +[](const SweepRow& r) { return *r.task_a; }});
  } else {
    schema.push_back({"task_a", "the first task of the pooled set", +[](const SweepRow& r) { return *r.task_a; }});
    schema.push_back({"task_b", "the second task of the pooled set (= task_a: the task alone)", +[](const SweepRow& r) { return *r.task_b; }});
  }
  schema.push_back({"layer", "the layer (a value of the dump's /layers)", +[](const SweepRow& r) { return r.layer; }});
  schema.push_back({"timestep", "the timestep (a value of the dump's /timesteps)", +[](const SweepRow& r) { return r.timestep; }});
  return schema;
}

Eigen::VectorXd svm_weights(const SweepRow& r) { return r.result->svm.w; }
Eigen::VectorXd explained_variance(const SweepRow& r) { return r.result->explained_variance_ratio; }

const TableSchema<SweepRow>& metric_schema() {
  static const TableSchema<SweepRow> schema{
      {"n_pos", "samples with the perturbation (D+)", +[](const SweepRow& r) { return r.result->n_pos; }},
      {"n_neg", "samples without it (D-)", +[](const SweepRow& r) { return r.result->n_neg; }},
      {"n_pairs", "contrastive pairs d_k = x+ - x-", +[](const SweepRow& r) { return r.result->n_pairs; }},
      {"pairing", "how the pairs were formed: explicit, by-index or cyclic (a pooled set: one per task, '+'-joined)",
       +[](const SweepRow& r) { return r.pairing; }},
      {"hinge_loss", "mean hinge loss of the linear SVM on the projected points: 0 = separable, about 1 = not",
       +[](const SweepRow& r) { return r.result->svm.mean_hinge; }},
      {"accuracy", "training accuracy of the SVM", +[](const SweepRow& r) { return r.result->svm.accuracy; }},
      {"svm_objective", "the SVM's primal objective at its solution", +[](const SweepRow& r) { return r.result->svm.objective; }},
      {"svm_iterations", "iterations of the SVM solver", +[](const SweepRow& r) { return std::int64_t{r.result->svm.iterations}; }},
      {"svm_converged", "true when the SVM's relative duality gap reached its tolerance",
       +[](const SweepRow& r) { return bool{r.result->svm.converged}; }},
      {"svm_duality_gap", "relative duality gap of the SVM's solution", +[](const SweepRow& r) { return r.result->svm.duality_gap; }},
      {"explained_variance_ratio",
       "fraction of the contrastive directions' energy along each principal direction (0 past the row's components)", &explained_variance},
      {"cos_pc1_mean_difference", "cosine of the first principal direction with the mean contrastive direction",
       +[](const SweepRow& r) { return r.result->cos_pc1_mean_difference; }},
      {"w", "SVM weights on the principal coordinates of the scaled points (0 past the row's components)", &svm_weights},
      {"b", "SVM bias", +[](const SweepRow& r) { return r.result->svm.b; }},
      {"point_scale", "the factor the projected points were divided by (the point scaling)", +[](const SweepRow& r) { return r.result->scale; }},
      {"pca_rank", "numerical rank of the contrastive directions", +[](const SweepRow& r) { return std::int64_t{r.result->pca_rank}; }},
      {"components", "principal directions this row used: k, or fewer where D or the rank is smaller",
       +[](const SweepRow& r) { return std::int64_t{r.result->components}; }},
      {"pca_method",
       "how the principal directions were computed (all exact): gram (P x P Gram matrix), covariance (D x D, more pairs "
       "than D) or krylov (matrix-free block Krylov, certified by its residuals; large P)",
       +[](const SweepRow& r) { return std::string(pca::pca_method_name(r.result->pca_method)); }},
      {"pca_gap",
       "relative gap (sigma_c - sigma_c+1) / sigma_c after the row's last principal direction c = components (1 where the "
       "rank ends before k, 0 at rank 0); below 1 / sqrt(n_pairs) the c-th direction is not determined by the data and "
       "only the loss is certified (docs/method.md, \"Flat spectra\")",
       +[](const SweepRow& r) { return r.result->pca_gap; }}};
  return schema;
}

const TableSchema<SweepRow>& null_schema() {
  static const TableSchema<SweepRow> schema{
      {"null", "the chance level's relabelling: sign-flip (pairs share no sample) or label-permutation",
       +[](const SweepRow& r) { return std::string(null_kind_name(r.result->null_kind)); }},
      {"null_hinge_median", "median hinge loss of the relabelled copies: the chance level", +[](const SweepRow& r) { return r.result->null_median; }},
      {"null_hinge_q05", "5 % quantile of the relabelled copies' hinge loss", +[](const SweepRow& r) { return r.result->null_q05; }},
      {"p_value", "permutation p-value of hinge_loss: (1 + #{relabelled <= observed}) / (permutations + 1)",
       +[](const SweepRow& r) { return r.result->p_value; }},
      {"q_value", "Benjamini-Hochberg q-value of p_value over every row of this table", +[](const SweepRow& r) { return r.q_value; }},
      {"beats_chance", "true when q_value <= alpha (the options' significance level)", +[](const SweepRow& r) { return r.beats_chance; }}};
  return schema;
}

const TableSchema<SweepRow>& held_out_schema() {
  static const TableSchema<SweepRow> schema{
      {"cv_hinge_loss", "held-out hinge loss over the cross-validation folds of the pairs", +[](const SweepRow& r) { return r.result->cv_hinge; }},
      {"cv_accuracy", "held-out accuracy over the cross-validation folds of the pairs", +[](const SweepRow& r) { return r.result->cv_accuracy; }}};
  return schema;
}

// paired-contrast statistics (steerability): wamsep/paired_contrast.hpp, docs/method.md
// ("Paired-contrast statistics"). In every row, after every other column.
const TableSchema<SweepRow>& contrast_schema() {
  static const TableSchema<SweepRow> schema{
      {"contrast_norm", "|m|, m = mean_k d_k over the row's pairs in all D dimensions (the ActAdd vector at gamma = 1)",
       +[](const SweepRow& r) { return r.result->contrast.mean_norm; }},
      {"contrast_consistency",
       "|m|^2 / mean_k |d_k|^2 in [0, 1]: 1 when every pair moved by the same vector, about 1/N for random signs",
       +[](const SweepRow& r) { return r.result->contrast.observed.consistency; }},
      {"contrast_effect_size",
       "cross-fitted paired effect size along m: each of min(5, N) folds (pair k in fold k mod 5) projected on the other "
       "folds' mean contrast; mean / s.d. of the N held-out projections",
       +[](const SweepRow& r) { return r.result->contrast.observed.effect_size; }},
      {"contrast_shift_to_spread", "|m| / s.d. of the clean samples along m / |m|",
       +[](const SweepRow& r) { return r.result->contrast.observed.shift_to_spread; }},
      {"contrast_p_consistency", "sign-flip p-value of contrast_consistency (and of contrast_norm)",
       +[](const SweepRow& r) { return r.result->contrast.p_consistency; }},
      {"contrast_p_effect_size", "sign-flip p-value of contrast_effect_size",
       +[](const SweepRow& r) { return r.result->contrast.p_effect_size; }},
      {"contrast_p_shift_to_spread", "sign-flip p-value of contrast_shift_to_spread (the clean samples held fixed)",
       +[](const SweepRow& r) { return r.result->contrast.p_shift_to_spread; }},
      {"contrast_null",
       "the scheme of the contrast p-values: exact (all 2^(N-1) sign vectors, N <= 13) or sequential (Besag-Clifford: "
       "stop at the 10th flip reaching the observed value, at most the maximum flips)",
       +[](const SweepRow& r) { return std::string(flip_scheme_name(r.result->contrast.scheme)); }},
      {"contrast_flips", "sign vectors evaluated for the contrast p-values",
       +[](const SweepRow& r) { return r.result->contrast.flips; }},
      {"contrast_note", "none, or why the contrast statistics hold stated values (fewer than 2 pairs, zero contrast)",
       +[](const SweepRow& r) { return r.result->contrast.note.empty() ? std::string("none") : r.result->contrast.note; }}};
  return schema;
}

std::string pairing_rules(const io::DumpSet& dumps, const TaskSet& set) {
  std::string rule;
  for (std::size_t e : set.entries)
    rule += (rule.empty() ? "" : "+") + std::string(pairing_name(contrast_pairs(dumps.entries()[e]).rule));
  return rule;
}

// The rows of every set, in the table's order (set, then layer, then timestep), q-values not yet set.
std::vector<SweepRow> sweep_rows(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const std::vector<TaskSet>& sets,
                                 const SweepResults& results, TaskColumns columns) {
  std::vector<SweepRow> rows;
  for (std::size_t s = 0; s < sets.size(); ++s) {
    const auto& group = groups[sets[s].group];
    const auto& file = dumps.file_of(dumps.entries()[group.entries.front()]);
    if (sets[s].entries.size() > (columns == TaskColumns::single ? 1u : 2u))
      throw std::logic_error(fmt::format("sweep_table: a set of {} tasks in a table of {}", sets[s].entries.size(),
                                         columns == TaskColumns::single ? "single tasks" : "pairs"));
    const std::string rule = pairing_rules(dumps, sets[s]);
    std::size_t slab = 0;
    for (int l : group.layer_positions)
      for (int t : group.timestep_positions)
        rows.push_back({&results.results[s][slab++], &group.model, &group.perturbation,
                        &dumps.entries()[sets[s].entries.front()].task, &dumps.entries()[sets[s].entries.back()].task, rule,
                        file.layers[l], file.timesteps[t]});
  }
  return rows;
}

}  // namespace

TableSchema<SweepRow> sweep_row_schema(TaskColumns columns, bool identity, bool null, bool held_out) {
  TableSchema<SweepRow> schema = identity ? identity_schema(columns) : TableSchema<SweepRow>{};
  schema.insert(schema.end(), metric_schema().begin(), metric_schema().end());
  if (null) schema.insert(schema.end(), null_schema().begin(), null_schema().end());
  if (held_out) schema.insert(schema.end(), held_out_schema().begin(), held_out_schema().end());
  schema.insert(schema.end(), contrast_schema().begin(), contrast_schema().end());
  return schema;
}

io::ResultTable sweep_table(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                            const std::vector<TaskSet>& sets, const SweepResults& results, double alpha, TaskColumns columns) {
  std::vector<SweepRow> rows = sweep_rows(dumps, groups, sets, results, columns);
  const bool null = has_null(results);
  if (null) {
    std::vector<double> p_values;
    for (const auto& row : rows) p_values.push_back(row.result->p_value);
    const std::vector<double> q_values = benjamini_hochberg(p_values);
    for (std::size_t r = 0; r < rows.size(); ++r) rows[r].q_value = q_values[r], rows[r].beats_chance = q_values[r] <= alpha;
  }
  const std::size_t k = std::max<std::size_t>(table_components(results), 1);
  return build_table(sweep_row_schema(columns, true, null, has_held_out_loss(results)), rows, k);
}

std::vector<io::Array> sweep_point_arrays(const SweepResults& results, bool keep_folds) {
  std::size_t n_points = 0, n_rows = 0;
  const std::size_t k = table_components(results);
  for (const auto& set : results.results)
    for (const auto& r : set) {
      n_points += static_cast<std::size_t>(r.points.rows());
      ++n_rows;
    }
  std::vector<float> points(n_points * k);
  std::vector<std::int64_t> labels, offsets{0};
  labels.reserve(n_points);
  offsets.reserve(n_rows + 1);
  for (const auto& set : results.results)
    for (const auto& r : set) {
      // Rows narrower than k keep zero coordinates beyond their own (the vector starts zeroed).
      Eigen::Map<pca::RowMajorMatrixXf, 0, Eigen::OuterStride<>> block(points.data() + labels.size() * k, r.points.rows(),
                                                                       r.points.cols(), Eigen::OuterStride<>(k));
      block = r.points;
      labels.insert(labels.end(), r.labels.begin(), r.labels.end());
      offsets.push_back(static_cast<std::int64_t>(labels.size()));
    }
  std::vector<io::Array> arrays;  // moved in: an initializer list would copy the megabytes of points
  arrays.push_back({"points", {labels.size(), k}, std::move(points),
                    "projected, scaled points of every row, stacked: row r owns points[point_offsets[r]:point_offsets[r + 1]] "
                    "(row r of /rows), one column per principal direction"});
  arrays.push_back({"labels", {labels.size()}, std::move(labels), "the SVM label of each point: +1 (D+) or -1 (D-)"});
  arrays.push_back({"point_offsets", {offsets.size()}, std::move(offsets),
                    "row r of /rows owns points[point_offsets[r]:point_offsets[r + 1]] (and the same labels)"});
  if (has_null(results)) {
    const std::size_t K = results.results.front().front().null_hinge.size();
    std::vector<double> null;
    std::vector<std::int64_t> null_labels;
    null.reserve(n_rows * K);
    for (const auto& set : results.results)
      for (const auto& r : set) {
        null.insert(null.end(), r.null_hinge.begin(), r.null_hinge.end());
        null_labels.insert(null_labels.end(), r.null_labels.begin(), r.null_labels.end());
      }
    arrays.push_back({"null_hinge", {n_rows, K}, std::move(null),
                      "hinge loss of each row (of /rows) on each of its relabelled copies (the chance level's samples)"});
    // Row r's permutation j: null_labels[K * point_offsets[r] + j * n_r : ... + n_r], n_r its points.
    if (!null_labels.empty())
      arrays.push_back({"null_labels", {null_labels.size()}, std::move(null_labels),
                        "labels of every relabelled copy: row r's copy j is null_labels[K * point_offsets[r] + j * n_r : + n_r] "
                        "(K copies, n_r the row's points)"});
  }
  if (keep_folds && has_held_out_loss(results)) {
    std::vector<std::int64_t> folds;
    for (const auto& set : results.results)
      for (const auto& r : set) folds.insert(folds.end(), r.cv_fold.begin(), r.cv_fold.end());
    arrays.push_back({"cv_fold", {folds.size()}, std::move(folds), "the cross-validation fold each point is held out in (aligned with points)"});
  }
  return arrays;
}

namespace {

// The chance level of a set's summary: the best-of-cells and best-of-blocks nulls, the same
// relabelling j in every (layer, timestep).
void summarize_chance(const std::vector<MetricResult>& cells, std::size_t L, std::size_t T, double best_block,
                      SetSummary& summary) {
  if (cells.empty() || cells.front().null_hinge.empty()) return;
  summary.has_null = true;
  std::vector<const std::vector<double>*> nulls;
  std::vector<double> medians;
  for (const auto& r : cells) nulls.push_back(&r.null_hinge), medians.push_back(r.null_median);
  const std::vector<double> best_cell_null = best_of_cells_null(nulls);
  summary.chance_cell = quantile(medians, 0.5);
  summary.chance_best = quantile(best_cell_null, 0.5);
  summary.best_p_fwe = permutation_p_value(best_cell_null, summary.best);
  const std::size_t K = best_cell_null.size();
  std::vector<std::vector<double>> blocks(L, std::vector<double>(K, 0.0));
  std::vector<const std::vector<double>*> block_nulls;
  for (std::size_t l = 0; l < L; ++l) {
    for (std::size_t t = 0; t < T; ++t)
      for (std::size_t j = 0; j < K; ++j) blocks[l][j] += cells[l * T + t].null_hinge[j] / static_cast<double>(T);
    block_nulls.push_back(&blocks[l]);
  }
  summary.best_block_p_fwe = permutation_p_value(best_of_cells_null(block_nulls), best_block);
  std::vector<double> mean_null(K, 0.0);
  double observed_mean = 0;
  for (const auto& r : cells) {
    observed_mean += r.svm.mean_hinge / static_cast<double>(cells.size());
    for (std::size_t j = 0; j < K; ++j) mean_null[j] += r.null_hinge[j] / static_cast<double>(cells.size());
  }
  summary.mean_p = permutation_p_value(mean_null, observed_mean);
}

}  // namespace

std::vector<SetSummary> summarize_sets(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                       const std::vector<TaskSet>& sets, const SweepResults& results) {
  std::vector<SetSummary> summaries;
  for (std::size_t s = 0; s < sets.size(); ++s) {
    const auto& group = groups[sets[s].group];
    const auto& file = dumps.file_of(dumps.entries()[group.entries.front()]);
    const std::size_t T = group.timestep_positions.size();
    SetSummary summary{group.model, group.perturbation, task_set_name(dumps, sets[s])};
    std::vector<double> layer_mean;
    summary.best = 1e300;
    for (std::size_t li = 0; li < group.layer_positions.size(); ++li) {
      double sum = 0;
      for (std::size_t ti = 0; ti < T; ++ti) {
        const auto& r = results.results[s][li * T + ti];
        sum += r.svm.mean_hinge;
        summary.converged += r.svm.converged ? 1 : 0;
        ++summary.rows;
        if (r.svm.mean_hinge < summary.best) {
          summary.best = r.svm.mean_hinge;
          summary.best_layer = file.layers[group.layer_positions[li]];
          summary.best_timestep = file.timesteps[group.timestep_positions[ti]];
        }
      }
      layer_mean.push_back(sum / static_cast<double>(T));
    }
    const auto best_block = std::min_element(layer_mean.begin(), layer_mean.end()) - layer_mean.begin();
    summarize_chance(results.results[s], group.layer_positions.size(), T, layer_mean[best_block], summary);
    summary.first = layer_mean.front();
    summary.first_layer = file.layers[group.layer_positions.front()];
    summary.final = layer_mean.back();
    summary.final_layer = file.layers[group.layer_positions.back()];
    summary.best_block = layer_mean[best_block];
    summary.best_block_layer = file.layers[group.layer_positions[best_block]];
    summaries.push_back(summary);
  }
  return summaries;
}

namespace {

const TableSchema<SetSummary>& summary_schema() {
  static const TableSchema<SetSummary> schema{
      {"model", "the model", +[](const SetSummary& s) { return s.model; }},
      {"perturbation", "the perturbation", +[](const SetSummary& s) { return s.perturbation; }},
      {"task", "the task", +[](const SetSummary& s) { return s.task; }},
      {"first_layer", "the first selected layer", +[](const SetSummary& s) { return std::int64_t{s.first_layer}; }},
      {"first_block_hinge", "hinge loss at the first layer, mean over the selected timesteps", +[](const SetSummary& s) { return s.first; }},
      {"best_block_layer", "the layer of the lowest mean-over-timesteps hinge loss",
       +[](const SetSummary& s) { return std::int64_t{s.best_block_layer}; }},
      {"best_block_hinge", "the lowest mean-over-timesteps hinge loss over the layers", +[](const SetSummary& s) { return s.best_block; }},
      {"final_layer", "the last selected layer", +[](const SetSummary& s) { return std::int64_t{s.final_layer}; }},
      {"final_block_hinge", "hinge loss at the last layer, mean over the selected timesteps", +[](const SetSummary& s) { return s.final; }},
      {"best_layer", "the layer of the single best (layer, timestep) cell", +[](const SetSummary& s) { return std::int64_t{s.best_layer}; }},
      {"best_timestep", "the timestep of the single best cell", +[](const SetSummary& s) { return s.best_timestep; }},
      {"best_hinge", "the hinge loss of the single best cell", +[](const SetSummary& s) { return s.best; }},
      {"converged_rows", "rows (cells) of the task whose SVM converged", +[](const SetSummary& s) { return s.converged; }},
      {"rows", "rows (layers x timesteps) of the task", +[](const SetSummary& s) { return s.rows; }}};
  return schema;
}

const TableSchema<SetSummary>& summary_null_schema() {
  static const TableSchema<SetSummary> schema{
      {"chance_hinge", "median over the cells of each cell's chance level (null_hinge_median)", +[](const SetSummary& s) { return s.chance_cell; }},
      {"chance_best_hinge", "median of the best-of-cells null: what picking the best cell reaches by chance",
       +[](const SetSummary& s) { return s.chance_best; }},
      {"best_p_fwe", "family-wise p-value of the best cell against the best cell of the same relabellings",
       +[](const SetSummary& s) { return s.best_p_fwe; }},
      {"best_block_p_fwe", "family-wise p-value of the best block against the best block of the same relabellings",
       +[](const SetSummary& s) { return s.best_block_p_fwe; }}};
  return schema;
}

}  // namespace

io::ResultTable summary_table(const std::vector<SetSummary>& summaries) {
  io::ResultTable table = build_table(summary_schema(), summaries);
  if (!summaries.empty() && summaries.front().has_null) table = build_table(summary_null_schema(), summaries, 1, std::move(table));
  return table;
}

}  // namespace wam::analysis
