// The separability sweep end to end: planted structure is recovered, every row converges,
// outputs carry the options, and --threads changes no byte.
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "wamsep/metric_sweep.hpp"
#include "analysis/metric_sweep_plan.hpp"
#include "analysis/pairing.hpp"
#include "analysis/random_stream.hpp"
#include "analysis/synthetic_dump.hpp"
#include "analysis/sweep_table.hpp"
#include "cli_runner.hpp"
#include "io/dump_writer.hpp"
#include "wamsep/dump_reader.hpp"
#include "wamsep/error.hpp"

using namespace wam;

namespace {

std::string work_dir() {
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "test_separability";
  std::filesystem::create_directories(dir);
  return dir.string();
}

// Tasks 0, 1 share a direction, task 2 has its own, task 3 has none.
const std::string& planted_dump() {
  static const std::string path = [] {
    analysis::SyntheticDumpSpec spec;
    spec.tasks = 4;
    spec.layers = 8;
    spec.timesteps = 2;
    spec.pairs = 20;
    spec.dim = 64;
    spec.groups = {{0, 1}, {2}};
    spec.seed = 11;
    const std::string file = work_dir() + "/planted.h5";
    analysis::write_synthetic_dump(file, spec);
    return file;
  }();
  return path;
}

struct Sweep {
  io::DumpSet dumps;
  std::vector<analysis::TaskGroup> groups;
  std::vector<analysis::TaskSet> sets;
  analysis::SweepResults results;
};

Sweep run_singletons(const std::string& path, const analysis::MetricOptions& options, int threads) {
  Sweep sweep{io::DumpSet::open({path}), {}, {}, {}};
  sweep.groups = analysis::select_task_groups(sweep.dumps, {});
  sweep.sets = analysis::single_task_sets(sweep.groups);
  sweep.results = analysis::run_metric_sweep(sweep.dumps, sweep.groups, sweep.sets, options, threads);
  return sweep;
}

}  // namespace

TEST_CASE("planted separability is recovered per task, layer and timestep", "[separability]") {
  const auto sweep = run_singletons(planted_dump(), {}, 2);
  REQUIRE(sweep.sets.size() == 4);
  analysis::SyntheticDumpSpec spec;
  spec.layers = 8;
  spec.timesteps = 2;
  for (std::size_t s = 0; s < 4; ++s) {
    for (int l = 0; l < 8; ++l)
      for (int t = 0; t < 2; ++t) {
        const auto& r = sweep.results.results[s][l * 2 + t];
        INFO("task " << s << " layer " << l << " timestep " << t << " hinge " << r.svm.mean_hinge);
        CHECK(r.svm.converged);
        CHECK(std::isfinite(r.svm.mean_hinge));
        if (s == 3) CHECK(r.svm.mean_hinge > 0.7);                                       // no direction at all
        else if (analysis::planted_strength(spec, l, t) > 0.8) CHECK(r.svm.mean_hinge < 0.1);  // planted shift
        else if (analysis::planted_strength(spec, l, t) > 0.6) CHECK(r.svm.mean_hinge < 0.2);
        if (l == 0) CHECK(r.svm.mean_hinge > 0.5);                                       // ramp starts near 0
      }
  }
}

TEST_CASE("unequal set sizes pair cyclically and drop no sample", "[separability]") {
  io::TaskEntry entry;
  entry.n_pos = 5;
  entry.n_neg = 3;
  const auto pairing = analysis::contrast_pairs(entry);
  CHECK(pairing.rule == analysis::PairingRule::cyclic);
  REQUIRE(pairing.pairs.size() == 5);
  CHECK(pairing.pairs[3] == std::pair<std::int64_t, std::int64_t>{3, 0});
  CHECK(pairing.pairs[4] == std::pair<std::int64_t, std::int64_t>{4, 1});
  entry.pairs = {{1, 2}};
  CHECK(analysis::contrast_pairs(entry).rule == analysis::PairingRule::explicit_pairs);
}

