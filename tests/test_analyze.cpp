// analyze writes a report folder whose numbers are exactly those of the separate subcommands.
#include <catch2/catch.hpp>
#include <algorithm>
#include <filesystem>

#include "cli_runner.hpp"

namespace {

// The bytes with every occurrence of the run id written in them (CSV column, JSON option,
// HDF5 attribute) replaced: analyze's folder is one set, so its id differs from the separate runs'.
std::string without_run_id(std::string bytes, const std::string& id) {
  REQUIRE(id.size() == 16);
  for (auto at = bytes.find(id); at != std::string::npos; at = bytes.find(id, at)) bytes.replace(at, id.size(), "RUN_ID__________");
  return bytes;
}

// The id in a JSON's "run_id": "ID" or report.md's "- `run_id` = ID".
std::string run_id_in(const std::string& text) {
  for (const std::string key : {"\"run_id\": \"", "`run_id` = "})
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
                                 "pairwise_pairs.csv", "pairwise.h5", "pairwise.json", "groups.csv", "groups.json", "predict.csv", "predict.json"}) {
    INFO(name);
    const std::string separate = read_whole_file(dir + "/separate/" + name);
    CHECK(!separate.empty());
    const std::string stem = name.substr(0, name.find_first_of("_."));  // the separate run's set
    const std::string separate_id = run_id_in(read_whole_file(dir + "/separate/" + stem + ".json"));
    const std::string report_id = run_id_in(read_whole_file(dir + "/report/report.md"));
    const std::string in_report = without_run_id(read_whole_file(dir + "/report/" + name), report_id), alone = without_run_id(separate, separate_id);
    if (name.ends_with(".h5")) {
      // The run id is also under the checksum of the object header that holds it (HDF5 1.10's
      // format): the files agree but for those 4 bytes.
      REQUIRE(in_report.size() == alone.size());
      int differing = 0;
      for (std::size_t i = 0; i < alone.size(); ++i) differing += in_report[i] != alone[i];
      CHECK(differing <= 4);
    } else {
      CHECK(in_report == alone);
    }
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

namespace {

// A 4-task dump whose tasks have names with spaces and a model name with one, the outcomes of
// every pair (tests/reference/named_dump.py), and with `broken`, a figure script whose pairwise part fails.
void make_named_dump(const std::string& dir, bool broken = false) {
  REQUIRE(run_cli("synth -o " + dir + "/named.h5 --model 'tiny dit' --n-tasks 4 --n-layers 3 --n-timesteps 2 --pairs 12 --dim 32 "
                  "--groups '0,1;2,3'").exit_code == 0);
  std::string command = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/named_dump.py " + dir + "/named.h5 " +
                        dir + "/outcomes.csv";
  if (broken) command += " " + dir + "/broken_figures " + WAM_SOURCE_DIR + "/notebooks";
  REQUIRE(std::system(command.c_str()) == 0);
}

// Jupyter's, IPython's and matplotlib's state in the test's folder, not the user's.
std::string python_state(const std::string& dir) {
  return "MPLCONFIGDIR=" + dir + "/state/mpl IPYTHONDIR=" + dir + "/state/ipython JUPYTER_RUNTIME_DIR=" + dir +
         "/state/runtime JUPYTER_DATA_DIR=" + dir + "/state/data JUPYTER_CONFIG_DIR=" + dir + "/state/config ";
}

std::string percent_decoded(const std::string& text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i)
    if (text[i] == '%' && i + 2 < text.size()) out += static_cast<char>(std::stoi(text.substr(i + 1, 2), nullptr, 16)), i += 2;
    else out += text[i];
  return out;
}

// The targets of the Markdown image links ![...](TARGET) of a text.
std::vector<std::string> image_links(const std::string& markdown) {
  std::vector<std::string> links;
  for (auto at = markdown.find("]("); at != std::string::npos; at = markdown.find("](", at + 2)) {
    const auto open = markdown.rfind("![", at);
    if (open == std::string::npos || markdown.find('\n', open) < at) continue;
    links.push_back(percent_decoded(markdown.substr(at + 2, markdown.find(')', at) - at - 2)));
  }
  return links;
}

// The "## " headings of a Markdown text, in order.
std::vector<std::string> headings(const std::string& markdown) {
  std::vector<std::string> found;
  for (auto at = markdown.find("\n## "); at != std::string::npos; at = markdown.find("\n## ", at + 1))
    found.push_back(markdown.substr(at + 4, markdown.find('\n', at + 1) - at - 4));
  return found;
}

}  // namespace

