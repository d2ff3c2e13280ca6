// Which layers and timesteps a selection reads (wamsep/metric_sweep.hpp, SweepSelection): ranges
// select the stored values inside them, timesteps by value or by position, and the outputs record
// what was asked and what was selected. On a dump storing the sparse layers 3, 7, 11, 20, 25, 27.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "io/dump_writer.hpp"
#include "wamsep/dump_reader.hpp"
#include "wamsep/error.hpp"
#include "wamsep/metric_sweep.hpp"
#include "wamsep/subspace_basis.hpp"

using namespace wam;
using analysis::IndexRange;

namespace {

const std::vector<int> kLayers = {3, 7, 11, 20, 25, 27};
const std::vector<double> kTimesteps = {0.0, static_cast<double>(0.0292f), 0.5};

// Two tasks (not named task_N), 12 pairs by index, D = 16, 2 unpooled rows per sample; pos is
// shifted along the first axis, more in deeper layers.
std::string write_sparse_dump(const std::string& dir) {
  const std::string path = dir + "/sparse_layers.h5";
  io::DumpWriter writer(path, "sparse", "action", kLayers, kTimesteps, {});
  const int n = 12, dim = 16, rows = 2;
  std::uint64_t state = 7;
  const auto next = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<float>((state >> 40) % 2001) / 1000.0f - 1.0f;
  };
  for (const std::string task : {"reach", "place"}) {
    writer.add_task("camera", task, n, n, dim, rows);
    for (std::size_t l = 0; l < kLayers.size(); ++l)
      for (std::size_t t = 0; t < kTimesteps.size(); ++t)
        for (const auto side : {io::Side::pos, io::Side::neg}) {
          std::vector<float> slab(static_cast<std::size_t>(n * dim));
          for (auto& value : slab) value = next();
          if (side == io::Side::pos)
            for (int s = 0; s < n; ++s) slab[static_cast<std::size_t>(s * dim)] += 1.0f + 0.1f * static_cast<float>(l);
          writer.write_pooled("camera", task, side, static_cast<int>(l), static_cast<int>(t), slab.data());
          for (int s = 0; s < n; ++s) {
            std::vector<float> block(slab.begin() + s * dim, slab.begin() + (s + 1) * dim);
            block.insert(block.end(), block.begin(), block.end());
            for (std::size_t i = dim; i < block.size(); ++i) block[i] += 0.01f * next();
            writer.write_rows("camera", task, side, s, static_cast<int>(l), static_cast<int>(t), block.data());
          }
        }
  }
  writer.commit();
  return path;
}

std::vector<int> layer_positions(const io::DumpSet& dumps, std::vector<IndexRange> layers) {
  analysis::SweepSelection selection;
  selection.layers = std::move(layers);
  return analysis::select_task_groups(dumps, selection).at(0).layer_positions;
}

std::vector<int> timestep_positions(const io::DumpSet& dumps, std::vector<double> values, std::vector<IndexRange> indices) {
  analysis::SweepSelection selection;
  selection.timesteps = std::move(values);
  selection.timestep_indices = std::move(indices);
  return analysis::select_task_groups(dumps, selection).at(0).timestep_positions;
}

template <typename F>
void expect_parameter_error(F&& call, Parameter parameter, const std::string& detail) {
  try {
    call();
    FAIL("no ParameterError");
  } catch (const ParameterError& error) {
    CHECK(error.parameter() == parameter);
    CHECK(std::string(error.detail()) == detail);
  }
}

// The rows of a CSV without its '#' lines.
std::vector<std::string> csv_rows(const std::string& path) {
  std::vector<std::string> rows;
  std::istringstream in(read_whole_file(path));
  // Without the last column, the run id: it differs with the options recorded (by value, by index).
  for (std::string line; std::getline(in, line);) rows.push_back(line.substr(0, line.rfind(',')));
  return rows;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  for (std::string field; std::getline(in, field, ',');) fields.push_back(field);
  return fields;
}

// The values of `column` over the rows of a CSV, once each.
std::set<std::string> column_values(const std::string& path, const std::string& column) {
  const auto rows = csv_rows(path);
  REQUIRE(!rows.empty());
  const auto header = split(rows.front());
  const auto at = std::find(header.begin(), header.end(), column);
  REQUIRE(at != header.end());
  std::set<std::string> values;
  for (std::size_t r = 1; r < rows.size(); ++r) values.insert(split(rows[r]).at(static_cast<std::size_t>(at - header.begin())));
  return values;
}

}  // namespace