TEST_CASE("the loss does not depend on the overall activation scale with the default scaling", "[separability]") {
  // Same data scaled by 1000: projections scale, the rms-scaled points and so the loss do not.
  const std::int64_t n = 12, dim = 16;
  std::vector<float> pos(n * dim), neg(n * dim), pos_big(n * dim), neg_big(n * dim);
  for (std::int64_t i = 0; i < n * dim; ++i) {
    pos[i] = static_cast<float>(std::sin(0.37 * i) + (i % dim == 3 ? 0.8 : 0.0));
    neg[i] = static_cast<float>(std::cos(0.91 * i));
    pos_big[i] = 1000.f * pos[i];
    neg_big[i] = 1000.f * neg[i];
  }
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
  for (std::int64_t i = 0; i < n; ++i) pairs.emplace_back(i, i);
  analysis::MetricWorkspace workspace;
  const auto small = analysis::measure_separability({{pos.data(), n, neg.data(), n, &pairs}}, dim, {}, workspace);
  const auto big = analysis::measure_separability({{pos_big.data(), n, neg_big.data(), n, &pairs}}, dim, {}, workspace);
  CHECK(small.svm.mean_hinge == Approx(big.svm.mean_hinge).margin(1e-5));
  analysis::MetricOptions raw;
  raw.scaling = analysis::PointScaling::none;
  const auto raw_big = analysis::measure_separability({{pos_big.data(), n, neg_big.data(), n, &pairs}}, dim, raw, workspace);
  CHECK(raw_big.scale == 1.0);
}

TEST_CASE("separability CLI writes CSV, JSON and HDF5 with options, identical for any --threads", "[separability]") {
  const std::string dir = work_dir();
  std::map<int, std::map<std::string, std::string>> outputs;
  for (int threads : {1, 2, 4}) {
    const std::string prefix = dir + "/threads_" + std::to_string(threads) + "/sep";
    std::filesystem::create_directories(std::filesystem::path(prefix).parent_path());
    const CliResult result = run_cli("separability " + planted_dump() + " --threads " + std::to_string(threads) + " -o " + prefix);
    INFO(result.err);
    REQUIRE(result.exit_code == 0);
    // The one warning: with 20 pairs every row's third direction lies in the dump's flat noise bulk.
    CHECK(result.err.rfind("wam-separability: warning: 64 of 64 rows have a flat spectrum", 0) == 0);
    CHECK(std::count(result.err.begin(), result.err.end(), '\n') == 1);
    outputs[threads]["stdout"] = result.out;
    for (const std::string ext : {".csv", ".json", ".h5"}) outputs[threads][ext] = read_whole_file(prefix + ext);
  }
  for (const std::string key : {"stdout", ".csv", ".json", ".h5"}) {
    INFO(key);
    CHECK(!outputs[1][key].empty());
    CHECK(outputs[1][key] == outputs[2][key]);
    CHECK(outputs[1][key] == outputs[4][key]);
  }
  const auto& csv = outputs[1][".csv"];
  CHECK(csv.rfind("model,perturbation,task,layer,timestep,", 0) == 0);  // a plain table: the header first
  CHECK(count_lines(csv) == 1 + 4 * 8 * 2);  // header, rows
  CHECK(csv.find("nan") == std::string::npos);
  CHECK(csv.find('#') == std::string::npos);
  // The options, typed, are in the JSON beside it.
  const auto& json = outputs[1][".json"];
  CHECK(json.find("\"hinge_loss\":") != std::string::npos);
  CHECK(json.find("\"C\": 10,") != std::string::npos);
  CHECK(json.find("\"scale\": \"rms\",") != std::string::npos);
  CHECK(json.find("\"center\": false,") != std::string::npos);
  CHECK(json.find("\"permutations\": 100,") != std::string::npos);
  CHECK(json.find("\"sep.csv\": {") != std::string::npos);  // the files it describes
  CHECK(json.find("\"sep_summary.csv\": {") != std::string::npos);
  CHECK(outputs[1]["stdout"].find("task_3") != std::string::npos);
  CHECK(outputs[1]["stdout"].find("16/16") != std::string::npos);  // 8 layers x 2 timesteps, all converged
}

