// The chance level in use: on same-distribution dumps (no perturbation) the p-values are
// calibrated, best cells do not beat chance and nothing is predicted steerable; on planted synth
// dumps every planted task beats chance and the planted groups come out; outputs are identical
// for any thread count.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli_runner.hpp"
#include "io/csv_reader.hpp"

namespace {

// The dumps of tests/reference/make_noise_dumps.py (fixture noise_dumps), and a fresh folder for
// one test case's outputs (test cases may run in parallel).
const std::string kNoiseDumps = std::string(WAM_BINARY_DIR) + "/noise_dumps";

}  // namespace

TEST_CASE("chance level: p-values on same-distribution dumps are calibrated and no best cell beats chance", "[chance]") {
  const std::string dir = fresh_test_dir("chance_calibration");
  int rows = 0, small_rows = 0, tasks = 0, tasks_at_chance = 0;
  for (int n : {3, 5, 10, 30})
    for (int seed : {1, 2, 3}) {
      const std::string stem = "/noise_N" + std::to_string(n) + "_s" + std::to_string(seed);
      const std::string name = dir + stem;
      const CliResult run = run_cli("separability " + kNoiseDumps + stem + ".h5 -o " + name);
      INFO(run.err);
      REQUIRE(run.exit_code == 0);
      if (n < 10) CHECK(run.err.find("fewer than 10 pairs") != std::string::npos);
      const auto table = wam::io::CsvTable::read(name + ".csv");
      for (std::size_t r = 0; r < table.rows(); ++r) {
        ++rows;
        small_rows += table.number(r, "p_value") <= 0.05;
        CHECK(table.text(r, "beats_chance") == "false");  // BH over the run's rows
        CHECK(table.text(r, "null") == "sign-flip");
      }
      const auto summary = wam::io::CsvTable::read(name + "_summary.csv");
      for (std::size_t r = 0; r < summary.rows(); ++r) {
        ++tasks;
        tasks_at_chance += summary.number(r, "best_p_fwe") >= 0.05;
      }
    }
  REQUIRE(rows == 12 * 24);
  // Under the null P(p <= 0.05) = floor(0.05 (K + 1)) / (K + 1) <= 0.05 for K = 100 (fewer at
  // N = 3, whose 8 distinct sign patterns make ties). The d_k of different slabs are independent,
  // so the count is at most Binomial(288, 0.05): mean 14.4, s.d. 3.7; 28 is 3.7 s.d. above.
  INFO(small_rows << " of " << rows << " rows with p <= 0.05");
  CHECK(small_rows <= 28);
  CHECK(small_rows >= 3);  // and not degenerate: p-values do reach the tail (P(X < 3) ~ 1e-4)
  INFO(tasks_at_chance << " of " << tasks << " tasks with best_p_fwe >= 0.05");
  CHECK(tasks_at_chance * 10 >= tasks * 9);
}

TEST_CASE("chance level: predict calls nothing steerable on same-distribution dumps at any N", "[chance]") {
  const std::string dir = fresh_test_dir("chance_predict");
  for (int n : {3, 5, 10, 30}) {
    const std::string stem = "/noise_N" + std::to_string(n) + "_s1";
    const std::string name = dir + stem;
    const CliResult run = run_cli("predict " + kNoiseDumps + stem + ".h5 -o " + name + "_predict");
    INFO(run.err);
    REQUIRE(run.exit_code == 0);
    const auto table = wam::io::CsvTable::read(name + "_predict.csv");
    REQUIRE(table.rows() >= 1);
    for (std::size_t r = 0; r < table.rows(); ++r) {
      INFO("N = " << n << ": " << table.text(r, "source_task") << " " << table.text(r, "verdict"));
      CHECK(table.text(r, "predicted_steerable") == "false");
      if (n < 10) CHECK(table.text(r, "verdict") == "undetermined (too few pairs)");
    }
  }
}

TEST_CASE("chance level: unpaired sets use the label-permutation null, also with centred PCA and CV", "[chance]") {
  const std::string dir = fresh_test_dir("chance_unpaired");
  for (const std::string options : {"", " --center --cv 3"}) {
    const CliResult run = run_cli("separability " + kNoiseDumps + "/unpaired_s1.h5 -o " + dir + "/unpaired" + options);
    INFO(run.err);
    REQUIRE(run.exit_code == 0);
    CHECK(run.err.find("paired cyclically") != std::string::npos);
    const auto table = wam::io::CsvTable::read(dir + "/unpaired.csv");
    for (std::size_t r = 0; r < table.rows(); ++r) {
      CHECK(table.text(r, "null") == "label-permutation");
      CHECK(table.number(r, "p_value") > 0.0);
      CHECK(table.number(r, "null_hinge_q05") <= table.number(r, "null_hinge_median"));
    }
    CHECK(table.has("cv_hinge_loss") == (options.find("--cv") != std::string::npos));
  }
}