TEST_CASE("selection: a layer range selects the stored layers inside it; a single layer must be stored", "[selection]") {
  const std::string path = write_sparse_dump(fresh_test_dir("selection_layers"));
  const auto dumps = io::DumpSet::open({path});
  CHECK(layer_positions(dumps, {}) == std::vector<int>{0, 1, 2, 3, 4, 5});
  CHECK(layer_positions(dumps, {IndexRange::between(20, 27)}) == std::vector<int>{3, 4, 5});
  CHECK(layer_positions(dumps, {IndexRange::between(0, 9), 20}) == std::vector<int>{0, 1, 3});
  CHECK(layer_positions(dumps, {25, 3}) == std::vector<int>{4, 0});  // in the order asked
  // Overlapping ranges read a layer once.
  CHECK(layer_positions(dumps, {IndexRange::between(0, 11), IndexRange::between(7, 20)}) == std::vector<int>{0, 1, 2, 3});
  const std::string held = " of " + path + " (it holds 3, 7, 11, 20, 25, 27)";
  expect_parameter_error([&] { layer_positions(dumps, {21}); }, Parameter::selection_layers, "layer 21 is not in /layers" + held);
  expect_parameter_error([&] { layer_positions(dumps, {IndexRange::between(21, 24)}); }, Parameter::selection_layers,
                         "the range 21-24 holds no layer of /layers" + held);
  expect_parameter_error([&] { layer_positions(dumps, {IndexRange::between(27, 20)}); }, Parameter::selection_layers,
                         "range 27-20 runs backwards");
}

TEST_CASE("selection: timesteps by index select what the same timesteps by value select", "[selection]") {
  const std::string path = write_sparse_dump(fresh_test_dir("selection_timestep_index"));
  const auto dumps = io::DumpSet::open({path});
  CHECK(timestep_positions(dumps, {}, {0, 2}) == timestep_positions(dumps, {0.0, 0.5}, {}));
  CHECK(timestep_positions(dumps, {}, {0, 2}) == std::vector<int>{0, 2});
  CHECK(timestep_positions(dumps, {}, {IndexRange::between(1, 9)}) == std::vector<int>{1, 2});
  CHECK(timestep_positions(dumps, {}, {IndexRange::between(0, 2)}) == timestep_positions(dumps, {}, {}));
  CHECK(timestep_positions(dumps, {}, {2, IndexRange::between(1, 2)}) == std::vector<int>{2, 1});
  const std::string held = ": /timesteps of " + path + " holds 3 values (indices 0 to 2)";
  expect_parameter_error([&] { timestep_positions(dumps, {}, {3}); }, Parameter::selection_timestep_indices, "no index 3" + held);
  expect_parameter_error([&] { timestep_positions(dumps, {}, {-1}); }, Parameter::selection_timestep_indices, "no index -1" + held);
  expect_parameter_error([&] { timestep_positions(dumps, {}, {IndexRange::between(3, 9)}); }, Parameter::selection_timestep_indices,
                         "the range 3-9 holds no index" + held);
  expect_parameter_error([&] { timestep_positions(dumps, {0.5}, {1}); }, Parameter::selection_timestep_indices,
                         "give either timestep values or timestep indices, not both");
}

TEST_CASE("selection: a layer group's ranges pool the stored layers inside them", "[selection]") {
  const std::string path = write_sparse_dump(fresh_test_dir("selection_layer_groups"));
  const auto dumps = io::DumpSet::open({path});
  const auto groups = analysis::select_task_groups(dumps, {{}, {"reach"}, {}, {0.0}});
  const auto jobs = analysis::plan_basis_jobs(
      dumps, groups, {{IndexRange::between(0, 9)}, {IndexRange::between(10, 19)}, {IndexRange::between(20, 29)}}, false);
  REQUIRE(jobs.size() == 3);
  CHECK(jobs[0].layer_label == "3+7");
  CHECK(jobs[0].layers == std::vector<int>{3, 7});
  CHECK(jobs[1].layer_label == "11");
  CHECK(jobs[2].layer_label == "20+25+27");
  CHECK(jobs[2].layer_positions == std::vector<int>{3, 4, 5});
  CHECK(analysis::plan_basis_jobs(dumps, groups, {{IndexRange::between(20, 25)}}, false)[0].layer_label == "20+25");
  expect_parameter_error([&] { analysis::plan_basis_jobs(dumps, groups, {{IndexRange::between(12, 19)}}, false); },
                         Parameter::basis_layer_groups,
                         "the range 12-19 holds no layer of /layers of " + path + " (it holds 3, 7, 11, 20, 25, 27)");
}

