// The work split of a distributed job (analysis/work_split.hpp): each rank's share of slabs and
// row chunks, the bytes a rank sends back (every field, bit for bit), and the chunks of a basis
// (every row once, in order, fixed by the data). The MPI runs themselves are tests/mpi.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <limits>

#include "analysis/distributed_basis.hpp"
#include "analysis/pairing.hpp"
#include "analysis/result_bytes.hpp"
#include "analysis/synthetic_dump.hpp"
#include "analysis/work_split.hpp"

using namespace wam;

TEST_CASE("share_of gives contiguous shares in index order, the larger ones to the last ranks") {
  for (std::size_t count : {0u, 1u, 2u, 5u, 7u, 32u, 33u})
    for (int ranks = 1; ranks <= 9; ++ranks) {
      std::size_t next = 0;
      for (int rank = 0; rank < ranks; ++rank) {
        const auto [first, last] = analysis::share_of(count, rank, ranks);
        REQUIRE(first == next);
        REQUIRE(last >= first);
        REQUIRE((last - first == count / ranks || last - first == count / ranks + 1));
        if (rank + 1 < ranks) REQUIRE(last - first <= analysis::share_of(count, rank + 1, ranks).second - last);
        next = last;
      }
      REQUIRE(next == count);
    }
  REQUIRE(analysis::share_of(5, 2, 3) == std::pair<std::size_t, std::size_t>{3, 5});  // the last item: the last rank's
}

TEST_CASE("a MetricResult goes through the gather's bytes bit for bit") {
  analysis::MetricResult r;
  r.svm.w = Eigen::Vector3d(1.5, -0.25, std::numeric_limits<double>::quiet_NaN());
  r.svm.b = -3.0;
  r.svm.objective = 12.5;
  r.svm.mean_hinge = 0.125;
  r.svm.accuracy = 0.75;
  r.svm.duality_gap = 1e-12;
  r.svm.iterations = 17;
  r.svm.converged = true;
  r.explained_variance_ratio = Eigen::Vector3d(0.5, 0.25, 0.125);
  r.cos_pc1_mean_difference = 0.9;
  r.scale = 2.0;
  r.pca_rank = 3;
  r.components = 3;
  r.pca_method = pca::PcaMethod::krylov;  // not the default: a field the bytes dropped would read back as gram
  r.n_pairs = 4;
  r.n_pos = 5;
  r.n_neg = 6;
  r.points = Eigen::MatrixXf::Random(11, 3);
  r.labels = {1, -1, 1};
  r.null_kind = analysis::NullKind::label_permutation;
  r.null_hinge = {0.5, 0.75};
  r.null_median = 0.625;
  r.null_q05 = 0.5;
  r.p_value = 1.0 / 3;
  r.null_labels = {1, 1, -1};
  r.cv_hinge = 0.3;
  r.cv_accuracy = 0.6;
  r.cv_fold = {0, 1, 2};
  analysis::ByteWriter writer;
  analysis::write_metric_result(writer, r);
  analysis::write_metric_result(writer, analysis::MetricResult{});
  const std::string bytes = writer.take();
  analysis::ByteReader reader(bytes);
  const auto back = analysis::read_metric_result(reader);
  const auto empty = analysis::read_metric_result(reader);
  REQUIRE(reader.done());
  analysis::ByteWriter again;
  analysis::write_metric_result(again, back);
  analysis::write_metric_result(again, empty);
  REQUIRE(again.bytes() == bytes);  // every field, NaN included
  REQUIRE(back.points == r.points);
  REQUIRE(back.null_kind == r.null_kind);
  REQUIRE(back.pca_method == r.pca_method);
  REQUIRE(std::isnan(back.null_median) == false);
  REQUIRE(std::isnan(empty.p_value));
  analysis::ByteReader short_reader(bytes.substr(0, 40));
  REQUIRE_THROWS(analysis::read_metric_result(short_reader));
}

TEST_CASE("a SubspaceBasis goes through the gather's bytes bit for bit") {
  analysis::SubspaceBasis b;
  b.V = Eigen::MatrixXd::Random(6, 2);
  b.singular_values = Eigen::Vector2d(3, 1);
  b.explained_variance_cumulative = Eigen::Vector2d(0.9, 1.0);
  b.ez = Eigen::Vector2d(0.1, 0.2);
  b.vz = b.ez.normalized();
  b.ez_norm = b.ez.norm();
  b.rank = 2;
  b.actadd = Eigen::VectorXd::Random(6);
  b.total_squared_norm = 10;
  b.n_rows = 40;
  b.passes = 4;
  b.row_source = "rows+pooled";
  b.block_rows = 1024;
  analysis::ByteWriter writer;
  analysis::write_subspace_basis(writer, b);
  analysis::ByteReader reader(writer.bytes());
  const auto back = analysis::read_subspace_basis(reader);
  REQUIRE(reader.done());
  analysis::ByteWriter again;
  analysis::write_subspace_basis(again, back);
  REQUIRE(again.bytes() == writer.bytes());
  REQUIRE(back.row_source == "rows+pooled");
}

TEST_CASE("a basis' row chunks hold every row once, in order, whole pairs, at most kBasisChunkRows each") {
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "test_work_split";
  std::filesystem::create_directories(dir);
  analysis::SyntheticDumpSpec spec;
  spec.tasks = 2;
  spec.layers = 3;
  spec.timesteps = 1;
  spec.pairs = 30;
  spec.rows = 700;  // 21000 rows per (task, layer): each slab is cut, and chunks span slabs
  spec.dim = 20;
  spec.groups = {{0}, {1}};
  const std::string file = (dir / "rows.h5").string();
  analysis::write_synthetic_dump(file, spec);
  const auto dumps = io::DumpSet::open({file});
  const auto groups = analysis::select_task_groups(dumps, {});
  const auto jobs = analysis::plan_basis_jobs(dumps, groups, {{analysis::IndexRange::between(0, 2)}}, true);
  REQUIRE(jobs.size() == 1);
  const auto chunks = analysis::basis_chunks(dumps, jobs.front());
  std::vector<std::tuple<std::size_t, int, std::int64_t>> seen, expected;
  for (const auto& slab : jobs.front().slabs())
    for (std::int64_t p = 0; p < 30; ++p) expected.emplace_back(slab.entry, slab.layer_position, p);
  const std::int64_t pairs_per_chunk = analysis::kBasisChunkRows / 700;
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    std::int64_t pairs = 0;
    for (const auto& slab : chunks[c]) {
      REQUIRE(slab.pair_count >= 1);
      pairs += slab.pair_count;
      for (std::int64_t p = slab.first_pair; p < slab.first_pair + slab.pair_count; ++p)
        seen.emplace_back(slab.entry, slab.layer_position, p);
    }
    if (c + 1 < chunks.size()) REQUIRE(pairs == pairs_per_chunk);  // full: as many pairs as fit
    else REQUIRE(pairs <= pairs_per_chunk);
  }
  REQUIRE(seen == expected);
  REQUIRE(chunks.size() == static_cast<std::size_t>((180 + pairs_per_chunk - 1) / pairs_per_chunk));
  REQUIRE(chunks.size() > 1);
}
