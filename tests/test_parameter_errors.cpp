// The library's errors in its own terms: every bad parameter value throws
// ParameterError naming the library's parameter (wamsep/error.hpp), never a CLI option; the
// liblinear-style checks (check_metric_options, check_basis_options, check_synthetic_spec) refuse
// every field out of range and accept the defaults and the ends of each range.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <functional>
#include <iterator>
#include <limits>
#include <set>
#include <string>

#include "wamsep/metric_sweep.hpp"
#include "wamsep/pairwise.hpp"
#include "wamsep/separability_metric.hpp"
#include "wamsep/steerability.hpp"
#include "wamsep/subspace_basis.hpp"
#include "analysis/synthetic_dump.hpp"
#include "wamsep/task_grouping.hpp"
#include "wamsep/dump_reader.hpp"
#include "io/dump_writer.hpp"
#include "wamsep/error.hpp"

using namespace wam;

namespace {

const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Runs `call`, which must throw a ParameterError for `expected`: what() is one line,
// "<parameter_name>: <detail>", and names no CLI option.
void expect_parameter_error(const std::function<void()>& call, Parameter expected, const std::string& detail_part = "") {
  try {
    call();
    FAIL("expected a ParameterError for " << parameter_name(expected));
  } catch (const ParameterError& error) {
    const std::string what = error.what();
    INFO(what);
    CHECK(error.parameter() == expected);
    CHECK(what.rfind(std::string(parameter_name(expected)) + ": ", 0) == 0);
    CHECK(what == std::string(parameter_name(expected)) + ": " + error.detail());
    CHECK(what.find("--") == std::string::npos);
    CHECK(what.find('\n') == std::string::npos);
    CHECK(!std::string(error.detail()).empty());
    if (!detail_part.empty()) CHECK(what.find(detail_part) != std::string::npos);
  }
}

analysis::MetricOptions metric_with(const std::function<void(analysis::MetricOptions&)>& change) {
  analysis::MetricOptions options;
  change(options);
  return options;
}

analysis::BasisOptions basis_with(const std::function<void(analysis::BasisOptions&)>& change) {
  analysis::BasisOptions options;
  change(options);
  return options;
}

analysis::SyntheticDumpSpec spec_with(const std::function<void(analysis::SyntheticDumpSpec&)>& change) {
  analysis::SyntheticDumpSpec spec;
  change(spec);
  return spec;
}

}  // namespace

TEST_CASE("parameter errors: every Parameter has a name in the library's terms", "[parameter_errors]") {
  std::set<std::string> names;
  const auto count = static_cast<int>(std::size(kParameters));
  for (int i = 0; i < count; ++i) {
    const Parameter parameter = kParameters[i];
    CHECK(static_cast<int>(parameter) == i);  // kParameters lists every enumerator, in order
    const char* name = parameter_name(parameter);
    REQUIRE(name != nullptr);
    INFO(name);
    CHECK(std::string(name).find("--") == std::string::npos);
    CHECK(std::string(name).find(' ') == std::string::npos);
    CHECK(names.insert(name).second);
  }
  CHECK(parameter_name(static_cast<Parameter>(count)) == nullptr);  // no enumerator past the list
}

TEST_CASE("parameter errors: ParameterError is an invalid_argument, one escaped line", "[parameter_errors]") {
  const ParameterError error(Parameter::selection_tasks, "'bad\ntask' is not in the dump (it holds a, b)");
  CHECK(std::string(error.what()) == "SweepSelection::tasks: 'bad\\ntask' is not in the dump (it holds a, b)");
  CHECK(std::string(error.detail()) == "'bad\\ntask' is not in the dump (it holds a, b)");
  CHECK(error.parameter() == Parameter::selection_tasks);
  const ParameterError copy = error;
  CHECK(std::string(copy.detail()) == error.detail());
  CHECK_THROWS_AS(throw error, std::invalid_argument);
}

