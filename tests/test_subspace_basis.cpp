// Steering subspace bases: the contrast rows are exactly x+ - x-, the memory budget and thread count
// change nothing, layer groups and pooled tasks stack the right rows, and the bases agree with an
// exact SVD; the CLI writes the documented file (checked by numpy) and rejects bad options.
#include <catch2/catch.hpp>
#include <filesystem>

#include "analysis/contrast_rows.hpp"
#include "analysis/pairing.hpp"
#include "wamsep/subspace_basis.hpp"
#include "analysis/synthetic_dump.hpp"
#include "cli_runner.hpp"
#include "io/dump_writer.hpp"

using namespace wam;
using RowMatrix = pca::RowMajorMatrixXf;

namespace {

std::string work_dir() {
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "test_subspace_basis";
  std::filesystem::create_directories(dir);
  return dir.string();
}

std::string synth_dump(int rows) {
  analysis::SyntheticDumpSpec spec;
  spec.tasks = 2;
  spec.layers = 3;
  spec.timesteps = 2;
  spec.pairs = 8;
  spec.rows = rows;
  spec.dim = 64;
  spec.groups = {{0}, {1}};
  spec.seed = 5;
  const std::string file = work_dir() + (rows > 0 ? "/rows.h5" : "/pooled.h5");
  analysis::write_synthetic_dump(file, spec);
  return file;
}

const std::string& rows_dump() {
  static const std::string path = synth_dump(16);
  return path;
}

const std::string& pooled_dump() {
  static const std::string path = synth_dump(0);
  return path;
}

// Explicit, shuffled pairs (runs of consecutive indices and jumps) and N+ != N-.
const std::string& explicit_pairs_dump() {
  static const std::string path = [] {
    const std::string file = work_dir() + "/explicit.h5";
    const int D = 8, R = 3, n_pos = 5, n_neg = 4;
    io::DumpWriter writer(file, "m", "action", {0, 4}, {0.0}, {});
    writer.add_task("camera", "task_0", n_pos, n_neg, D, R);
    for (int l = 0; l < 2; ++l)
      for (auto [side, n] : {std::pair{io::Side::pos, n_pos}, std::pair{io::Side::neg, n_neg}}) {
        std::vector<float> pooled(n * D, 0.f), rows(R * D);
        for (int s = 0; s < n; ++s) {
          for (int i = 0; i < R * D; ++i) rows[i] = float(std::sin(1.3 * i + 7 * s + 31 * l + (side == io::Side::pos ? 0.5 : 0)));
          writer.write_rows("camera", "task_0", side, s, l, 0, rows.data());
          for (int i = 0; i < R * D; ++i) pooled[s * D + i % D] += rows[i] / R;
        }
        writer.write_pooled("camera", "task_0", side, l, 0, pooled.data());
      }
    writer.write_pairs("camera", "task_0", {{1, 2}, {2, 3}, {3, 0}, {0, 1}, {4, 3}, {2, 2}});
    writer.commit();
    return file;
  }();
  return path;
}

// Every row of the slabs, built from the reader directly.
RowMatrix expected_rows(const io::DumpSet& dumps, const std::vector<analysis::ContrastSlab>& slabs) {
  std::vector<float> all;
  Eigen::Index D = 0;
  for (const auto& slab : slabs) {
    const auto& e = dumps.entries()[slab.entry];
    D = e.dim;
    const std::int64_t R = std::max<std::int64_t>(1, e.rows_per_sample);
    std::vector<float> pos(e.n_pos * R * D), neg(e.n_neg * R * D);
    if (e.rows_per_sample > 0) {
      dumps.read_rows(slab.entry, io::Side::pos, 0, e.n_pos, slab.layer_position, slab.timestep_position, pos.data());
      dumps.read_rows(slab.entry, io::Side::neg, 0, e.n_neg, slab.layer_position, slab.timestep_position, neg.data());
    } else {
      dumps.read_pooled(slab.entry, io::Side::pos, slab.layer_position, slab.timestep_position, pos.data());
      dumps.read_pooled(slab.entry, io::Side::neg, slab.layer_position, slab.timestep_position, neg.data());
    }
    for (auto [i, j] : analysis::contrast_pairs(e).pairs)
      for (std::int64_t x = 0; x < R * D; ++x) all.push_back(pos[i * R * D + x] - neg[j * R * D + x]);
  }
  return Eigen::Map<RowMatrix>(all.data(), static_cast<Eigen::Index>(all.size()) / D, D);
}

RowMatrix collect(const pca::RowBlockSource& source, std::vector<Eigen::Index>* block_sizes = nullptr) {
  RowMatrix rows(source.rows(), source.cols());
  Eigen::Index next = 0;
  source.for_each_block([&](const auto& block) {
    rows.middleRows(next, block.rows()) = block;
    next += block.rows();
    if (block_sizes) block_sizes->push_back(block.rows());
  });
  REQUIRE(next == source.rows());
  return rows;
}

// A budget that streams blocks of `rows` rows: three buffers (d, neg, the next block's d).
std::uint64_t budget_for_rows(Eigen::Index rows, Eigen::Index dim) { return 3 * sizeof(float) * rows * dim; }

// |V1' V2| is the identity up to rounding when the two span the same space, column by column.
double column_mismatch(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return 1.0 - (a.transpose() * b).diagonal().cwiseAbs().minCoeff();
}

}  // namespace