TEST_CASE("selection: the CLI selects ranges and timestep indices, and records what was asked and selected", "[selection]") {
  const std::string dir = fresh_test_dir("selection_cli");
  const std::string dump = write_sparse_dump(dir);
  const std::string common = "separability " + dump + " --permutations 0 --trusted --layers 20-27 ";
  const CliResult by_index = run_cli(common + "--timestep-index 0,2 -o " + dir + "/by_index");
  INFO(by_index.err);
  REQUIRE(by_index.exit_code == 0);
  CHECK(column_values(dir + "/by_index.csv", "layer") == std::set<std::string>{"20", "25", "27"});
  CHECK(column_values(dir + "/by_index.csv", "timestep") == std::set<std::string>{"0", "0.5"});
  const std::string json = read_whole_file(dir + "/by_index.json");
  for (const std::string key : {"layers", "layers_selected", "timestep_index", "timesteps_selected"})
    CHECK(json.find("\"" + key + "\"") != std::string::npos);
  std::string compact = json;
  std::erase_if(compact, [](char c) { return c == ' ' || c == '\n'; });
  CHECK(compact.find("\"layers\":\"20-27\"") != std::string::npos);  // as asked
  CHECK(compact.find("\"layers_selected\":[20,25,27]") != std::string::npos);  // typed: a list of integers
  CHECK(compact.find("\"timesteps_selected\":[0,0.5]") != std::string::npos);

  // The same timesteps by value: the same rows.
  const CliResult by_value = run_cli(common + "--timesteps 0,0.5 -o " + dir + "/by_value");
  REQUIRE(by_value.exit_code == 0);
  CHECK(csv_rows(dir + "/by_index.csv") == csv_rows(dir + "/by_value.csv"));
  CHECK(csv_rows(dir + "/by_index_summary.csv") == csv_rows(dir + "/by_value_summary.csv"));
  CHECK(by_index.out == by_value.out);

  // A float32 timestep typed as text, and one by index: the same stored value.
  const CliResult text = run_cli(common + "--timesteps 0.0292 -o " + dir + "/text");
  const CliResult index = run_cli(common + "--timestep-index 1 -o " + dir + "/index");
  REQUIRE(text.exit_code == 0);
  REQUIRE(index.exit_code == 0);
  CHECK(csv_rows(dir + "/text.csv") == csv_rows(dir + "/index.csv"));

  const CliResult missing = run_cli("separability " + dump + " --permutations 0 --trusted --layers 21");
  CHECK(missing.exit_code == 2);
  CHECK(missing.err == "wam-separability: error: --layers: layer 21 is not in /layers of " + dump +
                           " (it holds 3, 7, 11, 20, 25, 27)\n");
  const CliResult empty_range = run_cli("pairwise " + dump + " --permutations 0 --trusted --layers 21-24");
  CHECK(empty_range.exit_code == 2);
  CHECK(empty_range.err.find("--layers: the range 21-24 holds no layer of /layers") != std::string::npos);
}

TEST_CASE("selection: basis takes layer ranges, layer-group ranges and timestep indices", "[selection]") {
  const std::string dir = fresh_test_dir("selection_basis");
  const std::string dump = write_sparse_dump(dir);
  const std::string common = "basis " + dump + " -k 2 --trusted --tasks reach ";
  const CliResult groups = run_cli(common + "--layer-groups 0-9,10-19,20-29 --timestep-index 2 -o " + dir + "/groups.h5");
  INFO(groups.err);
  REQUIRE(groups.exit_code == 0);
  CHECK(groups.out.find("3+7") != std::string::npos);
  CHECK(groups.out.find("20+25+27") != std::string::npos);
  const std::string file = read_whole_file(dir + "/groups.h5");
  CHECK(file.find("layer_groups_selected") != std::string::npos);
  for (const std::string label : {"3+7", "20+25+27"}) CHECK(file.find(label) != std::string::npos);  // a list of labels
  const CliResult layers = run_cli(common + "--layers 20-27 --timestep-index 1-2");
  REQUIRE(layers.exit_code == 0);
  std::multiset<std::string> cells;  // (layer, t) of each summary row
  std::istringstream out(layers.out);
  for (std::string line; std::getline(out, line);) {
    std::istringstream words(line);
    std::string perturbation, task, layer, t;
    if (words >> perturbation >> task >> layer >> t && task == "reach") cells.insert(layer + "@" + (t.starts_with("0.0292") ? "t1" : t));
  }
  CHECK(cells == std::multiset<std::string>{"20@t1", "20@0.5", "25@t1", "25@0.5", "27@t1", "27@0.5"});
}
