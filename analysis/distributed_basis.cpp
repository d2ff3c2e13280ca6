#include "analysis/distributed_basis.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <map>
#include <optional>

#include "analysis/contrast_rows.hpp"
#include "analysis/pairing.hpp"
#include "analysis/result_bytes.hpp"
#include "analysis/work_split.hpp"
#include "pca/gram_operator_pass.hpp"

namespace wam::analysis {

std::vector<std::vector<ContrastSlab>> basis_chunks(const io::DumpSet& dumps, const BasisJob& job) {
  std::vector<std::vector<ContrastSlab>> chunks;
  std::vector<ContrastSlab> current;
  std::int64_t rows = 0;
  for (auto slab : job.slabs()) {
    const auto& entry = dumps.entries()[slab.entry];
    const auto pairs = static_cast<std::int64_t>(contrast_pairs(entry).pairs.size());
    const std::int64_t per_pair = std::max<std::int64_t>(1, entry.rows_per_sample);
    for (std::int64_t first = 0; first < pairs;) {
      std::int64_t fit = std::min(pairs - first, (kBasisChunkRows - rows) / per_pair);
      if (current.empty()) fit = std::max<std::int64_t>(fit, 1);  // a pair larger than a chunk is one
      if (fit == 0) {
        chunks.push_back(std::move(current));
        current.clear();
        rows = 0;
        continue;
      }
      slab.first_pair = first;
      slab.pair_count = fit;
      current.push_back(slab);
      rows += fit * per_pair;
      first += fit;
    }
  }
  if (!current.empty()) chunks.push_back(std::move(current));
  return chunks;
}

namespace {

std::int64_t chunk_rows(const io::DumpSet& dumps, const std::vector<ContrastSlab>& chunk) {
  std::int64_t rows = 0;
  for (const auto& slab : chunk) rows += slab.pair_count * std::max<std::int64_t>(1, dumps.entries()[slab.entry].rows_per_sample);
  return rows;
}

// What one pass sums over the rows of a chunk, or of a tree node's chunks.
struct Partial {
  Eigen::MatrixXd W;
  double squared_norm = 0.0;
  Eigen::VectorXd row_sum;
  Partial& operator+=(const Partial& other) {
    W += other.W;
    squared_norm += other.squared_norm;
    row_sum += other.row_sum;
    return *this;
  }
};

using Node = std::pair<std::size_t, std::size_t>;  // chunks [first, last)

// The nodes of the tree over [a, b) that lie whole in [lo, hi) and are not inside a larger one.
void covering_nodes(std::size_t a, std::size_t b, std::size_t lo, std::size_t hi, std::vector<Node>& out) {
  if (b <= lo || hi <= a || a >= b) return;
  if (lo <= a && b <= hi) {
    out.emplace_back(a, b);
    return;
  }
  const std::size_t m = (a + b) / 2;
  covering_nodes(a, m, lo, hi, out);
  covering_nodes(m, b, lo, hi, out);
}

// The sum of node [a, b) up the tree, its leaves (or whole nodes) from `leaf`.
template <class Leaf>
Partial tree_sum(std::size_t a, std::size_t b, const Leaf& leaf) {
  if (auto known = leaf(a, b)) return std::move(*known);
  const std::size_t m = (a + b) / 2;
  Partial sum = tree_sum(a, m, leaf);
  sum += tree_sum(m, b, leaf);
  return sum;
}

struct Progress {
  const std::function<void(std::int64_t, std::int64_t)>* report;
  std::int64_t done = 0, total = 0;
  void add(std::int64_t rows) {
    done += rows;
    if (*report) (*report)(std::min(done, total - 1), total);
  }
};

// A basis of several chunks, computed by every rank together.
SubspaceBasis chunked_basis(const io::DumpSet& dumps, const BasisJob& job, const std::vector<std::vector<ContrastSlab>>& chunks,
                            const BasisOptions& options, const WorkSplit& split, Progress& progress) {
  const std::size_t C = chunks.size();
  const auto [lo, hi] = share_of(C, split.rank(), split.ranks());
  std::vector<Node> mine;
  covering_nodes(0, C, lo, hi, mine);
  const Eigen::Index dim = dumps.entries()[job.entries.front()].dim;
  Eigen::Index rows = 0;
  bool any_pooled = false, any_unpooled = false;
  for (const auto& chunk : chunks) {
    rows += chunk_rows(dumps, chunk);
    for (const auto& slab : chunk) (dumps.entries()[slab.entry].rows_per_sample == 0 ? any_pooled : any_unpooled) = true;
  }
  // The first chunk is a full one: its blocks are the largest (only the last chunk can be smaller).
  const Eigen::Index block_rows = ContrastRowSource(dumps, chunks.front(), options.memory_bytes).block_rows();
  const auto& svd = options.svd;
  pca::GramOperatorPass gram(dim, std::min<Eigen::Index>(svd.k + svd.oversampling, dim), svd.threads);
  Eigen::VectorXd row_sum = Eigen::VectorXd::Zero(dim);
  int pass = 0;

  const auto apply = [&](const Eigen::Ref<const Eigen::MatrixXd>& Q, Eigen::Ref<Eigen::MatrixXd> W, double* squared_norm) {
    const bool first_pass = pass++ == 0;
    const auto chunk_partial = [&](std::size_t c) {
      ContrastRowSource source(dumps, chunks[c], options.memory_bytes);
      source.set_on_block([&](Eigen::Index n) { progress.add(n); });
      Partial partial{Eigen::MatrixXd(dim, Q.cols()), 0.0, Eigen::VectorXd::Zero(dim)};
      gram.apply(source, Q, partial.W, first_pass ? &partial.squared_norm : nullptr);
      if (first_pass) partial.row_sum = source.mean_row() * static_cast<double>(source.rows());
      return partial;
    };
    ByteWriter writer;
    try {
      for (const auto& [a, b] : mine) {
        const Partial node = tree_sum(a, b, [&](std::size_t x, std::size_t y) {
          return y - x == 1 ? std::optional<Partial>(chunk_partial(x)) : std::nullopt;
        });
        writer.matrix(node.W);
        writer.value(node.squared_norm);
        writer.matrix(node.row_sum);
      }
    } catch (...) {
      split.own_share_failed();
      throw;
    }
    std::map<Node, Partial> known;
    const auto gathered = split.all_gather(writer.take());
    for (int rank = 0; rank < split.ranks(); ++rank) {
      const auto [their_lo, their_hi] = share_of(C, rank, split.ranks());
      std::vector<Node> theirs;
      covering_nodes(0, C, their_lo, their_hi, theirs);
      ByteReader reader(gathered.at(static_cast<std::size_t>(rank)));
      for (const auto& node : theirs) {
        Partial partial;
        partial.W = reader.matrix<Eigen::MatrixXd>();
        partial.squared_norm = reader.value<double>();
        partial.row_sum = reader.matrix<Eigen::VectorXd>();
        known.emplace(node, std::move(partial));
      }
      if (!reader.done()) throw std::logic_error(fmt::format("basis: rank {} sent more than its chunks", rank));
    }
    Partial total = tree_sum(0, C, [&](std::size_t a, std::size_t b) {
      const auto it = known.find({a, b});
      return it == known.end() ? std::nullopt : std::optional<Partial>(std::move(it->second));
    });
    W = total.W;
    if (squared_norm) *squared_norm = total.squared_norm;
    if (first_pass) row_sum = total.row_sum;
    return rows;
  };
  const auto result = pca::randomized_svd(dim, rows, apply, svd);
  SubspaceBasis basis = describe_basis(result, row_sum / static_cast<double>(rows));
  basis.row_source = any_unpooled ? (any_pooled ? "rows+pooled" : "rows") : "pooled";
  basis.block_rows = block_rows;
  return basis;
}

}  // namespace

std::vector<SubspaceBasis> compute_subspace_bases_distributed(const io::DumpSet& dumps, const std::vector<BasisJob>& jobs,
                                                              const BasisOptions& options, const WorkSplit& split,
                                                              const std::function<void(std::int64_t, std::int64_t)>& report) {
  check_basis_options(options);
  const std::int64_t passes = (options.svd.power_iterations < 0 ? 3 : options.svd.power_iterations) + 1;  // an estimate
  std::vector<std::vector<std::vector<ContrastSlab>>> chunks;
  std::vector<std::size_t> whole;  // the jobs of one chunk, shared out like slabs
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    chunks.push_back(basis_chunks(dumps, jobs[j]));
    if (chunks.back().size() <= 1) whole.push_back(j);
  }
  const auto [first, last] = share_of(whole.size(), split.rank(), split.ranks());
  Progress progress{&report, 0, 0};
  for (std::size_t w = first; w < last; ++w)
    for (const auto& chunk : chunks[whole[w]]) progress.total += chunk_rows(dumps, chunk) * passes;
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    if (chunks[j].size() <= 1) continue;
    const auto [lo, hi] = share_of(chunks[j].size(), split.rank(), split.ranks());
    for (std::size_t c = lo; c < hi; ++c) progress.total += chunk_rows(dumps, chunks[j][c]) * passes;
  }
  progress.total = std::max<std::int64_t>(progress.total, 1);

  std::vector<SubspaceBasis> bases(jobs.size());
  try {
    for (std::size_t w = first; w < last; ++w)
      bases[whole[w]] = compute_subspace_basis(dumps, jobs[whole[w]], options, [&](Eigen::Index n) { progress.add(n); });
  } catch (...) {
    split.own_share_failed();
    throw;
  }
  for (std::size_t j = 0; j < jobs.size(); ++j)
    if (chunks[j].size() > 1) bases[j] = chunked_basis(dumps, jobs[j], chunks[j], options, split, progress);

  ByteWriter writer;
  for (std::size_t w = first; w < last; ++w) write_subspace_basis(writer, bases[whole[w]]);
  const auto gathered = split.all_gather(writer.take());
  for (int rank = 0; rank < split.ranks(); ++rank) {
    if (rank == split.rank()) continue;
    const auto [their_first, their_last] = share_of(whole.size(), rank, split.ranks());
    ByteReader reader(gathered.at(static_cast<std::size_t>(rank)));
    for (std::size_t w = their_first; w < their_last; ++w) bases[whole[w]] = read_subspace_basis(reader);
    if (!reader.done()) throw std::logic_error(fmt::format("basis: rank {} sent more bases than its share", rank));
  }
  if (report) report(progress.total, progress.total);
  return bases;
}

}  // namespace wam::analysis
