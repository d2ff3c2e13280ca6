// Steerability statistics against scipy, the prediction rule, and the predict command's inputs.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "wamsep/steerability.hpp"
#include "cli_runner.hpp"
#include "wamsep/error.hpp"

using namespace wam;

TEST_CASE("correlation, its p-values, least-squares line and leave-one-out error match scipy", "[steerability]") {
  const std::string dir = std::string(WAM_BINARY_DIR) + "/test_steerability";
  const std::string command = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/steerability_reference.py " + dir;
  REQUIRE(std::system(command.c_str()) == 0);
  for (int c = 0; c < 20; ++c) {
    std::ifstream data(dir + "/case_" + std::to_string(c) + ".txt"), ref(dir + "/case_" + std::to_string(c) + ".ref");
    std::vector<double> hinge, gain;
    for (double h, g; data >> h >> g;) hinge.push_back(h), gain.push_back(g);
    double r, rho, slope, intercept, loo, r_p, rho_p;
    REQUIRE(static_cast<bool>(ref >> r >> rho >> slope >> intercept >> loo >> r_p >> rho_p));
    const auto report = analysis::correlate(hinge, gain);
    INFO("case " << c << " n " << hinge.size());
    CHECK(report.pearson_r == Approx(r).margin(1e-12));
    CHECK(report.spearman_rho == Approx(rho).margin(1e-12));
    CHECK(report.slope == Approx(slope).margin(1e-10));
    CHECK(report.intercept == Approx(intercept).margin(1e-10));
    CHECK(report.loo_rmse == Approx(loo).margin(1e-10));
    CHECK(report.pearson_p == Approx(r_p).epsilon(1e-9).margin(1e-14));
    CHECK(report.spearman_p == Approx(rho_p).epsilon(1e-9).margin(1e-14));
  }
}

TEST_CASE("too few or constant outcomes are a clear error", "[steerability]") {
  CHECK_THROWS_AS(analysis::correlate({0.1, 0.2}, {0.3, 0.1}), InputError);
  CHECK_THROWS_AS(analysis::correlate({0.1, 0.1, 0.1}, {0.3, 0.1, 0.2}), InputError);
}

TEST_CASE("groups are predicted steerable by their mean pooled loss and its significance", "[steerability]") {
  const auto predictions = analysis::predict_groups({{"m", "camera", "task_0", "task_0", 0.0, 0.01, 30},
                                                     {"m", "camera", "task_0", "task_2", 0.3, 0.02, 60},
                                                     {"m", "camera", "task_6", "task_6", 0.9, 0.5, 30}},
                                                    0.25, 0.05);
  REQUIRE(predictions.size() == 2);
  CHECK(predictions[0].targets == std::vector<std::string>{"task_0", "task_2"});
  CHECK(predictions[0].mean_hinge == Approx(0.15));
  CHECK(predictions[0].max_hinge == 0.3);
  CHECK(predictions[0].p_value == 0.02);       // the largest of its cases'
  CHECK(predictions[0].q_value == Approx(0.04));  // Benjamini-Hochberg over the two groups: 2 * 0.02 / 1
  CHECK(predictions[0].min_pairs == 30);
  CHECK(predictions[0].steerable);
  CHECK(predictions[0].verdict == "steerable");
  CHECK_FALSE(predictions[1].steerable);
  CHECK(predictions[1].verdict == "not steerable");
}

TEST_CASE("a low loss that does not beat chance, too few pairs or no p-value is never steerable", "[steerability]") {
  const auto not_significant = analysis::predict_groups({{"m", "camera", "a", "a", 0.0, 0.2, 30}}, 0.25, 0.05);
  CHECK_FALSE(not_significant[0].steerable);
  CHECK(not_significant[0].reason.find("chance") != std::string::npos);
  const auto few = analysis::predict_groups({{"m", "camera", "a", "a", 0.0, 0.001, 5}}, 0.25, 0.05);
  CHECK_FALSE(few[0].steerable);
  CHECK(few[0].verdict == "undetermined (too few pairs)");
  const auto unknown = analysis::predict_groups({{"m", "camera", "a", "a", 0.0}}, 0.25, 0.05);
  CHECK_FALSE(unknown[0].steerable);
  CHECK(unknown[0].verdict == "undetermined");
}