TEST_CASE("contrast rows are exactly x+ - x- for any block size, with unpooled rows, pooled sets and explicit pairs",
          "[basis]") {
  for (const std::string& path : {rows_dump(), explicit_pairs_dump(), pooled_dump()}) {
    const auto dumps = io::DumpSet::open({path});
    const auto& file = dumps.files()[0];
    std::vector<analysis::ContrastSlab> slabs;
    for (std::size_t e = 0; e < dumps.entries().size(); ++e)
      for (int l = 0; l < static_cast<int>(file.layers.size()); ++l) slabs.push_back({e, l, int(file.timesteps.size()) - 1});
    const RowMatrix expected = expected_rows(dumps, slabs);
    for (Eigen::Index block : {Eigen::Index(1), Eigen::Index(5), Eigen::Index(40), expected.rows()}) {
      INFO(path << " block budget " << block << " rows");
      const analysis::ContrastRowSource source(dumps, slabs, budget_for_rows(block, file.dim));
      CHECK(source.rows() == expected.rows());
      std::vector<Eigen::Index> sizes;
      const RowMatrix first = collect(source, &sizes), second = collect(source);
      CHECK(first == expected);
      CHECK(second == expected);  // a second pass (cached when one block) yields the same rows
      for (auto size : sizes) CHECK(size <= std::max<Eigen::Index>(source.block_rows(), 1));
      const Eigen::VectorXd mean = expected.cast<double>().colwise().mean().transpose();
      CHECK((source.mean_row() - mean).cwiseAbs().maxCoeff() <= 1e-6 * std::max(1.0, mean.cwiseAbs().maxCoeff()));
    }
  }
}

TEST_CASE("a budget below one sample still takes one sample per block", "[basis]") {
  const auto dumps = io::DumpSet::open({rows_dump()});
  const analysis::ContrastRowSource source(dumps, {{0, 1, 0}}, 1);
  CHECK(source.block_rows() == 16);
  CHECK(source.block_count() == 8);
  CHECK(source.buffer_bytes() == 3 * 16 * 64 * sizeof(float));  // d, neg and the next block's d
}