TEST_CASE("separability selection options and their errors", "[separability]") {
  const CliResult ok = run_cli("separability " + planted_dump() + " --tasks task_1 --layers 5-7 --timesteps 1 --markdown");
  INFO(ok.err);
  REQUIRE(ok.exit_code == 0);
  CHECK(ok.out.find("| task_1 |") != std::string::npos);
  CHECK(ok.out.find("task_0") == std::string::npos);
  const CliResult bad_task = run_cli("separability " + planted_dump() + " --tasks task_9");
  CHECK(bad_task.exit_code == 2);  // a bad option value, also when it is the dump that lacks it
  CHECK(bad_task.err.find("--tasks: 'task_9' is not in the dump") != std::string::npos);
  const CliResult bad_layer = run_cli("separability " + planted_dump() + " --layers 40");
  CHECK(bad_layer.exit_code == 2);
  CHECK(bad_layer.err.find("--layers: layer 40 is not in /layers") != std::string::npos);
  const CliResult bad_scale = run_cli("separability " + planted_dump() + " --scale huge");
  CHECK(bad_scale.exit_code == 2);
  CHECK(bad_scale.err.find("--scale: 'huge'") != std::string::npos);
  const CliResult bad_c = run_cli("separability " + planted_dump() + " -C -1");
  CHECK(bad_c.exit_code == 2);
  CHECK(count_lines(bad_c.err) == 1);
  const CliResult missing = run_cli("separability " + std::string(WAM_BINARY_DIR) + "/none.h5");
  CHECK(missing.exit_code == 1);
  CHECK(count_lines(missing.err) == 1);
}

namespace {

const std::string faults = std::string(WAM_SOURCE_DIR) + "/tests/faults/";
const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";

// The value of a column in every data row of a CSV written by the tool (no field holding a comma).
std::vector<std::string> csv_column(const std::string& path, const std::string& name) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> header, values;
  auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream stream(text);
    for (std::string cell; std::getline(stream, cell, ',');) cells.push_back(cell);
    return cells;
  };
  while (std::getline(in, line)) {
    if (header.empty()) {
      header = split(line);
      continue;
    }
    const auto cells = split(line);
    for (std::size_t i = 0; i < header.size() && i < cells.size(); ++i)
      if (header[i] == name) values.push_back(cells[i]);
  }
  return values;
}

}  // namespace

TEST_CASE("every SVM command refuses a C outside 0 < C <= 1e15 with exit 2 and one line naming -C", "[separability]") {
  const std::string out = std::string(WAM_BINARY_DIR) + "/huge_c";
  // 1e307 and up crashed the solver (SIGSEGV); the refusal comes before any dump is read.
  for (const std::string c : {"1e308", "1e307", "5e307", "1.7976931348623157e308", "1e16", "0", "-1", "nan", "inf", "-inf"})
    for (const std::string command : {"separability", "pairwise", "groups", "predict", "analyze"}) {
      const CliResult r = run_cli(command + " " + example + " -C " + c + " -o " + out);
      INFO(command << " -C " << c << ": " << r.err);
      CHECK(r.exit_code == 2);
      CHECK(count_lines(r.err) == 1);
      CHECK(r.err.find("-C: expected a number in (0, 1e+15]") != std::string::npos);
    }
  const CliResult edge = run_cli("separability " + example + " -C 1e15 --tasks task_0 --layers 0 -o " + out);
  INFO(edge.err);
  REQUIRE(edge.exit_code == 0);
  for (const auto& converged : csv_column(out + ".csv", "svm_converged")) CHECK(converged == "true");
}

TEST_CASE("dumps narrower than k (D = 1 and 2) use D principal directions and say so", "[separability]") {
  const std::string out = std::string(WAM_BINARY_DIR) + "/narrow";
  for (const int D : {1, 2}) {
    const std::string dump = faults + "narrow_d" + std::to_string(D) + ".h5";
    INFO("D = " << D);
    const CliResult inspect = run_cli("inspect " + dump);
    CHECK(inspect.exit_code == 0);
    for (const std::string command : {"separability", "pairwise"}) {
      const CliResult r = run_cli(command + " " + dump + " -o " + out);
      INFO(command << ": " << r.err);
      REQUIRE(r.exit_code == 0);
      CHECK(r.err.find("warning: " + dump + ": D = " + std::to_string(D) + " is less than --components 3") != std::string::npos);
      const auto components = csv_column(out + ".csv", "components");
      REQUIRE(components.size() == (command == std::string("pairwise") ? 12u : 8u));  // (2 or 3 sets) x 2 x 2
      for (const auto& c : components) CHECK(c == std::to_string(D));
      // separability's JSON holds the rows too; pairwise's the options (and what each file holds).
      const std::string json = read_whole_file(out + ".json");
      CHECK(json.find("\"components\": " + std::string(command == std::string("pairwise") ? "3" : std::to_string(D))) != std::string::npos);
      if (command == std::string("separability"))
        CHECK(r.out.find("k = 3 (" + std::to_string(D) + " where D = " + std::to_string(D) + " < k") != std::string::npos);
    }
    // -k above D is refused (exit 2, naming -k and D); -k = D works.
    const CliResult too_wide = run_cli("basis " + dump + " -k 3 -o " + out + ".h5");
    CHECK(too_wide.exit_code == 2);
    CHECK(too_wide.err.find("-k: 3 is more than the width D = " + std::to_string(D)) != std::string::npos);
    CHECK(run_cli("basis " + dump + " -k " + std::to_string(D) + " -o " + out + ".h5").exit_code == 0);
  }
  // The campaign's D = 2 file (one task) as well.
  const CliResult d2 = run_cli("separability " + faults + "d2.h5 -o " + out);
  CHECK(d2.exit_code == 0);
  for (const auto& c : csv_column(out + ".csv", "components")) CHECK(c == "2");
}

