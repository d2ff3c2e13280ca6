// analyze writes a report folder whose numbers are exactly those of the separate subcommands.
#include <catch2/catch.hpp>
#include <filesystem>

#include "cli_runner.hpp"

namespace {

// The bytes with every occurrence of the run id written in them (CSV comment, JSON option,
// HDF5 attribute) replaced: analyze's folder is one set, so its id differs from the separate runs'.
std::string without_run_id(std::string bytes, const std::string& id) {
  REQUIRE(id.size() == 16);
  for (auto at = bytes.find(id); at != std::string::npos; at = bytes.find(id, at)) bytes.replace(at, id.size(), "RUN_ID__________");
  return bytes;
}

// The id in a CSV's "# run_id = ID" or report.md's "- `run_id` = ID".
std::string run_id_in(const std::string& text) {
  for (const std::string key : {"# run_id = ", "`run_id` = "})
    if (const auto at = text.find(key); at != std::string::npos) return text.substr(at + key.size(), 16);
  return "";
}

}  // namespace

TEST_CASE("analyze equals separability, pairwise, groups and predict run separately", "[analyze]") {
  const std::string dir = std::string(WAM_BINARY_DIR) + "/test_analyze";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir + "/separate");
  // 30 permutations: every null column and decision, at under a third of the default's cost.
  const std::string dump = std::string(WAM_SOURCE_DIR) + "/data/example.h5 --permutations 30";
  const CliResult report = run_cli("analyze " + dump + " -o " + dir + "/report --threads 2");
  INFO(report.err);
  REQUIRE(report.exit_code == 0);
  REQUIRE(run_cli("separability " + dump + " -o " + dir + "/separate/separability").exit_code == 0);
  REQUIRE(run_cli("pairwise " + dump + " -o " + dir + "/separate/pairwise").exit_code == 0);
  REQUIRE(run_cli("groups " + dump + " -o " + dir + "/separate/groups").exit_code == 0);
  REQUIRE(run_cli("predict " + dump + " -o " + dir + "/separate/predict").exit_code == 0);
  for (const std::string name : {"separability.csv", "separability.json", "separability.h5", "separability_summary.csv",
                                 "pairwise.csv", "pairwise_best-layer.csv", "pairwise_mean.csv", "pairwise_best-cell.csv",
                                 "pairwise_pairs.csv", "pairwise.h5", "groups.csv", "groups.json", "predict.csv", "predict.json"}) {
    INFO(name);
    const std::string separate = read_whole_file(dir + "/separate/" + name);
    CHECK(!separate.empty());
    const std::string stem = name.substr(0, name.find_first_of("_."));  // the separate run's set
    const std::string separate_id = run_id_in(read_whole_file(dir + "/separate/" + stem + ".csv"));
    const std::string report_id = run_id_in(read_whole_file(dir + "/report/report.md"));
    CHECK(without_run_id(read_whole_file(dir + "/report/" + name), report_id) == without_run_id(separate, separate_id));
  }
  const std::string markdown = read_whole_file(dir + "/report/report.md");
  CHECK(markdown.find("## Task groups") != std::string::npos);
  CHECK(markdown.find("task_0, task_2, task_4, task_5, task_9") != std::string::npos);
  CHECK(markdown.find("adjusted Rand index 1.000") != std::string::npos);
  CHECK(markdown == report.out);
  // No temporary file is left behind.
  for (const auto& item : std::filesystem::directory_iterator(dir + "/report"))
    CHECK(item.path().filename().string().find(".tmp-") == std::string::npos);
}

TEST_CASE("analyze --figures renders the notebooks' figures, or says why it cannot", "[analyze]") {
  const std::string dir = std::string(WAM_BINARY_DIR) + "/test_analyze_figures";
  std::filesystem::remove_all(dir);
  const std::string dump = std::string(WAM_SOURCE_DIR) + "/data/example.h5";
  const std::string missing = "WAM_PYTHON=/nonexistent/python3 " + std::string(WAM_CLI) + " analyze " + dump + " -o " + dir +
                              "/no_python --figures --tasks task_0,task_1 --perturbations camera > /dev/null 2> " + dir + ".err";
  std::filesystem::create_directories(dir);
  CHECK(std::system(missing.c_str()) == 0);
  CHECK(read_whole_file(dir + ".err").find("figures: not rendered: /nonexistent/python3") != std::string::npos);
  const CliResult with = run_cli("analyze " + dump + " -o " + dir + "/report --figures --tasks task_0,task_1,task_2 --perturbations camera");
  INFO(with.err);
  REQUIRE(with.exit_code == 0);
  CHECK(with.err.find("figures: rendered into") != std::string::npos);
  for (const std::string figure : {"separability_scatter_synthetic-wam_camera_task_0.png", "pairwise_synthetic-wam_camera.png",
                                   "separability_heatmap_synthetic-wam_camera.png", "steerability.png"})
    CHECK(std::filesystem::file_size(dir + "/report/figures/" + figure) > 10000);
}
