// Task groups: complete linkage on hand-made matrices, and exact recovery of planted groups on
// synth dumps of several shapes (adjusted Rand index 1), singletons where nothing is shared.
#include <catch2/catch.hpp>
#include <filesystem>
#include <limits>

#include "wamsep/metric_sweep.hpp"
#include "wamsep/pairwise.hpp"
#include "analysis/synthetic_dump.hpp"
#include "wamsep/task_grouping.hpp"
#include "wamsep/dump_reader.hpp"

using namespace wam;

TEST_CASE("complete linkage keeps every pair of a group below the threshold", "[groups]") {
  // 0-1-2 chain: 0~1 and 1~2 are close but 0~2 is not: complete linkage must not chain them.
  Eigen::MatrixXd m(4, 4);
  m << 0.0, 0.1, 0.6, 0.7,
       0.1, 0.0, 0.1, 0.7,
       0.6, 0.1, 0.0, 0.7,
       0.7, 0.7, 0.7, 0.0;
  const auto set = analysis::group_tasks(m, 0.25);
  REQUIRE(set.groups.size() == 3);
  CHECK(set.groups[0] == std::vector<int>{0, 1});
  CHECK(set.groups[1] == std::vector<int>{2});
  CHECK(set.groups[2] == std::vector<int>{3});
  CHECK(set.max_within[0] == 0.1);
}

TEST_CASE("an infinite threshold puts every task in one group", "[groups]") {
  // Once one cluster is left there is no pair to merge: it must stop there (it once merged the
  // last cluster with itself, an erase past the end).
  Eigen::MatrixXd m(3, 3);
  m << 0.0, 0.9, 0.8,
       0.9, 0.0, 0.7,
       0.8, 0.7, 0.0;
  const auto set = analysis::group_tasks(m, std::numeric_limits<double>::infinity());
  REQUIRE(set.groups.size() == 1);
  CHECK(set.groups[0] == std::vector<int>{0, 1, 2});
}

TEST_CASE("the source task has the lowest mean pooled loss to the other members", "[groups]") {
  Eigen::MatrixXd m(3, 3);
  m << 0.05, 0.20, 0.10,
       0.20, 0.02, 0.15,
       0.10, 0.15, 0.04;
  const auto set = analysis::group_tasks(m, 0.25);
  REQUIRE(set.groups.size() == 1);
  CHECK(set.sources[0] == 2);  // mean 0.125 against 0.15 (task 0) and 0.175 (task 1)
}

TEST_CASE("tasks not separable on their own stay singletons", "[groups]") {
  Eigen::MatrixXd m = Eigen::MatrixXd::Constant(3, 3, 0.1);
  m(2, 2) = 0.9;
  const auto set = analysis::group_tasks(m, 0.25);
  REQUIRE(set.groups.size() == 2);
  CHECK(set.groups[0] == std::vector<int>{0, 1});
  CHECK(set.groups[1] == std::vector<int>{2});
}

TEST_CASE("adjusted Rand index", "[groups]") {
  CHECK(analysis::adjusted_rand_index({0, 0, 1, 1}, {5, 5, 7, 7}) == 1.0);
  CHECK(analysis::adjusted_rand_index({0, 0, 1, 1}, {0, 1, 0, 1}) < 0.0);
  CHECK(analysis::adjusted_rand_index({0, 0, 0, 1, 1, 2}, {0, 0, 1, 1, 2, 2}) == Approx(0.0740740741).epsilon(1e-6));  // sklearn.metrics.adjusted_rand_score
}

namespace {

double recovered_ari(const analysis::SyntheticDumpSpec& spec, const std::string& name, analysis::TaskGroupSet* out = nullptr) {
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "test_task_grouping";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  analysis::write_synthetic_dump(path, spec);
  const auto dumps = io::DumpSet::open({path});
  const auto groups = analysis::select_task_groups(dumps, {});
  const auto run = analysis::run_pairwise(dumps, groups, {}, 2);
  REQUIRE(run.matrices.size() == spec.perturbations.size());
  double worst = 1.0;
  for (const auto& m : run.matrices) {
    const auto set = analysis::group_tasks(m.best_layer);
    if (out) *out = set;
    std::vector<int> planted;
    for (int k = 0; k < spec.tasks; ++k) {
      int label = 1000 + k;
      for (std::size_t g = 0; g < spec.groups.size(); ++g)
        for (int member : spec.groups[g])
          if (member == k) label = static_cast<int>(g);
      planted.push_back(label);
    }
    worst = std::min(worst, analysis::adjusted_rand_index(analysis::group_labels(set, spec.tasks), planted));
  }
  return worst;
}

}  // namespace

TEST_CASE("planted groups are recovered exactly on dumps of several shapes", "[groups]") {
  struct Shape {
    int tasks, layers, timesteps, pairs, dim;
    std::vector<std::vector<int>> groups;
    std::uint64_t seed;
  };
  const std::vector<Shape> shapes = {
      {10, 6, 2, 20, 96, {{0, 2, 4, 5, 9}, {1, 3, 7}}, 1},      // the paper's camera grouping + 2 unseparable
      {6, 4, 3, 30, 64, {{0, 1}, {2, 3}, {4, 5}}, 2},           // three pairs
      {8, 5, 1, 16, 128, {{0, 1, 2, 3, 4, 5, 6, 7}}, 3},        // one big group
      {5, 3, 2, 12, 48, {{1, 3}}, 4},                           // mostly singletons
  };
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    const auto& s = shapes[i];
    analysis::SyntheticDumpSpec spec;
    spec.tasks = s.tasks, spec.layers = s.layers, spec.timesteps = s.timesteps, spec.pairs = s.pairs, spec.dim = s.dim;
    spec.groups = s.groups;
    spec.seed = s.seed;
    spec.perturbations = {"camera", "noise"};
    INFO("shape " << i);
    CHECK(recovered_ari(spec, "shape_" + std::to_string(i) + ".h5") == 1.0);
  }
}

TEST_CASE("data without shared structure gives singletons", "[groups]") {
  analysis::SyntheticDumpSpec spec;
  spec.tasks = 5, spec.layers = 4, spec.timesteps = 2, spec.pairs = 16, spec.dim = 64;
  spec.groups = {};
  analysis::TaskGroupSet set;
  CHECK(recovered_ari(spec, "no_structure.h5", &set) == 1.0);
  CHECK(set.groups.size() == 5);
}