TEST_CASE("pooled rank-1 contrast rows (Lanczos size) run in every pairwise command", "[separability]") {
  const std::string dump = faults + "rank1_pooled_slab.h5";
  const std::string out = std::string(WAM_BINARY_DIR) + "/rank1_pooled";
  for (const std::string command : {"pairwise", "groups", "predict", "analyze"}) {
    const CliResult r = run_cli(command + " " + dump + " -o " + out);
    INFO(command << ": " << r.err);
    CHECK(r.exit_code == 0);  // was exit 3, "TridiagEigen: eigen decomposition failed"
  }
  REQUIRE(run_cli("pairwise " + dump + " -o " + out).exit_code == 0);
  const auto rank = csv_column(out + ".csv", "pca_rank");
  const auto n_pairs = csv_column(out + ".csv", "n_pairs");
  REQUIRE(rank.size() == 3u);  // task_4, task_5 and the pooled pair
  CHECK(n_pairs.back() == "48");
  CHECK(rank.back() == "1");
}

TEST_CASE("the sweep plan reads each slab once per unit, in (group, layer, timestep) order, before computing", "[separability]") {
  const auto dumps = io::DumpSet::open({planted_dump()});
  auto groups = analysis::select_task_groups(dumps, {});
  REQUIRE(groups.size() == 1);
  groups[0].layer_positions = {1, 4};
  groups[0].timestep_positions = {0, 1};
  std::vector<analysis::TaskSet> singles;
  for (std::size_t e : groups[0].entries) singles.push_back({0, {e}});
  // Separability: every entry serves one set, so each set is a unit of its own.
  const auto plan = analysis::plan_metric_sweep(dumps, groups, singles, {});
  REQUIRE(plan.groups[0].units.size() == singles.size());
  REQUIRE(plan.slabs.size() == 2 * 2 * singles.size());
  CHECK(plan.slabs[0].where == std::pair<int, int>{1, 0});
  CHECK(plan.slabs[singles.size()].where == std::pair<int, int>{1, 1});
  CHECK(plan.slabs.back().where == std::pair<int, int>{4, 1});
  CHECK(plan.slabs.back().index == 3);
  for (std::size_t s = 0; s < singles.size(); ++s) CHECK(plan.cells[s] == 4);
  CHECK(plan.items_per_slab == std::vector<std::size_t>(plan.slabs.size(), 1));
  // Pooled pairs share their entries: one unit holds every set and reads every entry once.
  std::vector<analysis::TaskSet> pairs = singles;
  pairs.push_back({0, {groups[0].entries[0], groups[0].entries[1]}});
  const auto pooled = analysis::plan_metric_sweep(dumps, groups, pairs, {});
  REQUIRE(pooled.groups[0].units.size() == 1);
  CHECK(pooled.groups[0].units[0].needed == groups[0].entries);
  CHECK(pooled.items_per_slab == std::vector<std::size_t>(4, pairs.size()));
  // The plan's execution is run_metric_sweep.
  const auto executed = analysis::execute_metric_sweep(plan, dumps, singles, {}, 2);
  const auto direct = analysis::run_metric_sweep(dumps, groups, singles, {}, 2);
  for (std::size_t s = 0; s < singles.size(); ++s)
    for (std::size_t c = 0; c < 4; ++c) CHECK(executed.results[s][c].svm.mean_hinge == direct.results[s][c].svm.mean_hinge);
}

