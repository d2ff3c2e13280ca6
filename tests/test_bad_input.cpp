// Every kind of bad input ends in a one-line error naming the file, the object and what was
// expected, exit code 1, and none of the HDF5 library's own error-stack output.
#include <catch2/catch.hpp>
#include <sys/stat.h>
#include <vector>

#include "cli_runner.hpp"

namespace {

const std::string corpus = std::string(WAM_BINARY_DIR) + "/bad_dumps/";

void expect_rejected(const std::string& args, const std::string& object, const std::string& expected) {
  const CliResult result = run_cli(args);
  INFO("command: " << args << "\nstderr: " << result.err);
  CHECK(result.exit_code == 1);
  CHECK(result.err.find("wam-separability: error: ") == 0);
  CHECK(result.err.find(object) != std::string::npos);
  CHECK(result.err.find(expected) != std::string::npos);
  CHECK(result.err.find("HDF5-DIAG") == std::string::npos);
  CHECK(result.err.find("#000") == std::string::npos);
}

void expect_file_rejected(const std::string& name, const std::string& object, const std::string& expected) {
  const std::string path = corpus + name + ".h5";
  expect_rejected("inspect " + path, path + ": " + object, expected);
  // No summary of a file that could not be read whole ("D 0", an empty perturbations line).
  const CliResult result = run_cli("inspect " + path);
  CHECK(result.out.find("  D  ") == std::string::npos);
  CHECK(result.out.find("invalid: not summarised") != std::string::npos);
}

}  // namespace

TEST_CASE("bad input: missing file", "[bad_input]") {
  expect_rejected("inspect " + corpus + "does_not_exist.h5", "does_not_exist.h5", "cannot open: no such file");
}
TEST_CASE("bad input: a directory", "[bad_input]") {
  expect_rejected("inspect " + corpus + "a_directory.h5", "a_directory.h5", "is a directory");
}
TEST_CASE("bad input: not an HDF5 file", "[bad_input]") {
  expect_rejected("inspect " + corpus + "not_hdf5.h5", "not_hdf5.h5", "not an HDF5 file");
}
TEST_CASE("bad input: truncated file", "[bad_input]") {
  expect_rejected("inspect " + corpus + "truncated.h5", "truncated.h5", "truncated or corrupt");
}
TEST_CASE("bad input: truncated inside the header", "[bad_input]") {
  expect_rejected("inspect " + corpus + "truncated_header.h5", "truncated_header.h5", "truncated or corrupt");
}
TEST_CASE("bad input: byte-flipped data caught by the checksum", "[bad_input]") {
  expect_file_rejected("byte_flipped", "/perturbations/camera/task_0/pos", "read failed");
}
TEST_CASE("bad input: missing format_version", "[bad_input]") {
  expect_file_rejected("missing_format_version", "/", "missing integer attribute 'format_version'");
}
TEST_CASE("bad input: unsupported format_version", "[bad_input]") {
  expect_file_rejected("wrong_version", "/", "format_version = 7 is not supported");
}
TEST_CASE("bad input: format_version stored as a string is named as such, not as missing", "[bad_input]") {
  expect_file_rejected("string_version", "/", "attribute 'format_version' is a string; expected the integer 1");
}
TEST_CASE("bad input: missing model attribute", "[bad_input]") {
  expect_file_rejected("missing_model", "/", "missing string attribute 'model'");
}
TEST_CASE("bad input: missing perturbations group", "[bad_input]") {
  expect_file_rejected("missing_perturbations", "/perturbations", "missing group");
}
TEST_CASE("bad input: missing layers dataset", "[bad_input]") {
  expect_file_rejected("missing_layers", "/layers", "missing dataset");
}
TEST_CASE("bad input: missing neg dataset", "[bad_input]") {
  expect_file_rejected("missing_neg", "/perturbations/camera/task_0/neg", "missing dataset");
}
TEST_CASE("bad input: misnamed pos dataset", "[bad_input]") {
  expect_file_rejected("misnamed_pos", "/perturbations/camera/task_0/pos", "missing dataset");
}
TEST_CASE("bad input: wrong rank", "[bad_input]") {
  expect_file_rejected("pos_rank3", "/perturbations/camera/task_0/pos", "expected rank 4 [N+, L, T, D], found rank 3");
}
TEST_CASE("bad input: D mismatch between pos and neg", "[bad_input]") {
  expect_file_rejected("neg_wrong_d", "/perturbations/camera/task_0/neg", "D = 17 differs from pos's D = 16");
}
TEST_CASE("bad input: layer axis does not match /layers", "[bad_input]") {
  expect_file_rejected("pos_wrong_layers", "/perturbations/camera/task_0/pos", "= [*, 3, 2, *], found [6, 4, 2, 16]");
}
TEST_CASE("bad input: N = 0", "[bad_input]") {
  expect_file_rejected("n_zero", "/perturbations/camera/task_0/pos", "no samples (N = 0)");
}
TEST_CASE("bad input: NaN value", "[bad_input]") {
  expect_file_rejected("nan_value", "/perturbations/camera/task_0/neg", "non-finite value (NaN) at sample 2, layer 1, timestep 0");
}
TEST_CASE("bad input: Inf value", "[bad_input]") {
  expect_file_rejected("inf_value", "/perturbations/camera/task_0/neg", "non-finite value (Inf) at sample 2, layer 1");
}
TEST_CASE("bad input: pairs out of range", "[bad_input]") {
  expect_file_rejected("pairs_out_of_range", "/perturbations/camera/task_0/pairs", "pair 1 = (1, 99) is out of range");
}
TEST_CASE("bad input: integer activations", "[bad_input]") {
  expect_file_rejected("integer_values", "/perturbations/camera/task_0/pos", "expected float16, float32 or float64 values, found int32");
}
TEST_CASE("bad input: string activations", "[bad_input]") {
  expect_file_rejected("string_values", "/perturbations/camera/task_0/pos", "found string");
}
TEST_CASE("bad input: soft link not followed", "[bad_input]") {
  expect_file_rejected("soft_link", "/perturbations/camera/task_0/neg", "soft or external link");
}
TEST_CASE("bad input: D mismatch between files", "[bad_input]") {
  expect_rejected("inspect " + corpus + "good.h5 " + corpus + "other_d.h5", "other_d.h5: /: D 32 differs from 16", "good.h5");
}
TEST_CASE("bad input: the same task in two files", "[bad_input]") {
  expect_rejected("inspect " + corpus + "good.h5 " + corpus + "good.h5", "task 'task_0' is also in", "good.h5");
}
TEST_CASE("bad input: every problem of a file is reported", "[bad_input]") {
  const CliResult result = run_cli("inspect " + corpus + "integer_values.h5");
  CHECK(result.exit_code == 1);
  CHECK(result.err.find("task_0/pos: expected float16") != std::string::npos);
  CHECK(result.err.find("task_0/neg: expected float16") != std::string::npos);
  CHECK(result.err.find("2 problems found") != std::string::npos);
}
TEST_CASE("bad input: two valid files of one model open together", "[bad_input]") {
  const CliResult result = run_cli("inspect " + corpus + "good.h5 " + corpus + "good_other_task.h5");
  INFO(result.err);
  CHECK(result.exit_code == 0);
  CHECK(result.out.find("valid: 2 files, 2 task entries") != std::string::npos);
}