TEST_CASE("analyze --figures works from another folder with a relative -o, on tasks named with spaces, and links "
          "every figure it drew", "[analyze]") {
  const std::string dir = fresh_test_dir("test_analyze_figures");
  make_named_dump(dir);
  std::filesystem::create_directories(dir + "/elsewhere");
  const CliResult result = run_cli("analyze ../named.h5 -o relfig --figures --outcomes ../outcomes.csv",
                                   "cd " + dir + "/elsewhere && " + python_state(dir));
  INFO(result.err);
  REQUIRE(result.exit_code == 0);
  CHECK(result.err.find("figures: rendered") != std::string::npos);
  const std::string report_dir = dir + "/elsewhere/relfig/";
  const std::string markdown = read_whole_file(report_dir + "report.md");
  CHECK(markdown == result.out);

  // Every figure the report links exists, and each of the four kinds is there.
  const auto links = image_links(markdown);
  for (const auto& link : links) {
    INFO(link);
    REQUIRE(std::filesystem::exists(report_dir + link));
    CHECK(std::filesystem::file_size(report_dir + link) > 10000);
  }
  for (const std::string kind : {"figures/separability_heatmap_tiny-dit_camera.png", "figures/separability_scatter_tiny-dit_camera_",
                                 "figures/pairwise_tiny-dit_camera.png", "figures/steerability.png"}) {
    INFO(kind);
    CHECK(std::any_of(links.begin(), links.end(), [&](const std::string& link) { return link.starts_with(kind); }));
  }
  const std::string check = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/check_figures.py " + report_dir +
                            "figures 'separability_*.png' 'pairwise_*.png' steerability.png > /dev/null";
  CHECK(std::system(check.c_str()) == 0);

  // What to do next first, the options last; the steerable groups' sources, layers and basis commands.
  const auto sections = headings(markdown);
  REQUIRE(sections.size() >= 3);
  CHECK(sections.front() == "What this means / what to do next");
  CHECK(sections.back() == "Options");
  CHECK(markdown.find("source task **pick up cup**") != std::string::npos);
  CHECK(markdown.find("steer at layer") != std::string::npos);
  CHECK(markdown.find("pooled r = ") != std::string::npos);
  CHECK(markdown.find("| all | 16 |") != std::string::npos);
  CHECK(std::filesystem::exists(report_dir + "predict_calibration.csv"));
  // The basis commands run as printed, from the folder analyze ran in.
  const auto block = markdown.find("```sh\n");
  REQUIRE(block != std::string::npos);
  const std::string commands = markdown.substr(block + 6, markdown.find("```", block + 6) - block - 6);
  CHECK(commands.find("--tasks 'pick up cup'") != std::string::npos);
  CHECK(commands.find("--tasks 'push button'") != std::string::npos);
  std::size_t ran = 0;
  for (std::size_t at = 0, end; (end = commands.find('\n', at)) != std::string::npos; at = end + 1) {
    const std::string line = commands.substr(at, end - at);
    REQUIRE(line.starts_with("wam-separability basis "));
    INFO(line);
    CHECK(std::system(("cd " + dir + "/elsewhere && " + WAM_CLI + line.substr(16) + " > /dev/null 2>&1").c_str()) == 0);
    ++ran;
  }
  CHECK(ran == 2);
  CHECK(std::filesystem::exists(dir + "/elsewhere/basis_tiny-dit_camera_pick-up-cup.h5"));
}

TEST_CASE("analyze --figures: a failing figure or a missing Python exits 4 with one line and writes no report", "[analyze]") {
  const std::string dir = fresh_test_dir("test_analyze_figures_fail");
  make_named_dump(dir, true);
  const std::string dump = dir + "/named.h5";
  // An earlier report in the folder stays as it was.
  REQUIRE(run_cli("analyze " + dump + " -o " + dir + "/report").exit_code == 0);
  const std::string before = read_whole_file(dir + "/report/report.md");
  const CliResult failed = run_cli("analyze " + dump + " -o " + dir + "/report --figures",
                                   python_state(dir) + "WAM_NOTEBOOK_DIR=" + dir + "/broken_figures ");
  CHECK(failed.exit_code == 4);
  // One error line, after the sweep's one warning (the example-like dump's flat spectra).
  CHECK(count_lines(failed.err) == 2);
  CHECK(failed.err.rfind("wam-separability: warning: ", 0) == 0);
  CHECK(failed.err.find("drawing the figures failed (pairwise: RuntimeError: a planted failure)") != std::string::npos);
  const std::string log = dir + "/report/figures.log";
  CHECK(failed.err.find("its log: " + log) != std::string::npos);
  CHECK(read_whole_file(log).find("a planted failure") != std::string::npos);
  CHECK(read_whole_file(dir + "/report/report.md") == before);
  CHECK_FALSE(std::filesystem::exists(dir + "/report/figures"));

  const CliResult no_python = run_cli("analyze " + dump + " -o " + dir + "/no_python --figures", "WAM_PYTHON=/nonexistent/python3 ");
  CHECK(no_python.exit_code == 4);
  CHECK(count_lines(no_python.err) == 1);
  CHECK(no_python.err.find("--figures: /nonexistent/python3 with matplotlib") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir + "/no_python"));
}