TEST_CASE("predict reads hinge losses from a CSV and outcomes for several models", "[steerability]") {
  const std::string dir = std::string(WAM_BINARY_DIR) + "/test_steerability";
  std::filesystem::create_directories(dir);
  {
    std::ofstream cases(dir + "/cases.csv"), outcomes(dir + "/outcomes.csv");
    cases << "model,perturbation,source_task,target_task,hinge_loss\n";
    outcomes << "model,perturbation,source_task,target_task,success_unsteered,success_steered,n_trials\n";
    const char* models[] = {"cosmos", "lingbot"};
    for (int m = 0; m < 2; ++m)
      for (int t = 0; t < 5; ++t) {
        const double hinge = 0.1 * t + 0.5 * m;
        cases << models[m] << ",camera,task_0,task_" << t << "," << hinge << "\n";
        outcomes << models[m] << ",camera,task_0,task_" << t << ",0.4," << 0.4 + 0.3 - 0.3 * hinge + 0.01 * (t % 2) << ",50\n";
      }
  }
  const CliResult result = run_cli("predict --cases " + dir + "/cases.csv --outcomes " + dir + "/outcomes.csv -o " + dir + "/pred");
  INFO(result.err);
  REQUIRE(result.exit_code == 0);
  CHECK(result.out.find("cosmos") != std::string::npos);
  CHECK(result.out.find("lingbot") != std::string::npos);
  CHECK(result.out.find("pearson r") != std::string::npos);
  CHECK(result.out.find("all") != std::string::npos);
  CHECK(read_whole_file(dir + "/pred.csv").find("predicted_steerable") != std::string::npos);
  const CliResult missing = run_cli("predict --cases " + dir + "/outcomes.csv");
  CHECK(missing.exit_code == 1);
  CHECK(missing.err.find("missing column 'hinge_loss'") != std::string::npos);
}

TEST_CASE("the caveat beside a correlation names few cases and a p-value above alpha", "[steerability]") {
  analysis::CorrelationReport report;
  report.n = 30, report.pearson_p = 0.001;
  CHECK(analysis::correlation_caveat(report, 0.05).empty());
  report.n = 5;
  CHECK(analysis::correlation_caveat(report, 0.05).find("only 5 cases") != std::string::npos);
  report.n = 30, report.pearson_p = 0.2;
  CHECK(analysis::correlation_caveat(report, 0.05).find("p = 0.2 > 0.05") != std::string::npos);
}

namespace {

// The lines of a CSV without their last column, the run id (it differs with the options recorded).
std::string csv_rows(const std::string& path) {
  std::string rows, line;
  std::ifstream in(path);
  while (std::getline(in, line)) rows += line.substr(0, line.rfind(',')) + "\n";
  return rows;
}

// predict on a dump and predict --cases on pairwise's OUT_pairs.csv of the same dump and sweep
// options, with the same grouping options.
void check_cases_agree(const std::string& dir, const std::string& dump, const std::string& sweep, const std::string& rule = "") {
  const CliResult pairwise = run_cli("pairwise " + dump + " " + sweep + " -o " + dir + "/pairwise");
  INFO(pairwise.err);
  REQUIRE(pairwise.exit_code == 0);
  const CliResult direct = run_cli("predict " + dump + " " + sweep + " " + rule + " -o " + dir + "/direct");
  REQUIRE(direct.exit_code == 0);
  const CliResult from_cases = run_cli("predict --cases " + dir + "/pairwise_pairs.csv " + rule + " -o " + dir + "/cases");
  INFO(from_cases.err);
  REQUIRE(from_cases.exit_code == 0);
  const std::string rows = csv_rows(dir + "/direct.csv");
  CHECK(rows == csv_rows(dir + "/cases.csv"));
  // The stdout tables too, below the rule line and above the verdicts per controller, which only a
  // dump gives (they need its paired contrasts).
  const std::size_t verdicts = direct.out.find("\nverdicts per controller");
  REQUIRE(verdicts != std::string::npos);
  CHECK(from_cases.out.find("verdicts per controller") == std::string::npos);
  const std::size_t rule_end = direct.out.find('\n');
  CHECK(direct.out.substr(rule_end, verdicts - rule_end) == from_cases.out.substr(from_cases.out.find('\n')));
}

}  // namespace