// Structure checked before any value is read (issue #6).
TEST_CASE("bad input: shape bomb (declared size over the cap)", "[bad_input]") {
  expect_file_rejected("shape_bomb", "/perturbations/camera/task_0/pos", "more than the cap of 1099511627776 bytes");
}
TEST_CASE("bad input: declared but never written values", "[bad_input]") {
  expect_file_rejected("unwritten_values", "/perturbations/camera/task_0/pos", "declares 2304 bytes of values but stores 0 bytes");
}
TEST_CASE("bad input: chunked dataset with missing chunks", "[bad_input]") {
  expect_file_rejected("sparse_chunks", "/perturbations/camera/task_0/pos", "stores 1 of its 6 chunks");
}
TEST_CASE("bad input: chunk larger than the dataset", "[bad_input]") {
  expect_file_rejected("chunk_too_big", "/perturbations/camera/task_0/pos", "chunk dimension 0 = 200, expected 1 to 6");
}
TEST_CASE("bad input: chunk dimension zero", "[bad_input]") {
  const CliResult result = run_cli("inspect " + corpus + "chunk_zero.h5");
  INFO(result.err);
  CHECK(result.exit_code == 1);
  CHECK(result.err.find(corpus + "chunk_zero.h5: /perturbations/camera/task_0/pos: ") != std::string::npos);
  CHECK(result.err.find("HDF5-DIAG") == std::string::npos);
}
TEST_CASE("bad input: external raw storage refused", "[bad_input]") {
  expect_file_rejected("external_storage", "/perturbations/camera/task_0/pos", "external raw-data files");
}
TEST_CASE("bad input: virtual dataset refused", "[bad_input]") {
  expect_file_rejected("virtual_dataset", "/perturbations/camera/task_0/pos", "is a virtual dataset");
}
TEST_CASE("bad input: external link not followed", "[bad_input]") {
  expect_file_rejected("external_link", "/perturbations/camera/task_0/neg", "soft or external link");
}
TEST_CASE("bad input: filter plugin not loaded", "[bad_input]") {
  expect_file_rejected("plugin_filter", "/perturbations/camera/task_0/pos", "uses HDF5 filter 32001, which is not built in");
}
TEST_CASE("bad input: big-endian float32 is read and converted", "[bad_input]") {
  const CliResult big = run_cli("inspect " + corpus + "big_endian.h5");
  INFO(big.err);
  CHECK(big.exit_code == 0);
  const std::string out = std::string(WAM_BINARY_DIR) + "/bad_dumps_endian";
  const CliResult a = run_cli("separability " + corpus + "big_endian.h5 -o " + out + "_big");
  const CliResult b = run_cli("separability " + corpus + "little_endian_twin.h5 -o " + out + "_little");
  INFO(a.err << b.err);
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  // Every line without its last column, the run id (a digest of the options too: the file names differ).
  auto rows = [](const std::string& csv) {
    std::string kept;
    for (std::size_t at = 0, end; at < csv.size(); at = end + 1) {
      end = csv.find('\n', at);
      const std::string line = csv.substr(at, end - at);
      kept += line.substr(0, line.rfind(',')) + "\n";
    }
    return kept;
  };
  const std::string big_csv = read_whole_file(out + "_big.csv"), little_csv = read_whole_file(out + "_little.csv");
  REQUIRE(big_csv.rfind("model,", 0) == 0);
  REQUIRE(count_lines(big_csv) > 1);
  CHECK(rows(big_csv) == rows(little_csv));  // the same numbers, bit for bit
}
TEST_CASE("bad input: separability, pairwise and basis stop at a non-finite value with the reader's message", "[bad_input]") {
  // The sweeps detect non-finite input from the projections instead of scanning every value.
  const std::string out = std::string(WAM_BINARY_DIR) + "/bad_dumps/non_finite_out";
  for (const std::string command : {"separability", "pairwise", "analyze"}) {
    for (const auto& [name, expected] : {std::pair<std::string, std::string>{"nan_value", "non-finite value (NaN) at sample 2, layer 1, timestep 0"},
                                         {"inf_value", "non-finite value (Inf) at sample 2, layer 1"}}) {
      INFO(command << " " << name);
      expect_rejected(command + " " + corpus + name + ".h5 -o " + out, corpus + name + ".h5: /perturbations/camera/task_0/neg", expected);
    }
  }
  expect_rejected("basis " + corpus + "nan_value.h5 -k 2 -o " + out + ".h5", "nan_value.h5: /perturbations/camera/task_0/neg",
                  "non-finite value (NaN) at sample 2, layer 1, timestep 0");
  // Unpooled rows are read without a scan; the first pass's sum of the rows finds the NaN.
  for (const std::string memory : {"", " --memory 1K"})
    expect_rejected("basis " + corpus + "nan_in_rows.h5 -k 2 --layers 1 --timesteps 1" + memory + " -o " + out + ".h5",
                    "nan_in_rows.h5: /perturbations/camera/task_0/neg_rows", "non-finite value (NaN) at sample 4, layer 1, timestep 1");
}
TEST_CASE("bad input: with --drop-nonfinite, the samples holding NaN or Inf are left out, counted and recorded", "[bad_input]") {
  const std::string out = std::string(WAM_BINARY_DIR) + "/bad_dumps/dropped";
  const CliResult result = run_cli("separability " + corpus + "nan_value.h5 --drop-nonfinite -o " + out);
  INFO(result.err);
  REQUIRE(result.exit_code == 0);
  CHECK(result.err.find("--drop-nonfinite: dropped 1 sample holding non-finite values") != std::string::npos);
  const std::string csv = read_whole_file(out + ".csv");
  const std::string json = read_whole_file(out + ".json");
  CHECK(json.find("\"drop_nonfinite\": true,\n    \"dropped_samples\": 1,") != std::string::npos);
  CHECK(csv.find(",nan") == std::string::npos);
  // neg sample 2 is gone from every row, and so is the one pair that used it; pos 2 stays a point.
  CHECK(count_lines(csv) > 3);
  CHECK(csv.find(",6,5,5,by-index,") != std::string::npos);
  CHECK(csv.find(",6,6,6,") == std::string::npos);
  const CliResult pairwise = run_cli("pairwise " + corpus + "nan_value.h5 --drop-nonfinite -o " + out + "_pairwise");
  CHECK(pairwise.exit_code == 0);
  const CliResult clean = run_cli("separability " + corpus + "good.h5 --drop-nonfinite -o " + out + "_clean");
  CHECK(clean.exit_code == 0);
  CHECK(clean.err.find("dropped 0 samples") != std::string::npos);
}
TEST_CASE("bad input: non-finite values are counted per dataset", "[bad_input]") {
  expect_file_rejected("three_non_finite", "/perturbations/camera/task_0/neg",
                       "non-finite value (Inf) at sample 4, layer 0, timestep 0; expected finite activations (3 non-finite values in this dataset)");
}
TEST_CASE("bad input: inspect --deep reads in a child and reports a crash", "[bad_input]") {
  const CliResult clean = run_cli("inspect --deep " + corpus + "nan_value.h5");
  CHECK(clean.exit_code == 1);
  CHECK(clean.err.find("non-finite value (NaN) at sample 2, layer 1, timestep 0") != std::string::npos);
  const CliResult good = run_cli("inspect --deep " + corpus + "good.h5");
  CHECK(good.exit_code == 0);
  CHECK(good.err.find("error:") == std::string::npos);  // a warning only: h5py's variable-length strings
  const std::string env = "WAM_TEST_CRASH_IN_INSPECT_CHILD=1 ";
  const int status = std::system((env + WAM_CLI + " inspect --deep " + corpus + "good.h5 > /dev/null 2> " + corpus +
                                  "deep_crash.txt").c_str());
  const std::string err = read_whole_file(corpus + "deep_crash.txt");
  INFO(err);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 5);
  CHECK(err.find("wam-separability: error: crashed while reading " + corpus + "good.h5:/perturbations/camera/task_0") == 0);
}
TEST_CASE("bad input: inspect --deep contains a crash and a hang of HDF5 on a damaged global heap", "[bad_input]") {
  // Validation runs in a child too: HDF5 crashes (heap_crash) or loops (heap_hang) while reading the
  // root's 'model' attribute, before any check of ours can see the damaged bytes.
  const CliResult crash = run_cli("inspect --deep --json " + corpus + "heap_crash.h5");
  CHECK(crash.exit_code == 5);
  CHECK(crash.err == "wam-separability: error: crashed while reading " + corpus + "heap_crash.h5:/ (signal 11)\n");
  CHECK(crash.out.find("crashed while reading") != std::string::npos);  // in the JSON's problems too
  const CliResult hang = run_cli("inspect --deep --timeout 1 " + corpus + "heap_hang.h5");
  CHECK(hang.exit_code == 5);
  CHECK(hang.err.find("wam-separability: error: hung while reading " + corpus +
                      "heap_hang.h5:/ (no progress for 1 s; stopped; --timeout S waits longer)\n") == 0);
  // A child that stops making progress while reading values: that task only; the next goes on.
  const int status = std::system(("WAM_TEST_HANG_IN_INSPECT_CHILD=1 " + std::string(WAM_CLI) + " inspect --deep --timeout 1 " +
                                  corpus + "good_other_task.h5 " + corpus + "good.h5 > /dev/null 2> " + corpus + "deep_hang.txt").c_str());
  const std::string err = read_whole_file(corpus + "deep_hang.txt");
  INFO(err);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 5);
  CHECK(err.find("hung while reading " + corpus + "good_other_task.h5:/perturbations/camera/task_1") != std::string::npos);
  CHECK(count_lines(err) == 1);  // that line only: good.h5's task was read
  CHECK(run_cli("inspect --deep --timeout 0 " + corpus + "good.h5").exit_code == 2);
}