TEST_CASE("chance level: planted tasks beat chance and the planted groups are recovered", "[chance]") {
  const std::string dir = fresh_test_dir("chance_planted");
  const std::string dump = dir + "/planted.h5";
  REQUIRE(run_cli("synth -o " + dump + " --n-tasks 10 --n-layers 4 --n-timesteps 2 --pairs 30 --dim 256").exit_code == 0);
  const CliResult run = run_cli("separability " + dump + " -o " + dir + "/sep");
  REQUIRE(run.exit_code == 0);
  const auto summary = wam::io::CsvTable::read(dir + "/sep_summary.csv");
  for (std::size_t r = 0; r < summary.rows(); ++r) {
    const std::string task = summary.text(r, "task");
    INFO(task);
    const bool planted = task != "task_6" && task != "task_8";  // the default groups 0,2,4,5,9;1,3,7
    if (planted) CHECK(summary.number(r, "best_p_fwe") <= 0.05);
  }
  const CliResult groups = run_cli("groups " + dump);
  INFO(groups.out);
  REQUIRE(groups.exit_code == 0);
  CHECK(groups.out.find("adjusted Rand index 1.000") != std::string::npos);
}

TEST_CASE("chance level: outputs are byte-identical for 1, 2 and 4 threads", "[chance][determinism]") {
  const std::string dir = fresh_test_dir("chance_threads");
  const std::string dump = kNoiseDumps + "/noise_N10_s2.h5";
  for (const std::string command : {"separability", "pairwise"}) {
    std::string first[3];
    for (int threads : {1, 2, 4}) {
      const std::string prefix = dir + "/threads_" + command + std::to_string(threads);
      const CliResult run = run_cli(command + " " + dump + " --cv 3 -o " + prefix + " --threads " + std::to_string(threads));
      REQUIRE(run.exit_code == 0);
      const std::string files[3] = {read_whole_file(prefix + ".csv"), read_whole_file(prefix + ".h5"), run.out};
      for (int f = 0; f < 3; ++f) {
        if (threads == 1) first[f] = files[f];
        INFO(command << " --threads " << threads << " file " << f);
        CHECK(files[f] == first[f]);
      }
    }
  }
}

TEST_CASE("chance level: a held-out loss with fewer than 2 pairs to use is a one-line error", "[chance]") {
  const std::string dir = fresh_test_dir("chance_cv_pairs");
  // 1 pair; and 2 pairs of which --drop-nonfinite leaves 1 (a NaN in pos sample 1).
  const std::string script =
      "import h5py, numpy as np, sys\n"
      "for name, n, nan in (('one_pair', 1, False), ('nan_pair', 2, True)):\n"
      "    with h5py.File(sys.argv[1] + '/' + name + '.h5', 'w') as f:\n"
      "        f.attrs['format_version'] = 1; f.attrs['model'] = 'm'; f.attrs['module'] = 'action'\n"
      "        f['layers'] = np.arange(2); f['timesteps'] = np.arange(1, dtype=np.float64)\n"
      "        g = f.create_group('perturbations/camera/task_0')\n"
      "        pos = np.random.default_rng(1).normal(size=(n, 2, 1, 8)).astype(np.float32)\n"
      "        if nan: pos[1, 0, 0, 0] = np.nan\n"
      "        g['pos'] = pos; g['neg'] = np.random.default_rng(2).normal(size=(n, 2, 1, 8)).astype(np.float32)\n";
  {
    std::ofstream(dir + "/make.py") << script;
  }
  REQUIRE(std::system((std::string(WAM_PYTHON) + " " + dir + "/make.py " + dir).c_str()) == 0);
  for (const std::string args : {"one_pair.h5 --cv 3", "nan_pair.h5 --drop-nonfinite --cv 3"}) {
    const CliResult run = run_cli("separability " + dir + "/" + args + " -o " + dir + "/out");
    INFO(args << ": " << run.err);
    CHECK(run.exit_code == 1);
    CHECK(run.err.find("task_0: 1 pair to use; the held-out loss (MetricOptions::chance.cv_folds = 3) needs at least 2") !=
          std::string::npos);
    CHECK(run.err.find("internal error") == std::string::npos);
    CHECK(!std::filesystem::exists(dir + "/out.csv"));
  }
  CHECK(run_cli("separability " + dir + "/one_pair.h5 -o " + dir + "/out").exit_code == 0);  // without --cv it runs
}
