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

void append_padded(std::vector<double>& cells, const Eigen::VectorXd& values, std::size_t width) {
  for (Eigen::Index i = 0; i < values.size(); ++i) cells.push_back(values[i]);
  cells.insert(cells.end(), width - static_cast<std::size_t>(values.size()), 0.0);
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

io::ResultTable sweep_table(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                            const std::vector<TaskSet>& sets, const SweepResults& results, double alpha, TaskColumns columns) {
  std::vector<std::string> model, perturbation, task_a, task_b, pairing;
  std::vector<std::int64_t> layer, n_pos, n_neg, n_pairs, iterations, rank, components;
  std::vector<bool> converged;
  const std::size_t k = std::max<std::size_t>(table_components(results), 1);
  std::vector<double> timestep, hinge, accuracy, objective, gap, explained, cosine, w, b, scale;
  std::vector<std::string> null_kind, pca_method;
  std::vector<double> null_median, null_q05, p_value, cv_hinge, cv_accuracy;
  for (std::size_t s = 0; s < sets.size(); ++s) {
    const auto& group = groups[sets[s].group];
    const auto& file = dumps.file_of(dumps.entries()[group.entries.front()]);
    std::string rule;
    for (std::size_t e : sets[s].entries)
      rule += (rule.empty() ? "" : "+") + std::string(pairing_name(contrast_pairs(dumps.entries()[e]).rule));
    if (sets[s].entries.size() > (columns == TaskColumns::single ? 1u : 2u))
      throw std::logic_error(fmt::format("sweep_table: a set of {} tasks in a table of {}", sets[s].entries.size(),
                                         columns == TaskColumns::single ? "single tasks" : "pairs"));
    const std::string& first_task = dumps.entries()[sets[s].entries.front()].task;
    const std::string& second_task = dumps.entries()[sets[s].entries.back()].task;
    std::size_t slab = 0;
    for (int l : group.layer_positions)
      for (int t : group.timestep_positions) {
        const MetricResult& r = results.results[s][slab++];
        model.push_back(group.model);
        perturbation.push_back(group.perturbation);
        task_a.push_back(first_task);
        task_b.push_back(second_task);
        layer.push_back(file.layers[l]);
        timestep.push_back(file.timesteps[t]);
        n_pos.push_back(r.n_pos);
        n_neg.push_back(r.n_neg);
        n_pairs.push_back(r.n_pairs);
        pairing.push_back(rule);
        hinge.push_back(r.svm.mean_hinge);
        accuracy.push_back(r.svm.accuracy);
        objective.push_back(r.svm.objective);
        iterations.push_back(r.svm.iterations);
        converged.push_back(r.svm.converged);
        gap.push_back(r.svm.duality_gap);
        append_padded(explained, r.explained_variance_ratio, k);
        cosine.push_back(r.cos_pc1_mean_difference);
        append_padded(w, r.svm.w, k);
        b.push_back(r.svm.b);
        scale.push_back(r.scale);
        rank.push_back(r.pca_rank);
        components.push_back(r.components);
        pca_method.push_back(pca::pca_method_name(r.pca_method));
        null_kind.push_back(null_kind_name(r.null_kind));
        null_median.push_back(r.null_median);
        null_q05.push_back(r.null_q05);
        p_value.push_back(r.p_value);
        cv_hinge.push_back(r.cv_hinge);
        cv_accuracy.push_back(r.cv_accuracy);
      }
  }
  io::ResultTable table;
  table.add("model", "the model (the dump's model attribute)", model);
  table.add("perturbation", "the perturbation (/perturbations/<name> in the dump)", perturbation);
  if (columns == TaskColumns::single) {
    table.add("task", "the task", task_a);
  } else {
    table.add("task_a", "the first task of the pooled set", task_a);
    table.add("task_b", "the second task of the pooled set (= task_a: the task alone)", task_b);
  }
  table.add("layer", "the layer (a value of the dump's /layers)", layer);
  table.add("timestep", "the timestep (a value of the dump's /timesteps)", timestep);
  table.add("n_pos", "samples with the perturbation (D+)", n_pos);
  table.add("n_neg", "samples without it (D-)", n_neg);
  table.add("n_pairs", "contrastive pairs d_k = x+ - x-", n_pairs);
  table.add("pairing", "how the pairs were formed: explicit, by-index or cyclic (a pooled set: one per task, '+'-joined)", pairing);
  table.add("hinge_loss", "mean hinge loss of the linear SVM on the projected points: 0 = separable, about 1 = not", hinge);
  table.add("accuracy", "training accuracy of the SVM", accuracy);
  table.add("svm_objective", "the SVM's primal objective at its solution", objective);
  table.add("svm_iterations", "iterations of the SVM solver", iterations);
  table.add("svm_converged", "true when the SVM's relative duality gap reached its tolerance", converged);
  table.add("svm_duality_gap", "relative duality gap of the SVM's solution", gap);
  table.add("explained_variance_ratio", "fraction of the contrastive directions' energy along each principal direction (0 past the row's components)",
            explained, k);
  table.add("cos_pc1_mean_difference", "cosine of the first principal direction with the mean contrastive direction", cosine);
  table.add("w", "SVM weights on the principal coordinates of the scaled points (0 past the row's components)", w, k);
  table.add("b", "SVM bias", b);
  table.add("point_scale", "the factor the projected points were divided by (the point scaling)", scale);
  table.add("pca_rank", "numerical rank of the contrastive directions", rank);
  table.add("components", "principal directions this row used: k, or fewer where D or the rank is smaller", components);
  table.add("pca_method",
            "how the principal directions were computed (all exact): gram (P x P Gram matrix), covariance (D x D, more pairs "
            "than D) or krylov (matrix-free block Krylov, certified by its residuals; large P)",
            pca_method);
  if (has_null(results)) {
    const std::vector<double> q_value = benjamini_hochberg(p_value);
    std::vector<bool> beats_chance;
    for (double q : q_value) beats_chance.push_back(q <= alpha);
    table.add("null", "the chance level's relabelling: sign-flip (pairs share no sample) or label-permutation", null_kind);
    table.add("null_hinge_median", "median hinge loss of the relabelled copies: the chance level", null_median);
    table.add("null_hinge_q05", "5 % quantile of the relabelled copies' hinge loss", null_q05);
    table.add("p_value", "permutation p-value of hinge_loss: (1 + #{relabelled <= observed}) / (permutations + 1)", p_value);
    table.add("q_value", "Benjamini-Hochberg q-value of p_value over every row of this table", q_value);
    table.add("beats_chance", "true when q_value <= alpha (the options' significance level)", beats_chance);
  }
  if (has_held_out_loss(results)) {
    table.add("cv_hinge_loss", "held-out hinge loss over the cross-validation folds of the pairs", cv_hinge);
    table.add("cv_accuracy", "held-out accuracy over the cross-validation folds of the pairs", cv_accuracy);
  }
  return table;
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

io::ResultTable summary_table(const std::vector<SetSummary>& summaries) {
  io::ResultTable table;
  std::vector<std::string> model, perturbation, task;
  std::vector<double> first, best_block, final, best, best_timestep;
  std::vector<std::int64_t> first_layer, best_block_layer, final_layer, best_layer, converged, rows;
  std::vector<double> chance_cell, chance_best, best_p, best_block_p;
  for (const auto& s : summaries) {
    chance_cell.push_back(s.chance_cell), chance_best.push_back(s.chance_best);
    best_p.push_back(s.best_p_fwe), best_block_p.push_back(s.best_block_p_fwe);
    model.push_back(s.model), perturbation.push_back(s.perturbation), task.push_back(s.task);
    first.push_back(s.first), first_layer.push_back(s.first_layer);
    best_block.push_back(s.best_block), best_block_layer.push_back(s.best_block_layer);
    final.push_back(s.final), final_layer.push_back(s.final_layer);
    best.push_back(s.best), best_layer.push_back(s.best_layer), best_timestep.push_back(s.best_timestep);
    converged.push_back(s.converged), rows.push_back(s.rows);
  }
  table.add("model", "the model", model);
  table.add("perturbation", "the perturbation", perturbation);
  table.add("task", "the task", task);
  table.add("first_layer", "the first selected layer", first_layer);
  table.add("first_block_hinge", "hinge loss at the first layer, mean over the selected timesteps", first);
  table.add("best_block_layer", "the layer of the lowest mean-over-timesteps hinge loss", best_block_layer);
  table.add("best_block_hinge", "the lowest mean-over-timesteps hinge loss over the layers", best_block);
  table.add("final_layer", "the last selected layer", final_layer);
  table.add("final_block_hinge", "hinge loss at the last layer, mean over the selected timesteps", final);
  table.add("best_layer", "the layer of the single best (layer, timestep) cell", best_layer);
  table.add("best_timestep", "the timestep of the single best cell", best_timestep);
  table.add("best_hinge", "the hinge loss of the single best cell", best);
  table.add("converged_rows", "rows (cells) of the task whose SVM converged", converged);
  table.add("rows", "rows (layers x timesteps) of the task", rows);
  if (!summaries.empty() && summaries.front().has_null) {
    table.add("chance_hinge", "median over the cells of each cell's chance level (null_hinge_median)", chance_cell);
    table.add("chance_best_hinge", "median of the best-of-cells null: what picking the best cell reaches by chance", chance_best);
    table.add("best_p_fwe", "family-wise p-value of the best cell against the best cell of the same relabellings", best_p);
    table.add("best_block_p_fwe", "family-wise p-value of the best block against the best block of the same relabellings", best_block_p);
  }
  return table;
}

}  // namespace wam::analysis