namespace {

const std::string faults = std::string(WAM_SOURCE_DIR) + "/tests/faults/";

// run_cli under a time limit: a command that blocks (on a FIFO) fails the test instead of hanging it.
CliResult run_cli_limited(const std::string& args, int seconds = 30) {
  return run_cli(args + " < /dev/null", "timeout -s KILL " + std::to_string(seconds) + " ");
}

}  // namespace

// Issue 12 item 5: opening a FIFO blocks until a writer comes; a non-regular file is refused
// before anything opens it, by every command that reads a dump or a CSV.
TEST_CASE("bad input: a FIFO, a device or a directory is refused before it is opened", "[bad_input]") {
  const std::string fifo = corpus + "a_fifo.h5", good = corpus + "good.h5", out = corpus + "fifo_out";
  std::remove(fifo.c_str());
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  const std::string refusal = fifo + ": cannot open: is a FIFO (named pipe), not a regular file; expected ";
  for (const std::string& args : std::vector<std::string>{"inspect F", "inspect --deep F", "inspect --structure-only F", "separability F",
                                 "pairwise F", "groups F", "predict F", "basis F -k 2 -o " + out + ".h5",
                                 "analyze F -o " + out + "_dir", "separability " + good + " F"}) {
    std::string command = args;
    command.replace(command.find(" F") + 1, 1, fifo);
    INFO(command);
    const CliResult result = run_cli_limited(command);
    INFO(result.err);
    CHECK(result.exit_code == 1);
    CHECK(result.err.find("wam-separability: error: " + refusal + "an HDF5 activation dump\n") == 0);
    CHECK(count_lines(result.err) == 1);  // one problem: no count line
  }
  for (const std::string option : {"--cases", "--outcomes"}) {
    const std::string command = "predict " + (option == "--outcomes" ? good + " " : std::string()) + option + " " + fifo;
    INFO(command);
    const CliResult result = run_cli_limited(command);
    CHECK(result.exit_code == 1);
    CHECK(result.err == "wam-separability: error: " + refusal + "a CSV file\n");
  }
  const CliResult device = run_cli_limited("inspect /dev/null");
  CHECK(device.exit_code == 1);
  CHECK(device.err.find("/dev/null: cannot open: is a character device, not a regular file") != std::string::npos);
  std::remove(fifo.c_str());
}

