// The inputs of lqr, dynamics and basis at their edges (issue 26, the second fault campaign's D1-D4
// and its minor items): every value the WA-LQR computation uses is checked (finite, within the
// bounds where its arithmetic is exact), a Riccati quantity that overflows is an error naming the
// timestep, the chunk and the stage, the options are bounded, the basis, dynamics and CSV readers
// refuse every shape they do not expect with exit 1 (never 3), a basis of huge or tiny finite
// activations is the scaled basis of the plain ones, and an empty selection is an error. The
// files are generated here (a small synth dump, its basis and dynamics) and then damaged with the
// HDF5 C API as the campaign's files in shared/faults/r2/ were.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <hdf5.h>
#include <unistd.h>
#include <limits>
#include <vector>

#include "analysis/significance.hpp"
#include "cli_runner.hpp"
#include "io/hdf5_reader.hpp"
#include "io/hdf5_write.hpp"
#include "pca/normal_sampler.hpp"
#include "wamsep/randomized_svd.hpp"

namespace {

namespace fs = std::filesystem;

struct Files {
  std::string dir, dump, basis, dynamics;
};

// Removes this process's folder at exit.
struct FolderRemover {
  std::string dir;
  ~FolderRemover() {
    std::error_code ignored;
    fs::remove_all(dir, ignored);
  }
};

// synth -> basis -> dynamics once for the whole executable (a D = 32 dump: well under a second).
const Files& files() {
  static const Files made = [] {
    Files f;
    f.dir = fresh_test_dir("lqr_inputs_" + std::to_string(::getpid()));  // CTest runs the cases in parallel processes
    f.dump = f.dir + "/small.h5";
    f.basis = f.dir + "/basis.h5";
    f.dynamics = f.dir + "/dyn.h5";
    const auto run = [](const std::string& args) {
      const CliResult r = run_cli(args);
      INFO(args << "\n" << r.err);
      REQUIRE(r.exit_code == 0);
    };
    run("synth -o " + f.dump + " --n-tasks 3 --n-layers 5 --n-timesteps 2 --pairs 40 --dim 32 --groups 0,1 --seed 3");
    run("basis " + f.dump + " -k 4 -o " + f.basis);
    run("dynamics " + f.dump + " " + f.basis + " --tasks task_0 -o " + f.dynamics);
    return f;
  }();
  static const FolderRemover remover{made.dir};
  return made;
}

// A copy of `source` under `name` in the test folder.
std::string copy_of(const std::string& source, const std::string& name) {
  const std::string path = files().dir + "/" + name;
  fs::copy_file(source, path, fs::copy_options::overwrite_existing);
  return path;
}

struct OpenFile {
  explicit OpenFile(const std::string& path) : id(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) { REQUIRE(id >= 0); }
  ~OpenFile() { H5Fclose(id); }
  hid_t id;
};

std::vector<std::uint64_t> shape_of(hid_t dataset) {
  const hid_t space = H5Dget_space(dataset);
  std::vector<hsize_t> dims(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  H5Sclose(space);
  return {dims.begin(), dims.end()};
}

// Overwrites every value of a dataset (converted to its type by HDF5).
void overwrite(const std::string& path, const std::string& object, const std::vector<double>& values) {
  const OpenFile file(path);
  const hid_t dataset = H5Dopen2(file.id, object.c_str(), H5P_DEFAULT);
  REQUIRE(dataset >= 0);
  REQUIRE(H5Dwrite(dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0);
  H5Dclose(dataset);
}

std::size_t size_of(const std::string& path, const std::string& object) {
  const OpenFile file(path);
  const hid_t dataset = H5Dopen2(file.id, object.c_str(), H5P_DEFAULT);
  REQUIRE(dataset >= 0);
  std::size_t n = 1;
  for (auto d : shape_of(dataset)) n *= d;
  H5Dclose(dataset);
  return n;
}

// Replaces a dataset by a float64 one of the given shape and values.
void replace(const std::string& path, const std::string& object, const std::vector<hsize_t>& shape, const std::vector<double>& values) {
  const OpenFile file(path);
  if (H5Lexists(file.id, object.c_str(), H5P_DEFAULT) > 0) REQUIRE(H5Ldelete(file.id, object.c_str(), H5P_DEFAULT) >= 0);
  const hid_t space = shape.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(static_cast<int>(shape.size()), shape.data(), nullptr);
  const hid_t dataset = H5Dcreate2(file.id, object.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  REQUIRE(dataset >= 0);
  if (!values.empty()) REQUIRE(H5Dwrite(dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0);
  H5Dclose(dataset);
  H5Sclose(space);
}

void set_complete(const std::string& path, bool complete) {
  const OpenFile file(path);
  if (H5Aexists(file.id, "complete") > 0) REQUIRE(H5Adelete(file.id, "complete") >= 0);
  wam::io::write_boolean_attribute({file.id, path}, "complete", complete);
}

// Multiplies every pos and neg value of the dump's perturbation 'camera' by `factor` (in double,
// rounded to float32).
void scale_dump(const std::string& path, double factor) {
  const OpenFile file(path);
  for (const char* task : {"task_0", "task_1", "task_2"})
    for (const char* side : {"pos", "neg"}) {
      const std::string object = std::string("/perturbations/camera/") + task + "/" + side;
      const hid_t dataset = H5Dopen2(file.id, object.c_str(), H5P_DEFAULT);
      REQUIRE(dataset >= 0);
      std::size_t n = 1;
      for (auto d : shape_of(dataset)) n *= d;
      std::vector<float> values(n);
      REQUIRE(H5Dread(dataset, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0);
      for (float& v : values) v = static_cast<float>(static_cast<double>(v) * factor);
      REQUIRE(H5Dwrite(dataset, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0);
      H5Dclose(dataset);
    }
}

std::vector<double> numbers(const std::string& path, const std::string& object) {
  return wam::io::Hdf5Reader(path, "a test file").numbers(object).values;
}

bool all_finite(const std::vector<double>& values) {
  for (double v : values)
    if (!std::isfinite(v)) return false;
  return true;
}

// exit code `code`, one line on stderr holding each of `needles`, and no output file.
void expect_refused(const std::string& args, int code, const std::vector<std::string>& needles, const std::string& output = "") {
  if (!output.empty()) fs::remove(output);
  const CliResult r = run_cli(args + (output.empty() ? "" : " -o " + output));
  INFO("command: " << args << "\nstdout: " << r.out << "\nstderr: " << r.err);
  CHECK(r.exit_code == code);
  CHECK(count_lines(r.err) == 1);
  for (const auto& needle : needles) CHECK(r.err.find(needle) != std::string::npos);
  CHECK(r.out.find("nan") == std::string::npos);
  if (!output.empty()) CHECK_FALSE(fs::exists(output));
}

std::string gains_path() { return files().dir + "/gains.h5"; }

// The gains file of a successful run: every value finite.
void expect_finite_gains(const std::string& args) {
  fs::remove(gains_path());
  const CliResult r = run_cli(args + " -o " + gains_path());
  INFO("command: " << args << "\nstderr: " << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.find("nan") == std::string::npos);
  CHECK(r.out.find("inf") == std::string::npos);
  for (const char* object : {"/K", "/feature_cost", "/gain_norm", "/spectral_radius", "/beta_target", "/ez_norm", "/vz"})
    CHECK(all_finite(numbers(gains_path(), object)));
}

std::string lqr(const std::string& basis, const std::string& dynamics) { return "lqr " + basis + " " + dynamics; }

}  // namespace

TEST_CASE("lqr inputs: the generated files give finite gains", "[lqr_inputs]") {
  expect_finite_gains(lqr(files().basis, files().dynamics));
}

// value times the identity in each 4 x 4 block of /A.
std::string dynamics_with_A(const std::string& name, double value) {
  const std::string dynamics = copy_of(files().dynamics, name);
  std::vector<double> A(size_of(dynamics, "/A"), 0.0);
  for (std::size_t i = 0; i < A.size(); i += 5) A[i] = value;
  overwrite(dynamics, "/A", A);
  return dynamics;
}

TEST_CASE("lqr inputs: huge finite maps are refused naming /A and /B, never written as NaN gains", "[lqr_inputs]") {
  const std::string dynamics_1e160 = dynamics_with_A("dyn_A_1e160.h5", 1e160);
  expect_refused(lqr(files().basis, dynamics_1e160), 1, {dynamics_1e160 + ": /A: holds 1e+160; expected values of magnitude at most 1e+50"},
                 gains_path());
  // float32's largest value is inside the bound: the controlled recursion stays finite (P ~ r |A|^2 = 1e77).
  expect_finite_gains(lqr(files().basis, dynamics_with_A("dyn_A_maxfloat.h5", std::numeric_limits<float>::max())));
  const std::string dynamics = copy_of(files().dynamics, "dyn_B_huge.h5");
  replace(dynamics, "/B", {2, 4, 4, 4}, std::vector<double>(2 * 4 * 4 * 4, 1e200));
  expect_refused(lqr(files().basis, dynamics) + " --control dynamics", 1, {dynamics + ": /B: holds"}, gains_path());
}

TEST_CASE("lqr inputs: a Riccati recursion that overflows names the timestep, the chunk and the stage", "[lqr_inputs]") {
  // rho(A~) = 1e40 per stage with B~ = 0: P grows by 1e80 a stage and leaves double's range at stage 0.
  const std::string dynamics = dynamics_with_A("dyn_growing.h5", 1e40);
  replace(dynamics, "/B", {2, 4, 4, 4}, std::vector<double>(2 * 4 * 4 * 4, 0.0));
  expect_refused(lqr(files().basis, dynamics) + " --control dynamics", 1,
                 {dynamics + ": timestep 0, chunk 0 (r = 1), stage 0 (layer 0): the Riccati recursion's cost-to-go P_l is not finite"},
                 gains_path());
  // The same maps under subspace control (B~ = I): K cancels A~, P stays near r |A|^2 = 1e80: finite gains.
  expect_finite_gains(lqr(files().basis, dynamics));
}

TEST_CASE("lqr inputs: the weights, the penalties and lambda are bounded where the arithmetic is exact", "[lqr_inputs]") {
  const std::string base = lqr(files().basis, files().dynamics);
  for (const char* option : {"--q", "--q-feature", "--q-terminal"}) {
    expect_refused(base + " " + option + " 1e308", 2, {std::string(option) + ": 1e+308 is not a number in [0, 1e+12]"}, gains_path());
    expect_refused(base + " " + option + " -1", 2, {option}, gains_path());
  }
  expect_refused(base + " --lambda 1e308", 2, {"--lambda: 1e+308 is not a number in [-1e+12, 1e+12]"}, gains_path());
  expect_refused(base + " --r-init 1e-300", 2, {"--r-init"}, gains_path());
  expect_refused(base + " --r-final 1e300", 2, {"--r-final"}, gains_path());
  expect_refused(base + " --tau-r 1e300", 2, {"--tau-r"}, gains_path());
  // At the bounds the gains are finite.
  expect_finite_gains(base + " --q 1e12 --q-feature 1e12 --q-terminal 1e12 --lambda -1e12 --r-init 1e-12 --r-final 1e12 --tau-r 1e-12 "
                             "--chunks 3");
  expect_finite_gains(base + " --q 0 --q-feature 0 --q-terminal 0 --r-init 1e12 --r-final 1e12 --tau-r 1e12");
}

TEST_CASE("lqr inputs: non-finite, absurd or empty basis values are refused naming the object (exit 1, never 3)", "[lqr_inputs]") {
  const std::string object = "/bases/0000";
  struct Damage {
    const char* name;
    const char* dataset;
    std::vector<hsize_t> shape;
    std::vector<double> values;
    const char* expected;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const std::vector<Damage> damages = {
      {"vz_nan", "vz", {4}, {nan, 0, 0, 0}, "holds a value that is not finite"},
      {"vz_1e200", "vz", {4}, {1e200, 0, 0, 0}, "expected v^z = e^z / |e^z|, a unit vector"},
      {"eznorm_nan", "ez_norm", {}, {nan}, "expected |e^z|, a finite number"},
      {"eznorm_inf", "ez_norm", {}, {inf}, "expected |e^z|, a finite number"},
      {"eznorm_negative", "ez_norm", {}, {-1.0}, "expected |e^z|, a finite number"},
      {"eznorm_empty", "ez_norm", {0}, {}, "is 0; expected one number"},
      {"eznorm_vector", "ez_norm", {2}, {1.0, 2.0}, "is 2; expected one number"},
      {"layers_empty", "layers", {0}, {}, "expected one or more layer indices"},
  };
  for (const auto& damage : damages) {
    const std::string basis = copy_of(files().basis, std::string("basis_") + damage.name + ".h5");
    replace(basis, object + "/" + damage.dataset, damage.shape, damage.values);
    const std::string named = basis + ": " + object + "/" + damage.dataset + ": ";
    expect_refused(lqr(basis, files().dynamics), 1, {named, damage.expected}, gains_path());
    expect_refused("dynamics " + files().dump + " " + basis + " --tasks task_0", 1, {named, damage.expected}, files().dir + "/d.h5");
  }
  // V whose columns are not orthonormal, and V of more columns than rows (k > D), for dynamics, which reads V.
  const std::string skewed = copy_of(files().basis, "basis_V_skewed.h5");
  overwrite(skewed, object + "/V", std::vector<double>(32 * 4, 0.5));
  expect_refused("dynamics " + files().dump + " " + skewed + " --tasks task_0", 1,
                 {skewed + ": " + object + "/V: has columns that are not orthonormal"}, files().dir + "/d.h5");
  const std::string basis = copy_of(files().basis, "basis_V_wide.h5");
  replace(basis, object + "/V", {3, 4}, std::vector<double>(12, 0.5));
  expect_refused("dynamics " + files().dump + " " + basis + " --tasks task_0", 1, {basis + ": " + object + "/V: is 3 x 4"},
                 files().dir + "/d.h5");
}

TEST_CASE("lqr inputs: unfinished files, duplicated layers and timesteps are refused", "[lqr_inputs]") {
  const std::string basis = copy_of(files().basis, "basis_incomplete.h5");
  set_complete(basis, false);
  expect_refused(lqr(basis, files().dynamics), 1, {basis + ": /: attribute complete = FALSE"}, gains_path());
  expect_refused("dynamics " + files().dump + " " + basis + " --tasks task_0", 1, {basis + ": /: attribute complete = FALSE"},
                 files().dir + "/d.h5");
  const std::string unfinished = copy_of(files().dynamics, "dyn_incomplete.h5");
  set_complete(unfinished, false);
  expect_refused(lqr(files().basis, unfinished), 1, {unfinished + ": /: attribute complete = FALSE"}, gains_path());

  const std::string layers = copy_of(files().dynamics, "dyn_layers_dup.h5");
  overwrite(layers, "/layers", {0, 1, 1, 3, 4});
  expect_refused(lqr(files().basis, layers), 1, {layers + ": /layers: names layer 1 twice"}, gains_path());
  const std::string timesteps = copy_of(files().dynamics, "dyn_ts_dup.h5");
  overwrite(timesteps, "/timesteps", {0, 0});
  expect_refused(lqr(files().basis, timesteps), 1, {timesteps + ": /timesteps: holds timestep 0 twice"}, gains_path());
}

TEST_CASE("lqr inputs: dynamics --ridge is bounded and a fitted map is finite", "[lqr_inputs]") {
  const std::string base = "dynamics " + files().dump + " " + files().basis + " --tasks task_0";
  const std::string out = files().dir + "/d.h5";
  expect_refused(base + " --ridge 1e308", 2, {"--ridge: 1e+308 is not a number in [0, 1e+12]"}, out);
  expect_refused(base + " --ridge nan", 2, {"--ridge"}, out);
  fs::remove(out);
  const CliResult r = run_cli(base + " --ridge 1e12 -o " + out);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.find("nan") == std::string::npos);
  CHECK(all_finite(numbers(out, "/A")));
}

TEST_CASE("lqr inputs: a basis of huge or tiny finite activations is the scaled basis of the plain ones", "[lqr_inputs][basis]") {
  const auto basis_of = [](const std::string& dump, const std::string& out) {
    fs::remove(out);
    const CliResult r = run_cli("basis " + dump + " -k 4 --tasks task_0 --layers 0 -o " + out);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(r.out.find("nan") == std::string::npos);
  };
  const std::string plain = files().dir + "/b_plain.h5";
  basis_of(files().dump, plain);
  const auto sigma = numbers(plain, "/bases/0000/singular_values");
  const auto V = numbers(plain, "/bases/0000/V");
  REQUIRE(sigma.front() > 0);
  // 2^100 and 2^-100 scale the float32 values exactly; 1.5e38 / max puts the largest |value| at
  // 1.5e38, so that some pos - neg reach ~3e38 and the squares would overflow float32 by 1e38.
  float largest = 0;
  for (const char* side : {"pos", "neg"})
    for (double v : numbers(files().dump, std::string("/perturbations/camera/task_0/") + side))
      largest = std::max(largest, static_cast<float>(std::abs(v)));
  for (const double factor : {std::ldexp(1.0, 100), std::ldexp(1.0, -100), 1e30, 1.5e38 / largest}) {
    INFO("factor " << factor);
    const std::string dump = copy_of(files().dump, "scaled.h5"), out = files().dir + "/b_scaled.h5";
    scale_dump(dump, factor);
    basis_of(dump, out);
    const auto scaled_sigma = numbers(out, "/bases/0000/singular_values");
    const auto scaled_V = numbers(out, "/bases/0000/V");
    REQUIRE(scaled_sigma.size() == sigma.size());
    for (std::size_t i = 0; i < sigma.size(); ++i) CHECK(scaled_sigma[i] / factor == Approx(sigma[i]).epsilon(1e-5));
    REQUIRE(scaled_V.size() == V.size());
    double worst = 0;
    for (std::size_t i = 0; i < V.size(); ++i) worst = std::max(worst, std::abs(scaled_V[i] - V[i]));
    CHECK(worst < 1e-4);
    CHECK(numbers(out, "/bases/0000/rank") == numbers(plain, "/bases/0000/rank"));
    CHECK(numbers(out, "/bases/0000/ez_norm").front() / factor == Approx(numbers(plain, "/bases/0000/ez_norm").front()).epsilon(1e-5));
  }
}

TEST_CASE("lqr inputs: the randomized SVD of scaled rows is the scaled SVD, for any thread count", "[lqr_inputs][basis]") {
  // 2500 x 64 rows of decaying scales: one block of 2500 rows, which the scaled pass takes in chunks.
  wam::pca::RowMajorMatrixXf rows(2500, 64);
  wam::NormalSampler sampler(7);
  for (Eigen::Index i = 0; i < rows.rows(); ++i)
    for (Eigen::Index j = 0; j < rows.cols(); ++j) rows(i, j) = static_cast<float>(sampler.normal() / (1.0 + j));
  wam::pca::RandomizedSvdOptions options;
  options.k = 6;
  const wam::pca::MatrixRowBlockSource source(rows);
  const auto plain = wam::pca::randomized_svd(source, options);
  for (const double factor : {std::ldexp(1.0, 100), std::ldexp(1.0, -100), 1e-30, 1e25}) {
    INFO("factor " << factor);
    const wam::pca::RowMajorMatrixXf scaled_rows = (rows.cast<double>() * factor).cast<float>();
    const wam::pca::MatrixRowBlockSource scaled_source(scaled_rows);
    options.threads = 1;
    const auto one = wam::pca::randomized_svd(scaled_source, options);
    options.threads = 3;
    const auto three = wam::pca::randomized_svd(scaled_source, options);
    options.threads = 1;
    CHECK(one.V == three.V);
    CHECK(one.singular_values == three.singular_values);
    REQUIRE(one.V.allFinite());
    for (Eigen::Index i = 0; i < options.k; ++i) CHECK(one.singular_values[i] / factor == Approx(plain.singular_values[i]).epsilon(1e-5));
    CHECK(one.total_squared_norm / (factor * factor) == Approx(plain.total_squared_norm).epsilon(1e-6));
    CHECK((one.V - plain.V).cwiseAbs().maxCoeff() < 1e-4);
  }
}

TEST_CASE("lqr inputs: an empty selection is an error naming the option, not everything", "[lqr_inputs][selection]") {
  const std::string dump = files().dump;
  for (const std::string option : {"--tasks ''", "--tasks ,", "--layers ''", "--timesteps ''", "--perturbations ''", "--timestep-index ''"})
    expect_refused("separability " + dump + " --permutations 0 " + option, 2,
                   {option.substr(0, option.find(' ')) + ": the list selects nothing"});
  expect_refused("basis " + dump + " -k 2 --layer-groups ''", 2, {"--layer-groups"}, files().dir + "/b_empty.h5");
  expect_refused("dynamics " + dump + " " + files().basis + " --tasks ''", 2, {"--tasks: the list selects nothing"}, files().dir + "/d.h5");
}

TEST_CASE("lqr inputs: benjamini_hochberg refuses NaN and p outside [0, 1]", "[lqr_inputs][significance]") {
  using wam::analysis::benjamini_hochberg;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(benjamini_hochberg({0.1, nan}), std::invalid_argument);
  CHECK_THROWS_AS(benjamini_hochberg({0.1, 2.0}), std::invalid_argument);
  CHECK_THROWS_AS(benjamini_hochberg({-0.1}), std::invalid_argument);
  CHECK_THROWS_AS(wam::analysis::benjamini_hochberg_of_given({nan, 1.5}), std::invalid_argument);
  const auto q = benjamini_hochberg({0.01, 0.04, 0.03, 1.0, 0.0});
  const std::vector<double> want = {0.025, 0.05, 0.05, 1.0, 0.0};
  REQUIRE(q.size() == want.size());
  for (std::size_t i = 0; i < q.size(); ++i) CHECK(q[i] == Approx(want[i]).epsilon(1e-12));
  const auto given = wam::analysis::benjamini_hochberg_of_given({0.01, nan, 0.04});
  CHECK(given[0] == Approx(0.02).epsilon(1e-12));
  CHECK(std::isnan(given[1]));
  CHECK(given[2] == Approx(0.04).epsilon(1e-12));
}

TEST_CASE("lqr inputs: predict --cases refuses impossible values and duplicated columns, and reads a UTF-8 BOM", "[lqr_inputs][predict]") {
  const std::string header = "model,perturbation,source_task,target_task,hinge_loss,p_value,n_pairs\n";
  std::string rows;
  for (const char* a : {"a", "b"})
    for (const char* b : {"a", "b"}) rows += std::string("m,p,") + a + "," + b + ",0.1,0.01,40\n";
  const auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = files().dir + "/" + name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
  };
  const std::string good = write("cases.csv", header + rows);
  const CliResult plain = run_cli("predict --cases " + good);
  INFO(plain.err);
  REQUIRE(plain.exit_code == 0);
  const CliResult bom = run_cli("predict --cases " + write("cases_bom.csv", "\xEF\xBB\xBF" + header + rows));
  CHECK(bom.exit_code == 0);
  CHECK(bom.out == plain.out);
  const auto with = [&](const std::string& row) { return header + rows + row; };
  expect_refused("predict --cases " + write("cases_p2.csv", with("m,p,a,a,0.1,2,40\n")), 1, {"line 6: column 'p_value': '2' is not a p-value"});
  expect_refused("predict --cases " + write("cases_n.csv", with("m,p,a,a,0.1,0.5,-5\n")), 1, {"column 'n_pairs': '-5' is not a number of pairs"});
  expect_refused("predict --cases " + write("cases_n_frac.csv", with("m,p,a,a,0.1,0.5,2.5\n")), 1, {"column 'n_pairs': '2.5'"});
  expect_refused("predict --cases " + write("cases_h.csv", with("m,p,a,a,-0.1,0.5,40\n")), 1, {"column 'hinge_loss': '-0.1' is not a hinge loss"});
  expect_refused("predict --cases " + write("cases_dup.csv", "model,perturbation,source_task,target_task,hinge_loss,hinge_loss\n"
                                                             "m,p,a,a,0.1,0.2\n"),
                 1, {"line 1: the header names column 'hinge_loss' twice"});
}