TEST_CASE("memory budget and thread count change nothing, and a small budget matches the in-memory path", "[basis]") {
  const auto dumps = io::DumpSet::open({rows_dump()});
  const std::vector<analysis::ContrastSlab> slabs = {{0, 1, 0}, {0, 2, 0}, {1, 2, 0}};
  const RowMatrix rows = expected_rows(dumps, slabs);
  pca::RandomizedSvdOptions svd;
  svd.k = 8;
  const auto in_memory = pca::randomized_svd(pca::MatrixRowBlockSource(rows, rows.rows()), svd);
  for (std::uint64_t budget : {std::uint64_t(1), budget_for_rows(37, 64), budget_for_rows(100, 64), std::uint64_t(1) << 30})
    for (int threads : {1, 2, 3}) {
      INFO("budget " << budget << " threads " << threads);
      svd.threads = threads;
      const analysis::ContrastRowSource source(dumps, slabs, budget);
      const auto result = pca::randomized_svd(source, svd);
      REQUIRE(result.singular_values.size() == 8);
      CHECK(result.rows == rows.rows());
      CHECK((result.singular_values - in_memory.singular_values).cwiseAbs().maxCoeff() <= 1e-6 * in_memory.singular_values[0]);
      CHECK(column_mismatch(result.V, in_memory.V) < 1e-6);
      CHECK(std::abs(result.total_squared_norm - in_memory.total_squared_norm) <= 1e-6 * in_memory.total_squared_norm);
    }
}