// Issue 12 item 8: in an old-format dump (v1 B-tree chunk index) a damaged key can hide a chunk
// from the lookup a read makes, while the chunk count still matches: the slab would read as zeros.
TEST_CASE("bad input: a chunk the chunk index does not resolve is refused, naming the slab", "[bad_input]") {
  struct Damaged { const char* file; const char* dataset; const char* chunk; const char* slab; };
  for (const Damaged& d : {Damaged{"lf028", "task_2/pos", "[0, 0, 0, 0]", "layer 0, timestep 0"},
                           Damaged{"legacy_flip_meta_032", "task_2/pos", "[0, 0, 1, 0]", "layer 0, timestep 1"},
                           Damaged{"legacy_flip_meta_051", "task_0/neg", "[0, 1, 1, 0]", "layer 1, timestep 1"},
                           Damaged{"legacy_flip_uniform_012", "task_0/neg", "[0, 2, 1, 0]", "layer 2, timestep 1"},
                           Damaged{"legacy_run_meta_104", "task_1/neg", "[0, 0, 1, 0]", "layer 0, timestep 1"}}) {
    const std::string path = faults + d.file + ".h5";
    const std::string line = "wam-separability: error: " + path + ": /perturbations/camera/" + d.dataset +
                             ": the chunk at " + d.chunk + " (the slab of " + d.slab +
                             ") is missing from the chunk index (damaged chunk B-tree?); its values would read as zeros";
    for (const std::string command : {"inspect", "separability"}) {
      const CliResult result = run_cli(command + " " + path);
      INFO(command << " " << d.file << "\n" << result.err);
      CHECK(result.exit_code == 1);
      CHECK(result.err.find(line + "\n") == 0);
      CHECK(count_lines(result.err) == 1);
    }
  }
  // The undamaged original reads as before the check: the same values digest per task.
  const CliResult legacy = run_cli("inspect --digest " + faults + "legacy.h5");
  INFO(legacy.err);
  CHECK(legacy.exit_code == 0);
  for (const std::string digest : {"b3f3969c396af43a", "25da95ff62db7bd3", "3902d354a3acd30c"})
    CHECK(legacy.out.find(digest) != std::string::npos);
}

TEST_CASE("bad input: D = 0 is an invalid dump in every command, and inspect says so", "[bad_input]") {
  const std::string dump = std::string(WAM_SOURCE_DIR) + "/tests/faults/d0.h5";  // was exit 3, inspect: valid
  const std::string object = dump + ": /perturbations/camera/task_0/pos";
  for (const std::string command : {"inspect", "inspect --json", "separability", "pairwise", "groups", "basis"})
    expect_rejected(command + " " + dump, object, "has D = 0 features, shape [6, 3, 2, 0]; expected D >= 1");
  const CliResult json = run_cli("inspect --json " + dump);
  CHECK(json.out.find("\"valid\": false") != std::string::npos);
}
