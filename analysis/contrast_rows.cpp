#include "analysis/contrast_rows.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <future>

#include "analysis/pairing.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {

ContrastRowSource::ContrastRowSource(const io::DumpSet& dumps, std::vector<ContrastSlab> slabs, std::uint64_t memory_bytes)
    : dumps_(dumps) {
  if (slabs.empty()) throw InputError("contrast rows: no (task, layer, timestep) slab selected");
  std::size_t pooled_pos = 0, pooled_neg = 0;
  for (const auto& where : slabs) {
    const auto& entry = dumps.entries().at(where.entry);
    if (dim_ == 0) dim_ = entry.dim;
    if (entry.dim != dim_)
      throw InputError(fmt::format("{}: {}: width D = {} differs from D = {} of the other slabs pooled with it",
                                   dumps.file_of(entry).path, entry.group_path, entry.dim, dim_));
    Slab slab{where, contrast_pairs(entry).pairs, std::max<std::int64_t>(1, entry.rows_per_sample), entry.rows_per_sample == 0};
    if (where.first_pair > 0 || where.pair_count >= 0) {
      const auto all = static_cast<std::int64_t>(slab.pairs.size());
      const std::int64_t first = std::min(where.first_pair, all);
      const std::int64_t count = where.pair_count < 0 ? all - first : std::min(where.pair_count, all - first);
      slab.pairs = std::vector<std::pair<std::int64_t, std::int64_t>>(slab.pairs.begin() + first, slab.pairs.begin() + first + count);
    }
    if (slab.pooled) {
      pooled_pos = std::max<std::size_t>(pooled_pos, entry.n_pos * entry.dim);
      pooled_neg = std::max<std::size_t>(pooled_neg, entry.n_neg * entry.dim);
    }
    rows_ += static_cast<Eigen::Index>(slab.pairs.size()) * slab.rows_per_pair;
    slabs_.push_back(std::move(slab));
  }
  if (rows_ == 0) throw InputError(fmt::format("{}: no contrast pairs in the selected slabs", dumps.file_of(dumps.entries()[slabs.front().entry]).path));
  std::int64_t max_rows_per_pair = 1;
  for (const auto& slab : slabs_) max_rows_per_pair = std::max(max_rows_per_pair, slab.rows_per_pair);
  const std::uint64_t row_bytes = sizeof(float) * static_cast<std::uint64_t>(dim_);
  const auto whole_rows = static_cast<Eigen::Index>(memory_bytes / (2 * row_bytes));   // d (pos first), neg: every row
  const auto stream_rows = static_cast<Eigen::Index>(memory_bytes / (3 * row_bytes));  // and the next block's d
  capacity_ = rows_ <= whole_rows ? rows_
                                  : std::max<Eigen::Index>(max_rows_per_pair, std::min(stream_rows, kMaxStreamingBlockRows));
  plan_blocks();
  const auto block_floats = static_cast<std::size_t>(capacity_ * dim_);
  neg_.resize(block_floats);
  d_.resize(block_floats);
  if (blocks_.size() > 1) next_d_.resize(block_floats);
  pooled_pos_.resize(pooled_pos);
  pooled_neg_.resize(pooled_neg);
}

void ContrastRowSource::plan_blocks() {
  Block block;
  for (std::size_t s = 0; s < slabs_.size(); ++s) {
    const auto& slab = slabs_[s];
    const auto pairs = static_cast<std::int64_t>(slab.pairs.size());
    for (std::int64_t first = 0; first < pairs;) {
      const std::int64_t fit = std::min<std::int64_t>(pairs - first, (capacity_ - block.rows) / slab.rows_per_pair);
      if (fit == 0) {
        blocks_.push_back(std::move(block));
        block = Block{};
        continue;
      }
      block.segments.push_back({s, first, fit});
      block.rows += fit * slab.rows_per_pair;
      first += fit;
    }
  }
  if (block.rows > 0) blocks_.push_back(std::move(block));
}

std::uint64_t ContrastRowSource::buffer_bytes() const {
  return sizeof(float) * ((blocks_.size() > 1 ? 3 : 2) * static_cast<std::uint64_t>(capacity_ * dim_) +
                           pooled_pos_.size() + pooled_neg_.size());
}

bool ContrastRowSource::any_pooled() const {
  return std::any_of(slabs_.begin(), slabs_.end(), [](const Slab& s) { return s.pooled; });
}

bool ContrastRowSource::any_unpooled() const {
  return std::any_of(slabs_.begin(), slabs_.end(), [](const Slab& s) { return !s.pooled; });
}

void ContrastRowSource::read_pooled_slab(std::size_t s) const {
  const auto& where = slabs_[s].where;
  dumps_.read_pooled(where.entry, io::Side::pos, where.layer_position, where.timestep_position, pooled_pos_.data());
  dumps_.read_pooled(where.entry, io::Side::neg, where.layer_position, where.timestep_position, pooled_neg_.data());
  pooled_cached_ = static_cast<std::ptrdiff_t>(s);
}

