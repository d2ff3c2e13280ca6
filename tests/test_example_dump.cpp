// The shipped data/example.h5 is what its documented synth command makes: byte for byte on a CPU with
// the same float arithmetic as the one that made it, up to float16 rounding of a few values elsewhere.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "cli_runner.hpp"

namespace {

// Same objects, attributes and non-float values; float values equal up to one float16 rounding of
// the generator's arithmetic (2^-9 relative, 2^-19 absolute near zero), in at most 0.1% of them.
constexpr const char* kCompareScript = R"(import sys, h5py, numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
names_a, names_b = [], []
a.visit(names_a.append); b.visit(names_b.append)
assert names_a == names_b, "objects differ"
bad, differing, total = [], 0, 0
for name in [""] + names_a:
    x, y = a[name] if name else a, b[name] if name else b
    if sorted(x.attrs) != sorted(y.attrs) or any(not np.array_equal(x.attrs[k], y.attrs[k]) for k in x.attrs):
        bad.append(name + ": attributes")
    if not isinstance(x, h5py.Dataset):
        continue
    u, v = x[()], y[()]
    if u.dtype != v.dtype or u.shape != v.shape:
        bad.append(name + ": type or shape"); continue
    if u.dtype.kind != "f":
        if not np.array_equal(u, v): bad.append(name + ": values")
        continue
    u, v = u.astype(np.float64), v.astype(np.float64)
    if not np.all(np.abs(u - v) <= 2.0**-9 * np.maximum(np.abs(u), np.abs(v)) + 2.0**-19):
        bad.append(name + ": a value beyond one float16 rounding")
    differing += int(np.count_nonzero(u != v)); total += u.size
if differing > total // 1000:
    bad.append(f"{differing} of {total} values differ")
print("\n".join(bad) if bad else f"example.h5: {differing} of {total} values one float16 rounding apart")
sys.exit(1 if bad else 0)
)";

}  // namespace

TEST_CASE("data/example.h5 matches the generator", "[example]") {
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "example_regenerated";
  std::filesystem::create_directories(dir / "data");
  // The command as written in data/FORMAT.md, run from a folder of its own so the stored
  // command line (and so every byte) is the same.
  const std::string command = "cd " + dir.string() + " && " + WAM_CLI +
                              " synth -o data/example.h5 --n-tasks 10 --n-layers 12 --n-timesteps 3 --pairs 16 --dim 128"
                              " --perturbations camera,gripper --dtype float16 --seed 7";
  REQUIRE(std::system(command.c_str()) == 0);
  const std::string shipped = read_whole_file(std::string(WAM_SOURCE_DIR) + "/data/example.h5");
  const std::string made = read_whole_file((dir / "data/example.h5").string());
  REQUIRE(!shipped.empty());
  CHECK(shipped.size() == made.size());
  if (shipped != made) {
    // The generator's float arithmetic (Eigen's SIMD width, FMA contraction) differs between CPUs, so
    // a few values can round to the neighbouring float16 elsewhere; everything else must be equal.
    const auto script = dir / "compare_example.py";
    std::ofstream(script) << kCompareScript;
    const std::string compare = std::string(WAM_PYTHON) + " " + script.string() + " " + WAM_SOURCE_DIR +
                                "/data/example.h5 " + (dir / "data/example.h5").string();
    CHECK(std::system(compare.c_str()) == 0);
  }
  const std::string format = read_whole_file(std::string(WAM_SOURCE_DIR) + "/data/FORMAT.md");
  CHECK(format.find("--n-tasks 10 --n-layers 12 --n-timesteps 3 --pairs 16 --dim 128 --perturbations camera,gripper --dtype float16 --seed 7") !=
        std::string::npos);
}

TEST_CASE("inspect prints the example's structure", "[example]") {
  const CliResult result = run_cli(std::string("inspect ") + WAM_SOURCE_DIR + "/data/example.h5");
  INFO(result.err);
  CHECK(result.exit_code == 0);
  CHECK(result.out.find("model          synthetic-wam") != std::string::npos);
  CHECK(result.out.find("layers         12: 0 1 2 3 4 5 6 7 8 9 10 11") != std::string::npos);
  CHECK(result.out.find("camera (10 tasks), gripper (10 tasks)") != std::string::npos);
  CHECK(result.out.find("valid: 1 file, 20 task entries, no problems found") != std::string::npos);
  const CliResult json = run_cli(std::string("inspect --json ") + WAM_SOURCE_DIR + "/data/example.h5");
  CHECK(json.exit_code == 0);
  CHECK(json.out.find("\"valid\": true") != std::string::npos);
  CHECK(json.out.find("\"dim\": 128") != std::string::npos);
}