TEST_CASE("parameter errors: the parse functions name their parameter", "[parameter_errors]") {
  expect_parameter_error([] { analysis::parse_point_scaling("foo"); }, Parameter::metric_scaling, "'foo' is not a scaling");
  expect_parameter_error([] { analysis::parse_point_scaling(""); }, Parameter::metric_scaling);
  expect_parameter_error([] { analysis::parse_pair_summary("max"); }, Parameter::pair_summary, "'max' is not a summary");
  expect_parameter_error([] { analysis::parse_link_rule("bogus"); }, Parameter::link_rule, "'bogus' is not a grouping rule");
  expect_parameter_error([] { analysis::parse_groups("0,0", 10); }, Parameter::synth_groups, "'0' is not a new task index");
  expect_parameter_error([] { analysis::parse_groups("x", 10); }, Parameter::synth_groups);
  expect_parameter_error([] { analysis::parse_groups("0,5", 3); }, Parameter::synth_groups, "in 0..2");
  CHECK(analysis::parse_point_scaling("standardize") == analysis::PointScaling::standardize);
  CHECK(analysis::parse_pair_summary("mean") == analysis::PairSummary::mean);
  CHECK(analysis::parse_link_rule("threshold") == analysis::LinkRule::threshold);
  CHECK(analysis::parse_groups("0,2;1", 3) == std::vector<std::vector<int>>{{0, 2}, {1}});
}

TEST_CASE("parameter errors: check_metric_options refuses every field out of range", "[parameter_errors]") {
  using analysis::MetricOptions;
  CHECK_NOTHROW(analysis::check_metric_options({}));
  CHECK_NOTHROW(analysis::check_metric_options(metric_with([](MetricOptions& o) {
    o.svm.C = svm::kMaxExactC;
    o.svm.tolerance = analysis::kMaxSvmTolerance;
    o.svm.max_iterations = 1;
    o.pca.k = analysis::kMaxComponents;
    o.chance.permutations = analysis::kMaxPermutations;
    o.chance.cv_folds = analysis::kMaxCvFolds;
  })));
  CHECK_NOTHROW(analysis::check_metric_options(metric_with([](MetricOptions& o) {
    o.svm.C = 1e-300;
    o.pca.k = 1;
    o.chance.permutations = 0;
    o.chance.cv_folds = 2;
    o.scaling = analysis::PointScaling::none;
  })));
  for (double C : {0.0, -1.0, 2e15, kNaN, kInf, -kInf})
    expect_parameter_error([C] { analysis::check_metric_options(metric_with([C](MetricOptions& o) { o.svm.C = C; })); },
                           Parameter::metric_C, "expected a number in (0, 1e+15]");
  for (int k : {0, -1, analysis::kMaxComponents + 1})
    expect_parameter_error([k] { analysis::check_metric_options(metric_with([k](MetricOptions& o) { o.pca.k = k; })); },
                           Parameter::metric_components, "expected 1 to 16");
  for (double tolerance : {0.0, -1e-7, 0.2, kNaN, kInf})
    expect_parameter_error(
        [tolerance] { analysis::check_metric_options(metric_with([tolerance](MetricOptions& o) { o.svm.tolerance = tolerance; })); },
        Parameter::metric_tolerance);
  expect_parameter_error([] { analysis::check_metric_options(metric_with([](MetricOptions& o) { o.svm.max_iterations = 0; })); },
                         Parameter::metric_max_iterations);
  for (int permutations : {-1, analysis::kMaxPermutations + 1})
    expect_parameter_error(
        [permutations] {
          analysis::check_metric_options(metric_with([permutations](MetricOptions& o) { o.chance.permutations = permutations; }));
        },
        Parameter::metric_permutations);
  for (int folds : {-2, 1, analysis::kMaxCvFolds + 1})
    expect_parameter_error(
        [folds] { analysis::check_metric_options(metric_with([folds](MetricOptions& o) { o.chance.cv_folds = folds; })); },
        Parameter::metric_cv_folds, "expected 0 (off) or 2 to 100 folds");
  expect_parameter_error(
      [] { analysis::check_metric_options(metric_with([](MetricOptions& o) { o.scaling = static_cast<analysis::PointScaling>(7); })); },
      Parameter::metric_scaling);
}

