#include "analysis/sweep_warnings.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/pairing.hpp"

namespace wam::analysis {

std::vector<std::string> sweep_warnings(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                        const std::vector<TaskSet>& sets, const SweepResults& results, int k) {
  std::vector<std::string> warnings;
  std::vector<std::string> few, cyclic;
  for (const auto& group : groups)
    for (std::size_t e : group.entries) {
      const auto& entry = dumps.entries()[e];
      const auto pairing = contrast_pairs(entry);
      const auto name = fmt::format("{}/{}/{}", group.model, group.perturbation, entry.task);
      if (static_cast<std::int64_t>(pairing.pairs.size()) < kFewPairs) few.push_back(fmt::format("{} ({})", name, pairing.pairs.size()));
      if (pairing.rule == PairingRule::cyclic) cyclic.push_back(fmt::format("{} ({} pos, {} neg)", name, entry.n_pos, entry.n_neg));
    }
  if (!few.empty())
    warnings.push_back(fmt::format(
        "fewer than {} pairs in {}: the PCA is fitted to the same few d_k that the SVM then separates, so the training "
        "loss is optimistic (0.000 is expected by chance at N <= 3); read it against null_hinge_median and p_value",
        kFewPairs, fmt::join(few, ", ")));
  if (!cyclic.empty())
    warnings.push_back(fmt::format("N+ != N- in {}: paired cyclically (k mod N+, k mod N-), so some samples serve in several "
                                   "pairs; the chance level permutes the labels instead of flipping pairs",
                                   fmt::join(cyclic, ", ")));
  std::size_t deficient = 0, flat = 0, rows = 0;
  for (std::size_t s = 0; s < sets.size(); ++s)
    for (const auto& r : results.results[s]) {
      ++rows;
      if (r.pca_rank < std::min<std::int64_t>(k, dumps.entries()[sets[s].entries.front()].dim)) ++deficient;
      if (r.pca_gap_flat) ++flat;
    }
  if (deficient > 0)
    warnings.push_back(fmt::format(
        "{} of {} rows have contrastive directions of rank < {} (a direction counts when its singular value exceeds "
        "2^-23 times the norm of the paired samples and 8 P eps of the Gram trace): they are measured in their "
        "pca_rank real directions only (column 'components')",
        deficient, rows, k));
  if (flat > 0)
    warnings.push_back(fmt::format(
        "{} of {} rows have a flat spectrum at their last principal direction (pca_gap < 1/sqrt(n_pairs), the spread "
        "resampling the pairs gives): that direction is not determined by the data, only the subspace's loss is "
        "(docs/method.md, \"Flat spectra\")",
        flat, rows));
  return warnings;
}

}  // namespace wam::analysis