void ContrastRowSource::read_block(const Block& block, io::DumpSet::FiniteCheck check, float* pos) const {
  const auto D = static_cast<std::size_t>(dim_);
  std::size_t row = 0;
  for (const auto& segment : block.segments) {
    const auto& slab = slabs_[segment.slab];
    const auto& where = slab.where;
    const std::int64_t end = segment.first_pair + segment.pair_count;
    if (slab.pooled) {
      if (pooled_cached_ != static_cast<std::ptrdiff_t>(segment.slab)) read_pooled_slab(segment.slab);
      for (std::int64_t k = segment.first_pair; k < end; ++k, ++row) {
        std::copy_n(pooled_pos_.data() + slab.pairs[k].first * D, D, pos + row * D);
        std::copy_n(pooled_neg_.data() + slab.pairs[k].second * D, D, neg_.data() + row * D);
      }
      continue;
    }
    // One read per run of consecutive sample indices (every run, for pairs by index).
    const auto read_runs = [&](io::Side side, auto index_of, float* out) {
      for (std::int64_t k = segment.first_pair; k < end;) {
        std::int64_t last = k;
        while (last + 1 < end && index_of(slab.pairs[last + 1]) == index_of(slab.pairs[last]) + 1) ++last;
        dumps_.read_rows(where.entry, side, index_of(slab.pairs[k]), last - k + 1, where.layer_position,
                         where.timestep_position, out + (row + (k - segment.first_pair) * slab.rows_per_pair) * D,
                         check);
        k = last + 1;
      }
    };
    read_runs(io::Side::pos, [](const auto& pair) { return pair.first; }, pos);
    read_runs(io::Side::neg, [](const auto& pair) { return pair.second; }, neg_.data());
    row += static_cast<std::size_t>(segment.pair_count * slab.rows_per_pair);
  }
}

void ContrastRowSource::subtract(const Block& block, bool accumulate, std::vector<float>& d_rows) const {
  using Rows = Eigen::Map<pca::RowMajorMatrixXf>;
  using ConstRows = Eigen::Map<const pca::RowMajorMatrixXf>;
  const ConstRows neg(neg_.data(), block.rows, dim_);
  Rows d(d_rows.data(), block.rows, dim_);
  for (Eigen::Index r = 0; r < block.rows; ++r) {
    d.row(r) -= neg.row(r);
    if (accumulate) row_sum_ += d.row(r).transpose().cast<double>();
  }
}

void ContrastRowSource::load_block(const Block& block, bool accumulate, std::vector<float>& d_rows) const {
  read_block(block, io::DumpSet::FiniteCheck::deferred, d_rows.data());
  subtract(block, accumulate, d_rows);
}

void ContrastRowSource::for_each_block(const BlockVisitor& visit) const {
  for_each_block_with_prefetch([&](const Eigen::Ref<const pca::RowMajorMatrixXf>& block,
                                   const std::function<void()>& prepare_next) {
    std::future<void> next;  // the next block is read and subtracted while this one is visited
    if (prepare_next) next = std::async(std::launch::async, prepare_next);
    try {
      visit(block);
    } catch (...) {
      if (next.valid()) next.wait();
      throw;
    }
    if (next.valid()) next.get();
  });
}

void ContrastRowSource::for_each_block_with_prefetch(const PrefetchVisitor& visit) const {
  using ConstRows = Eigen::Map<const pca::RowMajorMatrixXf>;
  if (d_holds_all_rows_) {
    visit(ConstRows(d_.data(), rows_, dim_), {});
    if (on_block_) on_block_(rows_);
    ++passes_;
    return;
  }
  const bool first_pass = passes_ == 0;
  if (first_pass) row_sum_ = Eigen::VectorXd::Zero(dim_);
  // Unpooled rows are read without the reader's scan for non-finite values: the first pass sums
  // every row d in double, and a non-finite value anywhere makes that sum non-finite.
  load_block(blocks_.front(), first_pass, d_);
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    bool prepared = false;
    std::function<void()> prepare_next;
    if (b + 1 < blocks_.size()) prepare_next = [this, b, first_pass, &prepared] {
        prepared = true;
        load_block(blocks_[b + 1], first_pass, next_d_);  // after block b's: the row sum keeps its order
      };
    visit(ConstRows(d_.data(), blocks_[b].rows, dim_), prepare_next);
    if (prepare_next && !prepared) prepare_next();
    if (on_block_) on_block_(blocks_[b].rows);
    if (b + 1 < blocks_.size()) d_.swap(next_d_);
  }
  if (first_pass && !row_sum_.allFinite()) report_non_finite();
  if (first_pass) mean_row_ = row_sum_ / static_cast<double>(rows_);
  if (blocks_.size() == 1) {  // every row is in d_: later passes need no reads, and neg_ no memory
    d_holds_all_rows_ = true;
    std::vector<float>().swap(neg_);
  }
  ++passes_;
}

void ContrastRowSource::report_non_finite() const {
  for (const auto& block : blocks_) read_block(block, io::DumpSet::FiniteCheck::now, d_.data());  // throws the reader's message
  const auto& entry = dumps_.entries()[slabs_.front().where.entry];
  throw InputError(fmt::format("{}: {}: a contrast row d = pos - neg overflows float32; expected activations well "
                               "below 1e38 in magnitude",
                               dumps_.file_of(entry).path, entry.group_path));
}

const Eigen::VectorXd& ContrastRowSource::mean_row() const {
  if (passes_ == 0) for_each_block([](const auto&) {});
  return mean_row_;
}

}  // namespace wam::analysis