TEST_CASE("parameter errors: the metric and the sweep check their options before anything else", "[parameter_errors]") {
  const auto bad = metric_with([](analysis::MetricOptions& o) { o.chance.cv_folds = 1; });
  analysis::MetricWorkspace workspace;
  // No slab at all: the check comes first.
  expect_parameter_error([&] { analysis::measure_separability({}, 4, bad, workspace); }, Parameter::metric_cv_folds);
  const auto dumps = io::DumpSet::open({example});
  const auto groups = analysis::select_task_groups(dumps, {});
  std::vector<analysis::TaskSet> sets = {{0, {groups[0].entries[0]}}};
  expect_parameter_error([&] { analysis::run_metric_sweep(dumps, groups, sets, bad, 1); }, Parameter::metric_cv_folds);
  expect_parameter_error([&] { analysis::run_pairwise(dumps, groups, metric_with([](auto& o) { o.svm.C = 0; }), 1); },
                         Parameter::metric_C);
}

TEST_CASE("parameter errors: the selection names what the dumps do not hold", "[parameter_errors]") {
  const auto dumps = io::DumpSet::open({example});
  const auto select = [&](const analysis::SweepSelection& selection) { analysis::select_task_groups(dumps, selection); };
  expect_parameter_error([&] { select({{"nosuch"}, {}, {}, {}}); }, Parameter::selection_perturbations,
                         "'nosuch' is not in the dump (it holds camera, gripper)");
  expect_parameter_error([&] { select({{}, {"nosuch"}, {}, {}}); }, Parameter::selection_tasks, "'nosuch' is not in the dump");
  expect_parameter_error([&] { select({{}, {}, {999}, {}}); }, Parameter::selection_layers,
                         "layer 999 is not in /layers of " + example + " (it holds 0, 1, 2");
  expect_parameter_error([&] { select({{}, {}, {}, {0.5}}); }, Parameter::selection_timesteps,
                         "0.5 is not in /timesteps of " + example + " (it holds 0, 1, 2)");
  CHECK(analysis::select_task_groups(dumps, {{"camera"}, {"task_1"}, {3}, {2}}).size() == 1);
}

TEST_CASE("parameter errors: the bases check their options and layer groups", "[parameter_errors]") {
  using analysis::BasisOptions;
  CHECK_NOTHROW(analysis::check_basis_options({}));
  CHECK_NOTHROW(analysis::check_basis_options(basis_with([](BasisOptions& o) {
    o.svd.k = analysis::kMaxBasisRank;
    o.svd.oversampling = 0;
    o.svd.power_iterations = analysis::kMaxPowerIterations;
    o.svd.threads = analysis::kMaxThreads;
    o.memory_bytes = 1;
  })));
  CHECK_NOTHROW(analysis::check_basis_options(basis_with([](BasisOptions& o) { o.svd.power_iterations = -1; })));
  for (int k : {0, analysis::kMaxBasisRank + 1})
    expect_parameter_error([k] { analysis::check_basis_options(basis_with([k](BasisOptions& o) { o.svd.k = k; })); },
                           Parameter::basis_k, "expected 1 to 4096");
  for (int p : {-1, analysis::kMaxOversampling + 1})
    expect_parameter_error([p] { analysis::check_basis_options(basis_with([p](BasisOptions& o) { o.svd.oversampling = p; })); },
                           Parameter::basis_oversampling);
  for (int q : {-2, analysis::kMaxPowerIterations + 1})
    expect_parameter_error([q] { analysis::check_basis_options(basis_with([q](BasisOptions& o) { o.svd.power_iterations = q; })); },
                           Parameter::basis_power_iterations);
  for (int threads : {0, analysis::kMaxThreads + 1})
    expect_parameter_error(
        [threads] { analysis::check_basis_options(basis_with([threads](BasisOptions& o) { o.svd.threads = threads; })); },
        Parameter::basis_threads);
  expect_parameter_error([] { analysis::check_basis_options(basis_with([](BasisOptions& o) { o.memory_bytes = 0; })); },
                         Parameter::basis_memory_bytes);

  const auto dumps = io::DumpSet::open({example});
  const auto groups = analysis::select_task_groups(dumps, {{"camera"}, {"task_0"}, {}, {0}});
  expect_parameter_error([&] { analysis::plan_basis_jobs(dumps, groups, {{0, 99}}, false); }, Parameter::basis_layer_groups,
                         "layer 99 is not in /layers of " + example);
  const auto jobs = analysis::plan_basis_jobs(dumps, groups, {}, false);
  REQUIRE(!jobs.empty());
  expect_parameter_error(
      [&] { analysis::compute_subspace_basis(dumps, jobs.front(), basis_with([](BasisOptions& o) { o.svd.k = 0; })); },
      Parameter::basis_k);
}