TEST_CASE("bases agree with an exact SVD, ActAdd is the mean row and e^z its projection", "[basis]") {
  const auto dumps = io::DumpSet::open({rows_dump()});
  const std::vector<analysis::ContrastSlab> slabs = {{0, 1, 1}, {1, 1, 1}};
  const Eigen::MatrixXd rows = expected_rows(dumps, slabs).cast<double>();
  const Eigen::BDCSVD<Eigen::MatrixXd> exact(rows, Eigen::ComputeThinV);
  for (int k : {4, 16}) {
    analysis::BasisJob job{"synthetic-wam", "camera", {0, 1}, {1}, 1, "task_0+task_1", "1", {1}, 1.0};
    analysis::BasisOptions options;
    options.svd.k = k;
    options.memory_bytes = budget_for_rows(50, 64);
    const auto basis = analysis::compute_subspace_basis(dumps, job, options);
    INFO("k " << k);
    CHECK(basis.n_rows == rows.rows());
    const Eigen::VectorXd s = exact.singularValues().head(k);
    CHECK(((basis.singular_values - s).array().abs() / s.array()).maxCoeff() < 1e-3);
    const Eigen::VectorXd cos = (basis.V.transpose() * exact.matrixV().leftCols(k)).jacobiSvd().singularValues();
    CHECK(cos.array().square().mean() > 1 - 1e-3);
    CHECK((basis.V.transpose() * basis.V - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff() < 1e-9);
    const Eigen::VectorXd mean = rows.colwise().mean().transpose();
    CHECK((basis.actadd - mean).cwiseAbs().maxCoeff() < 1e-6 * mean.cwiseAbs().maxCoeff());
    const Eigen::VectorXd projected_mean = (rows * basis.V).colwise().mean().transpose();  // mean of P d
    CHECK((basis.ez - projected_mean).norm() < 1e-6 * basis.ez_norm);
    CHECK(basis.vz.norm() == Approx(1.0).epsilon(1e-12));
    const double total = rows.squaredNorm();
    CHECK(basis.explained_variance_cumulative[k - 1] == Approx(s.squaredNorm() / total).epsilon(1e-4));
    for (Eigen::Index i = 1; i < k; ++i) CHECK(basis.explained_variance_cumulative[i] >= basis.explained_variance_cumulative[i - 1]);
  }
}

TEST_CASE("layer groups and pooled tasks stack the rows of all their slabs", "[basis]") {
  const auto dumps = io::DumpSet::open({rows_dump()});
  const auto groups = analysis::select_task_groups(dumps, {});
  const auto per_layer = analysis::plan_basis_jobs(dumps, groups, {}, false);
  CHECK(per_layer.size() == 2 * 3 * 2);
  const auto grouped = analysis::plan_basis_jobs(dumps, groups, {{0, 1}, {2}}, false);
  REQUIRE(grouped.size() == 2 * 2 * 2);
  CHECK(grouped[0].layer_label == "0-1");
  CHECK(grouped[2].layer_label == "2");
  const auto pooled = analysis::plan_basis_jobs(dumps, groups, {{0, 1, 2}}, true);
  REQUIRE(pooled.size() == 2);
  CHECK(pooled[0].task_label == "task_0+task_1");
  CHECK_THROWS_WITH(analysis::plan_basis_jobs(dumps, groups, {{0, 7}}, false),
                    Catch::Contains("layer_groups: layer 7 is not in /layers"));
  analysis::BasisOptions options;
  options.svd.k = 4;
  options.memory_bytes = budget_for_rows(20, 64);
  const auto group_basis = analysis::compute_subspace_basis(dumps, grouped[1], options);  // task_0, layers 0-1, t 1
  CHECK(group_basis.n_rows == 2 * 8 * 16);
  const RowMatrix rows = expected_rows(dumps, {{0, 0, 1}, {0, 1, 1}});
  const Eigen::VectorXd mean = rows.cast<double>().colwise().mean().transpose();
  CHECK((group_basis.actadd - mean).cwiseAbs().maxCoeff() < 1e-6 * mean.cwiseAbs().maxCoeff());
  const auto all = analysis::compute_subspace_basis(dumps, pooled[0], options);
  CHECK(all.n_rows == 2 * 3 * 8 * 16);
  CHECK(all.row_source == "rows");
}

TEST_CASE("basis CLI writes the documented HDF5 file (checked against numpy) and a summary table", "[basis]") {
  const std::string out = work_dir() + "/bases.h5";
  std::filesystem::remove(out);
  const CliResult result = run_cli("basis " + rows_dump() + " -k 6 --memory 20K --threads 2 --layer-groups 0-1,2 -o " + out);
  INFO(result.err);
  REQUIRE(result.exit_code == 0);
  CHECK(result.err.empty());
  // Only the "top n" columns that -k 6 reaches, and k itself: no column of "-" for 16 or 64.
  CHECK(result.out.find("top 3") != std::string::npos);
  CHECK(result.out.find("top 6") != std::string::npos);
  CHECK(result.out.find("top 16") == std::string::npos);
  CHECK(result.out.find("top 64") == std::string::npos);
  CHECK(result.out.find("the top 1 / 3 / 6 directions") != std::string::npos);
  CHECK(result.out.find("0-1") != std::string::npos);
  CHECK(result.out.find("q = 3, 4 passes") != std::string::npos);  // the recorded default is the library's
  const std::string check = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/basis_reference.py " +
                            rows_dump() + " " + out + " 6";
  CHECK(std::system(check.c_str()) == 0);
  const std::string pooled_out = work_dir() + "/bases_pooled.h5";
  const CliResult pooled = run_cli("basis " + pooled_dump() + " -k 3 --pool-tasks --timesteps 1 -o " + pooled_out);
  REQUIRE(pooled.exit_code == 0);
  CHECK(std::system((std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/basis_reference.py " + pooled_dump() +
                     " " + pooled_out + " 3").c_str()) == 0);
  // --threads changes no byte of the output.
  const std::string out1 = work_dir() + "/bases_t1.h5";
  REQUIRE(run_cli("basis " + rows_dump() + " -k 6 --memory 20K --threads 1 --layer-groups 0-1,2 -o " + out1).exit_code == 0);
  CHECK(read_whole_file(out1) == read_whole_file(out));
}

TEST_CASE("numerical rank: singular values above 1e-3 sigma_1, at most the number of rows", "[basis]") {
  const Eigen::VectorXd values = (Eigen::VectorXd(5) << 4.0, 1.0, 4.1e-3, 3.9e-3, 1e-4).finished();
  CHECK(analysis::numerical_rank(values, 100) == 3);  // the threshold is 1e-3 x sigma_1 = 4e-3
  CHECK(analysis::numerical_rank(values, 2) == 2);
  CHECK(analysis::numerical_rank(Eigen::VectorXd::Zero(4), 10) == 0);
  CHECK(analysis::numerical_rank(Eigen::VectorXd(), 10) == 0);
}

TEST_CASE("basis CLI: -k above the rank of the rows: a rank per basis, one warning line, recorded in OUT.h5", "[basis]") {
  // The pooled dump has 8 pairs and no unpooled rows: 8 rows of rank 8 per basis, 12 bases.
  const std::string out = work_dir() + "/bases_rank.h5";
  const CliResult result = run_cli("basis " + pooled_dump() + " -k 12 -o " + out);
  INFO(result.err);
  REQUIRE(result.exit_code == 0);
  const std::string line = "basis: 12 of 12 bases have rows of numerical rank < k = 12 (sigma_i > 0.001 sigma_1; lowest 8; "
                           "first: camera, task_0, layers 0, t 0, rank 8 from 8 rows): V's columns past a basis' rank are "
                           "arbitrary directions, not the data's (column 'rank', dataset 'rank' in OUT.h5)";
  CHECK(result.err == "wam-separability: warning: " + line + "\n");
  CHECK(result.out.find("rows  rank") != std::string::npos);
  CHECK(result.out.find("     8     8  ") != std::string::npos);
  // rank (dataset and /index column) against numpy's, the subspace checked on the first rank columns.
  CHECK(std::system((std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/basis_reference.py " + pooled_dump() +
                     " " + out + " 12").c_str()) == 0);
  const std::string attributes = work_dir() + "/bases_rank_attributes.txt";
  // rank_tolerance a number, warnings a list of strings (one here).
  REQUIRE(std::system((std::string(WAM_PYTHON) + " -c \"import h5py, sys; f = h5py.File(sys.argv[1], 'r'); "
                       "print(float(f.attrs['rank_tolerance']), *(w.decode() for w in f.attrs['warnings']), sep='\\n')\" " + out +
                       " > " + attributes).c_str()) == 0);
  CHECK(read_whole_file(attributes) == "0.001\n" + line + "\n");
  // At the rank: no warning, and the output says so.
  const CliResult at_rank = run_cli("basis " + pooled_dump() + " -k 8 -o " + out);
  CHECK(at_rank.exit_code == 0);
  CHECK(at_rank.err.empty());
  REQUIRE(std::system((std::string(WAM_PYTHON) + " -c \"import h5py, sys; f = h5py.File(sys.argv[1], 'r'); "
                       "print(len(f.attrs['warnings']))\" " + out + " > " + attributes)
                          .c_str()) == 0);
  CHECK(read_whole_file(attributes) == "0\n");  // an empty list
}

TEST_CASE("basis CLI: one-line errors naming the option or file", "[basis]") {
  const auto fails = [](const std::string& args, int code, const std::string& text) {
    const CliResult r = run_cli("basis " + args);
    INFO(args << " -> " << r.err);
    CHECK(r.exit_code == code);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find(text) != std::string::npos);
  };
  fails(rows_dump() + " -k 0", 2, "-k:");
  fails(rows_dump() + " -k 65", 2, "-k: 65 is more than the width D = 64");
  fails(rows_dump() + " --memory 12X", 2, "--memory: '12X'");
  fails(rows_dump() + " --memory 0", 2, "--memory");
  fails(rows_dump() + " --oversampling -1", 2, "--oversampling");
  fails(rows_dump() + " --power-iterations -2", 2, "--power-iterations");
  fails(rows_dump() + " --threads 0", 2, "--threads");
  fails(rows_dump() + " --layer-groups 5-2", 2, "--layer-groups");
  fails(rows_dump() + " --layer-groups 0-1 --layers 2", 2, "--layer-groups");
  fails(rows_dump() + " --layer-groups 0+3", 2, "--layer-groups: layer 3 is not in /layers");
  fails(rows_dump() + " --layer-groups 5-9", 2, "--layer-groups: the range 5-9 holds no layer of /layers");
  fails(rows_dump() + " --tasks task_7", 2, "--tasks: 'task_7'");
  fails(rows_dump() + " --bogus", 2, "bogus");
  fails(std::string(WAM_BINARY_DIR) + "/no_such_dump.h5", 1, "no_such_dump.h5");
}
