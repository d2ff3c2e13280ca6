// Steerability statistics against scipy, the prediction rule, and the predict command's inputs.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "wamsep/steerability.hpp"
#include "cli_runner.hpp"
#include "wamsep/error.hpp"

using namespace wam;

TEST_CASE("correlation, least-squares line and leave-one-out error match scipy", "[steerability]") {
  const std::string dir = std::string(WAM_BINARY_DIR) + "/test_steerability";
  const std::string command = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/steerability_reference.py " + dir;
  REQUIRE(std::system(command.c_str()) == 0);
  for (int c = 0; c < 20; ++c) {
    std::ifstream data(dir + "/case_" + std::to_string(c) + ".txt"), ref(dir + "/case_" + std::to_string(c) + ".ref");
    std::vector<double> hinge, gain;
    for (double h, g; data >> h >> g;) hinge.push_back(h), gain.push_back(g);
    double r, rho, slope, intercept, loo;
    REQUIRE(static_cast<bool>(ref >> r >> rho >> slope >> intercept >> loo));
    const auto report = analysis::correlate(hinge, gain);
    INFO("case " << c << " n " << hinge.size());
    CHECK(report.pearson_r == Approx(r).margin(1e-12));
    CHECK(report.spearman_rho == Approx(rho).margin(1e-12));
    CHECK(report.slope == Approx(slope).margin(1e-10));
    CHECK(report.intercept == Approx(intercept).margin(1e-10));
    CHECK(report.loo_rmse == Approx(loo).margin(1e-10));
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