TEST_CASE("parameter errors: check_synthetic_spec names the field", "[parameter_errors]") {
  using analysis::SyntheticDumpSpec;
  CHECK_NOTHROW(analysis::check_synthetic_spec({}));
  const std::vector<std::pair<std::function<void(SyntheticDumpSpec&)>, Parameter>> table = {
      {[](SyntheticDumpSpec& s) { s.tasks = 0; }, Parameter::synth_tasks},
      {[](SyntheticDumpSpec& s) { s.tasks = 10001; }, Parameter::synth_tasks},
      {[](SyntheticDumpSpec& s) { s.layers = 0; }, Parameter::synth_layers},
      {[](SyntheticDumpSpec& s) { s.timesteps = 4097; }, Parameter::synth_timesteps},
      {[](SyntheticDumpSpec& s) { s.pairs = 0; }, Parameter::synth_pairs},
      {[](SyntheticDumpSpec& s) { s.pairs = 2000000000; }, Parameter::synth_pairs},
      {[](SyntheticDumpSpec& s) { s.rows = -1; }, Parameter::synth_rows},
      {[](SyntheticDumpSpec& s) { s.rows = 100000000; }, Parameter::synth_rows},
      {[](SyntheticDumpSpec& s) { s.perturbations = {}; }, Parameter::synth_perturbations},
      {[](SyntheticDumpSpec& s) { s.perturbations = {"a/b"}; }, Parameter::synth_perturbations},
      {[](SyntheticDumpSpec& s) { s.dim = 10; }, Parameter::synth_dim},
      {[](SyntheticDumpSpec& s) { s.strength = -1; }, Parameter::synth_strength},
      {[](SyntheticDumpSpec& s) { s.strength = kNaN; }, Parameter::synth_strength},
      {[](SyntheticDumpSpec& s) { s.model = ""; }, Parameter::synth_model},
      {[](SyntheticDumpSpec& s) { s.module = ""; }, Parameter::synth_module},
      {[](SyntheticDumpSpec& s) { s.dtype = "int8"; }, Parameter::synth_dtype},
  };
  for (const auto& [change, parameter] : table)
    expect_parameter_error([&] { analysis::check_synthetic_spec(spec_with(change)); }, parameter);
  // write_synthetic_dump checks first: nothing is written.
  const std::string path = std::string(WAM_BINARY_DIR) + "/parameter_errors_synth.h5";
  std::filesystem::remove(path);
  expect_parameter_error([&] { analysis::write_synthetic_dump(path, spec_with([](SyntheticDumpSpec& s) { s.dtype = "int8"; })); },
                         Parameter::synth_dtype, "'int8' is not supported; expected float16, float32 or float64");
  CHECK(!std::filesystem::exists(path));
}

TEST_CASE("parameter errors: the dump writer refuses an unknown dtype", "[parameter_errors]") {
  const std::string path = std::string(WAM_BINARY_DIR) + "/parameter_errors_writer.h5";
  std::filesystem::remove(path);
  io::DumpWriterOptions options;
  options.dtype = "int8";
  expect_parameter_error([&] { io::DumpWriter(path, "m", "action", {0}, {0.0}, options); }, Parameter::dump_dtype,
                         "'int8' is not supported; expected float16, float32 or float64");
  CHECK(!std::filesystem::exists(path));
  for (const auto& file : std::filesystem::directory_iterator(WAM_BINARY_DIR))  // nor its temporary
    CHECK(file.path().filename().string().rfind(".parameter_errors_writer.h5", 0) != 0);
}

TEST_CASE("parameter errors: input errors of the library name no CLI option either", "[parameter_errors]") {
  try {
    analysis::correlate({0.1, 0.2}, {0.3, 0.1});
    FAIL("expected an InputError");
  } catch (const InputError& error) {
    CHECK(std::string(error.what()).rfind("2 matched (hinge loss, steering gain) pairs", 0) == 0);
  }
  CHECK_THROWS_WITH(analysis::correlate({0.1, 0.1, 0.1}, {0.3, 0.1, 0.2}), !Catch::Contains("--"));
}
