// The shipped data/example.h5 is exactly what its documented synth command makes.
#include <catch2/catch.hpp>
#include <filesystem>

#include "cli_runner.hpp"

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
  CHECK(shipped == made);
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