TEST_CASE("predict --cases on pairwise's OUT_pairs.csv finds the groups and predictions of predict on the dump", "[steerability]") {
  SECTION("the example dump") {
    const std::string dir = fresh_test_dir("test_steerability_cases_example");
    check_cases_agree(dir, std::string(WAM_SOURCE_DIR) + "/data/example.h5", "--permutations 50");
    const std::string rows = csv_rows(dir + "/cases.csv");
    // The README's example: four steerable groups, sources task_0 and task_1 per perturbation.
    // One row per (group, target task): model,perturbation,source_task,target_task,...
    std::set<std::string> steerable_groups, task_0_targets;
    std::istringstream lines(rows);
    for (std::string line; std::getline(lines, line);) {
      if (line.find(",steerable,") == std::string::npos) continue;
      std::vector<std::string> fields;
      std::istringstream in(line);
      for (std::string field; fields.size() < 4 && std::getline(in, field, ',');) fields.push_back(field);
      steerable_groups.insert(fields[1] + "/" + fields[2]);
      if (fields[1] == "camera" && fields[2] == "task_0") task_0_targets.insert(fields[3]);
    }
    CHECK(steerable_groups.size() == 4);
    CHECK(task_0_targets == std::set<std::string>{"task_0", "task_2", "task_4", "task_5", "task_9"});
    // Its losses are best-cell ones (column 'summary'): grouping them as another summary is refused.
    const CliResult other = run_cli("predict --cases " + dir + "/pairwise_pairs.csv --summary best-layer");
    CHECK(other.exit_code == 2);
    CHECK(other.err.find("--summary best-layer") != std::string::npos);
  }
  SECTION("a second dump: six tasks, two perturbations, a task in no group") {
    const std::string dir = fresh_test_dir("test_steerability_cases_synth");
    REQUIRE(run_cli("synth -o " + dir + "/d.h5 --n-tasks 6 --groups '0,1,2;3,4' --perturbations camera,noise --n-layers 4 "
                    "--n-timesteps 3 --pairs 12 --dim 48 --seed 7").exit_code == 0);
    check_cases_agree(dir, dir + "/d.h5", "--permutations 40");
    check_cases_agree(dir, dir + "/d.h5", "--permutations 40", "--rule threshold --threshold 0.3");
  }
}

TEST_CASE("predict --cases refuses a pair given with two different losses", "[steerability]") {
  const std::string dir = fresh_test_dir("test_steerability_asymmetric");
  {
    std::ofstream cases(dir + "/cases.csv");
    cases << "model,perturbation,source_task,target_task,hinge_loss,p_value,n_pairs\n"
          << "m,camera,a,a,0.1,0.01,20\nm,camera,a,b,0.2,0.01,40\nm,camera,b,a,0.3,0.01,40\nm,camera,b,b,0.1,0.01,20\n";
  }
  const CliResult result = run_cli("predict --cases " + dir + "/cases.csv");
  CHECK(result.exit_code == 1);
  CHECK(count_lines(result.err) == 1);
  CHECK(result.err.find("tasks 'b' and 'a'") != std::string::npos);
}