TEST_CASE("timesteps are selected by value within a relative 1e-6: float32 timesteps stored as float64 match their text",
          "[separability]") {
  const std::string path = work_dir() + "/float32_timesteps.h5";
  const double stored = static_cast<double>(0.0292f);  // 0.029200000688433647
  {
    io::DumpWriter writer(path, "m", "action", {0}, {stored, 1.0, 1.0000001}, {});
    writer.add_task("p", "t", 2, 2, 3, 0);
    const std::vector<float> values(2 * 3, 1.0f);
    for (int t = 0; t < 3; ++t)
      for (auto side : {io::Side::pos, io::Side::neg}) writer.write_pooled("p", "t", side, 0, t, values.data());
    writer.commit();
  }
  const auto dumps = io::DumpSet::open({path});
  analysis::SweepSelection selection;
  selection.timesteps = {0.0292};
  const auto groups = analysis::select_task_groups(dumps, selection);
  REQUIRE(groups.size() == 1);
  CHECK(groups[0].timestep_positions == std::vector<int>{0});
  selection.timesteps = {0.0293};  // 3e-3 away: not a match
  CHECK_THROWS_AS(analysis::select_task_groups(dumps, selection), ParameterError);
  selection.timesteps = {1.0000001, 1.0};  // exact matches win over near ones
  CHECK(analysis::select_task_groups(dumps, selection)[0].timestep_positions == std::vector<int>{2, 1});
  selection.timesteps = {1.00000005};  // near both 1.0 and 1.0000001, equal to neither: ambiguous, refused
  CHECK_THROWS_WITH(analysis::select_task_groups(dumps, selection), Catch::Contains("matches more than one value"));
}

TEST_CASE("separability and pairwise: a sweep larger than --memory stops before any read", "[separability]") {
  for (const std::string command : {"separability", "pairwise"}) {
    INFO(command);
    const std::string prefix = std::string(WAM_BINARY_DIR) + "/memory_bound_" + command;
    std::filesystem::remove(prefix + ".csv");
    const CliResult small = run_cli(command + " " + example + " --memory 64K --permutations 0 -o " + prefix);
    INFO(small.err);
    CHECK(small.exit_code == 2);  // a bad option value for these dumps
    CHECK(count_lines(small.err) == 1);
    CHECK(small.err.find("--memory: 0.1 MiB is too little for the slabs of " + example + ": /perturbations/") != std::string::npos);
    CHECK(small.err.find("give at least") != std::string::npos);
    CHECK(!std::filesystem::exists(prefix + ".csv"));  // no partial output
    // The amount it names is enough.
    const auto at = small.err.find("give at least ") + std::string("give at least ").size();
    const std::string enough = small.err.substr(at, small.err.find('M', at) + 1 - at);
    const CliResult ok = run_cli(command + " " + example + " --memory " + enough + " --permutations 0 -o " + prefix);
    INFO(ok.err);
    CHECK(ok.exit_code == 0);
  }
}

TEST_CASE("sweep tables are built from their schema; single_task_sets is one set per task; the stream key names the set",
          "[separability]") {
  analysis::MetricOptions options;
  options.chance.permutations = 5;
  options.chance.cv_folds = 2;
  const auto sweep = run_singletons(planted_dump(), options, 2);
  REQUIRE(sweep.sets.size() == 4);  // one per task of the one group, in entry order
  for (std::size_t s = 0; s < sweep.sets.size(); ++s) {
    CHECK(sweep.sets[s].group == 0);
    CHECK(sweep.sets[s].entries == std::vector<std::size_t>{sweep.groups[0].entries[s]});
  }
  for (const auto columns : {analysis::TaskColumns::single, analysis::TaskColumns::pair}) {
    const auto table = analysis::sweep_table(sweep.dumps, sweep.groups, sweep.sets, sweep.results, 0.05, columns);
    const auto schema = analysis::sweep_row_schema(columns, true, true, true);
    REQUIRE(table.columns().size() == schema.size());
    for (std::size_t c = 0; c < schema.size(); ++c) {
      CHECK(table.columns()[c].name == schema[c].name);
      CHECK(table.columns()[c].description == schema[c].description);
    }
  }
  // Without identity, null and CV: the metric's own columns, starting at n_pos.
  const auto bare = analysis::sweep_row_schema(analysis::TaskColumns::single, false, false, false);
  CHECK(bare.front().name == "n_pos");
  CHECK(bare.back().name == "contrast_note");  // the paired-contrast block closes every row
  // The key of a set: its names joined by newlines.
  CHECK(analysis::task_set_key({"m", "p", "a", "b"}) == analysis::stream_key("m\np\na\nb"));
  CHECK(analysis::task_set_key({"m", "p", "a"}) != analysis::task_set_key({"m", "pa"}));
}
