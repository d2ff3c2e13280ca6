#pragma once
// The contrast rows d = x+ - x- of one or several (task, layer, timestep) slabs of a dump, as a
// pca::RowBlockSource computed on the fly: pair k = (i, j) of analysis::contrast_pairs gives the R
// rows pos_rows[i, l, t, tau] - neg_rows[j, l, t, tau], tau = 0..R-1 (or the one row pos[i] - neg[j]
// where the dump has no unpooled rows). Memory is bounded by the budget, whatever the number of rows:
// three block buffers (d, the next block's d, and neg; pos is read into d and neg subtracted in
// place) of block_rows() x D floats, allocated once. The next block is read and subtracted while
// the current one is visited, on a background thread (for_each_block) or on one of the consumer's
// threads (for_each_block_with_prefetch). When every row fits in one block (two buffers), the rows
// are read once and kept for all later passes.
#include <cstdint>
#include <functional>
#include <vector>

#include "wamsep/contrast_slab.hpp"
#include "wamsep/dump_reader.hpp"
#include "wamsep/row_block_source.hpp"

namespace wam::analysis {

// Blocks above this many rows gain nothing (the GEMMs run at full speed on far fewer rows) and cost
// first-touch time (~11 us per fresh 4 KiB page on these machines), so larger budgets are not
// spent beyond it.
inline constexpr Eigen::Index kMaxStreamingBlockRows = 1024;

class ContrastRowSource final : public pca::RowBlockSource {
 public:
  // Throws InputError if the slabs mix widths D or name nothing. memory_bytes bounds the block
  // buffers: every row in one block if memory_bytes >= 2 x 4 x D x rows, else block rows =
  // memory_bytes / (3 x 4 x D), at least one sample's rows (R), at most kMaxStreamingBlockRows.
  ContrastRowSource(const io::DumpSet& dumps, std::vector<ContrastSlab> slabs, std::uint64_t memory_bytes = kDefaultBasisMemory);

  Eigen::Index rows() const override { return rows_; }
  Eigen::Index cols() const override { return dim_; }
  void for_each_block(const BlockVisitor& visit) const override;
  void for_each_block_with_prefetch(const PrefetchVisitor& visit) const override;

  Eigen::Index block_rows() const { return capacity_; }
  std::size_t block_count() const { return blocks_.size(); }
  std::uint64_t buffer_bytes() const;  // the block buffers, plus the pooled sets where rows are absent
  bool any_pooled() const;             // some slab has no unpooled rows: its rows are pooled pos - neg
  bool any_unpooled() const;
  int passes() const { return passes_; }  // complete passes made so far
  // Mean of the rows (the ActAdd vector), accumulated in double during the first complete pass;
  // makes a pass first if none has been made.
  const Eigen::VectorXd& mean_row() const;
  // Called after each block is visited with the number of rows in it (progress reporting).
  void set_on_block(std::function<void(Eigen::Index)> on_block) { on_block_ = std::move(on_block); }

 private:
  struct Slab {
    ContrastSlab where;
    std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
    std::int64_t rows_per_pair = 1;  // R, or 1 for pooled
    bool pooled = false;
  };
  struct Segment {
    std::size_t slab;
    std::int64_t first_pair, pair_count;
  };
  struct Block {
    std::vector<Segment> segments;
    Eigen::Index rows = 0;
  };

  void plan_blocks();
  void read_block(const Block& block, io::DumpSet::FiniteCheck check, float* pos) const;  // pos rows, and neg_
  [[noreturn]] void report_non_finite() const;  // a first pass summed a non-finite row: say where
  void read_pooled_slab(std::size_t slab) const;            // into pooled_pos_, pooled_neg_
  void subtract(const Block& block, bool accumulate, std::vector<float>& d_rows) const;  // d_rows (pos) -= neg_
  // d_rows = the block's rows d: pos read into it without the reader's non-finite scan, neg subtracted.
  void load_block(const Block& block, bool accumulate, std::vector<float>& d_rows) const;

  const io::DumpSet& dumps_;
  std::vector<Slab> slabs_;
  std::vector<Block> blocks_;
  Eigen::Index rows_ = 0, dim_ = 0, capacity_ = 0;
  mutable std::vector<float> neg_, d_, next_d_, pooled_pos_, pooled_neg_;
  mutable std::ptrdiff_t pooled_cached_ = -1;  // slab whose pooled sets are in pooled_pos_/neg_
  mutable bool d_holds_all_rows_ = false;      // single block already read and subtracted
  mutable Eigen::VectorXd row_sum_, mean_row_;
  mutable int passes_ = 0;
  std::function<void(Eigen::Index)> on_block_;
};

}  // namespace wam::analysis