TEST_CASE("predict --outcomes writes its calibration per model and pooled to OUT_calibration.csv, OUT_outcomes.csv and "
          "OUT.json, equal to scipy's", "[steerability]") {
  const std::string dir = fresh_test_dir("test_steerability_calibration");
  {
    std::ofstream cases(dir + "/cases.csv"), outcomes(dir + "/outcomes.csv");
    cases << "model,perturbation,source_task,target_task,hinge_loss\n";
    outcomes << "model,perturbation,source_task,target_task,success_unsteered,success_steered\n";
    // cosmos: 12 outcomes, a clear negative slope; lingbot: 6, too few for a reliable r.
    for (int t = 0; t < 12; ++t) {
      const double hinge = 0.07 * t + 0.01 * (t % 3);
      cases << "cosmos,camera,task_0,task_" << t << "," << hinge << "\n";
      outcomes << "cosmos,camera,task_0,task_" << t << ",0.3," << 0.8 - 0.5 * hinge + 0.03 * ((t * 5) % 4) << "\n";
    }
    for (int t = 0; t < 6; ++t) {
      const double hinge = 0.6 + 0.05 * t;
      cases << "lingbot,gripper,task_1,task_" << t << "," << hinge << "\n";
      outcomes << "lingbot,gripper,task_1,task_" << t << ",0.2," << 0.25 + 0.04 * ((t * 7) % 3) << "\n";
    }
  }
  const CliResult result = run_cli("predict --cases " + dir + "/cases.csv --outcomes " + dir + "/outcomes.csv -o " + dir + "/pred");
  INFO(result.err);
  REQUIRE(result.exit_code == 0);
  CHECK(result.out.find("p (r)") != std::string::npos);
  CHECK(result.out.find("only 6 cases (< 10)") != std::string::npos);
  const std::string check = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/calibration_reference.py " + dir +
                            "/pred " + dir + "/cases.csv " + dir + "/outcomes.csv 0.05 " + std::to_string(analysis::kFewOutcomes);
  CHECK(std::system(check.c_str()) == 0);
  // An outcome without a hinge loss stops the run before any file is written.
  std::filesystem::remove_all(dir + "/pred.csv");
  {
    std::ofstream outcomes(dir + "/outcomes.csv", std::ios::app);
    outcomes << "cosmos,camera,task_0,nosuch,0.3,0.4\n";
  }
  const CliResult unmatched = run_cli("predict --cases " + dir + "/cases.csv --outcomes " + dir + "/outcomes.csv -o " + dir + "/pred");
  CHECK(unmatched.exit_code == 1);
  CHECK(unmatched.err.find("no hinge loss") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir + "/pred.csv"));
}

TEST_CASE("a measured gain's interval is Newcombe's hybrid score interval, and steerable needs it above 0", "[steerability]") {
  // Newcombe (1998), Statistics in Medicine 17:873, Table II: 56/70 - 48/80 by method 10 is [0.0524, 0.3339];
  // 9/10 - 3/10 is [0.1705, 0.8090].
  const auto a = analysis::gain_interval(56.0 / 70.0, 70, 48.0 / 80.0, 80);
  CHECK(a.low == Approx(0.0524).margin(5e-5));
  CHECK(a.high == Approx(0.3339).margin(5e-5));
  const auto b = analysis::gain_interval(0.9, 10, 0.3, 10);
  CHECK(b.low == Approx(0.1705).margin(5e-5));
  CHECK(b.high == Approx(0.8090).margin(5e-5));
  const auto none = analysis::gain_interval(0.8, 0, 0.6, 0);  // no trials given: no interval
  CHECK(none.low == Approx(0.2));
  CHECK(none.high == Approx(0.2));
  // Steerable: gain >= threshold and, with trials, the interval above 0.
  CHECK(analysis::measured_steerable({"m", "p", "a", "a", 0.4, 0.8, 30}, 0.2));
  CHECK_FALSE(analysis::measured_steerable({"m", "p", "a", "a", 0.4, 0.65, 5}, 0.2));  // +0.25 on 5 episodes: spans 0
  CHECK(analysis::measured_steerable({"m", "p", "a", "a", 0.4, 0.65, 0}, 0.2));        // no trials: the gain alone
  CHECK_FALSE(analysis::measured_steerable({"m", "p", "a", "a", 0.4, 0.55, 1000}, 0.2));
  CHECK(analysis::measured_steerable({"m", "p", "a", "a", 0.4, 0.6, 0}, 0.2));  // exactly 0.2, one ulp below in binary
  // Room to gain: 1 - unsteered >= threshold; without it no steer can be measured steerable.
  CHECK(analysis::has_room_to_gain({"m", "p", "a", "a", 0.8, 0.8, 30}, 0.2));
  CHECK_FALSE(analysis::has_room_to_gain({"m", "p", "a", "a", 0.85, 1.0, 30}, 0.2));
  CHECK_FALSE(analysis::measured_steerable({"m", "p", "a", "a", 0.85, 1.0, 0}, 0.2));
}
