// The files the tool writes and the result files it reads: every HDF5 file a command writes is in
// HDF5 1.10's checksummed format with fixed-length strings, its values where a checksum covers
// them, and a run_id; the result files lqr, overlap and dynamics read (bases, dynamics) are read
// whole in a child first, so a damaged one is exit 5 or 1, never a signal or a hang; runs writing
// to one -o at once take turns (0 mixed sets); synth checks --dim against the groups given.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fmt/format.h>
#include <hdf5.h>
#include <set>
#include <thread>

#include "cli_runner.hpp"

namespace fs = std::filesystem;

namespace {

const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";
const std::string r2 = std::string(WAM_SOURCE_DIR) + "/tests/faults/r2/";

CliResult run_bounded(const std::string& args, const std::string& environment = "") {
  return run_cli(args, environment + "timeout -s KILL 60 ");
}

// A basis and a dynamics file made from the example dump, and a gains file from both.
struct ResultFiles {
  std::string dir, basis, dynamics, gains;
};

// In a folder of each test case's own: CTest runs them side by side.
ResultFiles result_files(const std::string& name) {
  ResultFiles f;
  f.dir = fresh_test_dir("writer_files_inputs_" + name);
  f.basis = f.dir + "/basis.h5", f.dynamics = f.dir + "/dynamics.h5", f.gains = f.dir + "/gains.h5";
  const CliResult basis = run_cli("basis " + example + " -k 2 --perturbations camera --tasks task_0 -o " + f.basis);
  INFO(basis.err);
  REQUIRE(basis.exit_code == 0);
  const CliResult dynamics = run_cli("dynamics " + example + " " + f.basis + " --perturbations camera --tasks task_0 -o " + f.dynamics);
  INFO(dynamics.err);
  REQUIRE(dynamics.exit_code == 0);
  const CliResult gains = run_cli("lqr " + f.basis + " " + f.dynamics + " -o " + f.gains);
  INFO(gains.err);
  REQUIRE(gains.exit_code == 0);
  return f;
}

// What the format check finds in one file (empty: nothing wrong).
struct FormatWalk {
  std::string file;
  std::vector<std::string> problems;
  int objects = 0, attributes = 0;
};

void check_type(FormatWalk& walk, hid_t type, const std::string& where) {
  if (H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) > 0) walk.problems.push_back(where + ": a variable-length string");
  if (H5Tdetect_class(type, H5T_VLEN) > 0) walk.problems.push_back(where + ": a variable-length type");
}

herr_t check_attribute(hid_t object, const char* name, const H5A_info_t*, void* context) {
  auto& walk = *static_cast<FormatWalk*>(context);
  ++walk.attributes;
  const hid_t attribute = H5Aopen(object, name, H5P_DEFAULT);
  const hid_t type = H5Aget_type(attribute);
  check_type(walk, type, std::string("attribute ") + name);
  H5Tclose(type);
  H5Aclose(attribute);
  return 0;
}

herr_t check_object(hid_t root, const char* name, const H5O_info_t* info, void* context) {
  auto& walk = *static_cast<FormatWalk*>(context);
  ++walk.objects;
  const hid_t object = H5Oopen(root, name, H5P_DEFAULT);
  H5Aiterate2(object, H5_INDEX_NAME, H5_ITER_NATIVE, nullptr, check_attribute, context);
  if (info->type == H5O_TYPE_DATASET) {
    const hid_t type = H5Dget_type(object), plist = H5Dget_create_plist(object);
    check_type(walk, type, name);
    const H5D_layout_t layout = H5Pget_layout(plist);
    bool fletcher32 = false;
    for (int i = 0; i < H5Pget_nfilters(plist); ++i) {
      unsigned flags = 0;
      std::size_t count = 0;
      fletcher32 = fletcher32 || H5Pget_filter2(plist, static_cast<unsigned>(i), &flags, &count, nullptr, 0, nullptr, nullptr) ==
                                     H5Z_FILTER_FLETCHER32;
    }
    if (!(layout == H5D_COMPACT || (layout == H5D_CHUNKED && fletcher32)))
      walk.problems.push_back(std::string(name) + ": values outside any checksum (neither compact nor fletcher32 chunks)");
    H5Pclose(plist);
    H5Tclose(type);
  }
  H5Oclose(object);
  return 0;
}

FormatWalk check_format(const std::string& path) {
  FormatWalk walk{path, {}, 0, 0};
  const std::string bytes = read_whole_file(path);
  // The superblock of a file written from memory is at offset 0: the signature, then its version.
  if (bytes.size() < 9 || bytes.compare(0, 8, "\x89HDF\r\n\x1a\n") != 0) {
    walk.problems.push_back("no HDF5 signature at offset 0");
    return walk;
  }
  if (static_cast<unsigned char>(bytes[8]) < 2)
    walk.problems.push_back(fmt::format("superblock version {} (no checksums; 1.10's is 3)", static_cast<int>(bytes[8])));
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) {
    walk.problems.push_back("HDF5 cannot open it");
    return walk;
  }
  H5Ovisit2(file, H5_INDEX_NAME, H5_ITER_NATIVE, check_object, &walk, H5O_INFO_BASIC);
  H5Fclose(file);
  return walk;
}

// A fixed-length string attribute of the root, less its NUL padding ("" when absent).
std::string root_string(const std::string& path, const char* name) {
  std::string value;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file >= 0 && H5Aexists(file, name) > 0) {
    const hid_t attribute = H5Aopen(file, name, H5P_DEFAULT);
    const hid_t type = H5Aget_type(attribute);
    if (H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) == 0) {
      value.assign(H5Tget_size(type), '\0');
      H5Aread(attribute, type, value.data());
      value.erase(value.find_last_not_of('\0') + 1);
    }
    H5Tclose(type), H5Aclose(attribute);
  }
  if (file >= 0) H5Fclose(file);
  return value;
}

std::vector<std::string> hdf5_files_under(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    if (entry.path().extension() == ".h5") files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

TEST_CASE("writer files: every HDF5 file a command writes is checksummed 1.10 with fixed-length strings", "[writer_files]") {
  const auto inputs = result_files("format");
  const std::string dir = fresh_test_dir("writer_files_format");
  const std::string small = example + " --permutations 2 --tasks task_0,task_1 --layers 0-1";
  for (const std::string args : {"synth --n-tasks 2 --n-layers 2 --n-timesteps 2 --pairs 8 --dim 32 --rows 2 --groups '0;1' -o " + dir + "/synth.h5",
                                 "separability " + small + " -o " + dir + "/sep", "pairwise " + small + " -o " + dir + "/pair",
                                 "analyze " + small + " -o " + dir + "/report", "overlap " + inputs.dynamics + " " + inputs.dynamics +
                                 " --top 1 -o " + dir + "/overlap"}) {
    const CliResult result = run_cli(args);
    INFO(args << ": " << result.err);
    REQUIRE(result.exit_code == 0);
  }
  std::vector<std::string> files = hdf5_files_under(dir);
  for (const auto& file : {inputs.basis, inputs.dynamics, inputs.gains}) files.push_back(file);
  CHECK(files.size() == 9);  // synth, sep, pair, report/{separability, pairwise}, overlap; basis, dynamics, gains
  for (const auto& file : files) {
    const FormatWalk walk = check_format(file);
    INFO(file << ": " << walk.objects << " objects, " << walk.attributes << " attributes");
    for (const auto& problem : walk.problems) INFO(problem);
    CHECK(walk.problems.empty());
    CHECK(walk.objects > 1);
    CHECK(walk.attributes > 3);
    if (file.find("synth.h5") == std::string::npos) CHECK(root_string(file, "run_id").size() == 16);  // a dump has none
  }
}

TEST_CASE("writer files: basis, dynamics and gains files carry a run_id: the same contents, the same id and bytes", "[writer_files]") {
  const auto inputs = result_files("run_id");
  for (const auto& file : {inputs.basis, inputs.dynamics, inputs.gains}) CHECK(root_string(file, "run_id").size() == 16);
  const std::string dir = fresh_test_dir("writer_files_again");
  const std::string basis = " " + example + " --perturbations camera --tasks task_0 -o " + dir + "/basis.h5";
  REQUIRE(run_cli("basis -k 2" + basis).exit_code == 0);
  const std::string first = read_whole_file(dir + "/basis.h5");
  REQUIRE(run_cli("basis -k 2" + basis).exit_code == 0);
  CHECK(read_whole_file(dir + "/basis.h5") == first);
  const std::string id = root_string(dir + "/basis.h5", "run_id");
  REQUIRE(run_cli("basis -k 3" + basis).exit_code == 0);
  CHECK(root_string(dir + "/basis.h5", "run_id") != id);
}

TEST_CASE("writer files: a bit flipped in a result file's values is an error, not a changed number", "[writer_files]") {
  const auto inputs = result_files("flip");
  const std::string dir = fresh_test_dir("writer_files_flip");
  const std::string bytes = read_whole_file(inputs.dynamics);
  // One bit in every 541st byte: the reader (lqr) must never succeed with other numbers than the
  // intact file gives.
  const CliResult intact = run_cli("lqr " + inputs.basis + " " + inputs.dynamics);
  REQUIRE(intact.exit_code == 0);
  int flips = 0, refused = 0;
  for (std::size_t at = 3; at < bytes.size(); at += 541, ++flips) {
    std::string damaged = bytes;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x10);
    const std::string path = dir + "/flip.h5";
    { std::ofstream(path, std::ios::binary) << damaged; }
    const CliResult result = run_bounded("lqr --timeout 2 " + inputs.basis + " " + path);
    INFO("bit 4 of byte " << at << ": exit " << result.exit_code << ": " << result.err);
    CHECK((result.exit_code == 0 || result.exit_code == 1 || result.exit_code == 5));
    if (result.exit_code == 0) CHECK(result.out == intact.out);  // a flip in free space or padding only
    refused += result.exit_code != 0;
  }
  CHECK(flips > 10);
  CHECK(refused > flips / 4);  // a flip in an object lqr does not read (/fit, free space) changes nothing it prints
}

TEST_CASE("writer files: lqr, overlap and dynamics contain HDF5's crashes and hangs on damaged result files", "[writer_files][containment]") {
  const auto inputs = result_files("contained");
  const std::string crash = r2 + "gheap_lqr_rc-11_0.h5", hang = r2 + "hang_lqr_overlap_wdyn.h5";
  struct Case {
    std::string args, file;
  };
  const std::vector<Case> cases = {
      {"lqr " + inputs.basis + " " + crash, crash},
      {"overlap " + crash + " --top 2", crash},
      {"overlap " + inputs.dynamics + " " + crash + " --top 1", crash},
      {"overlap " + inputs.dynamics + " " + inputs.dynamics + " --top 1 --bases " + crash, crash},
      {"dynamics " + example + " " + crash + " --perturbations camera --tasks task_0", crash},  // a damaged basis file
      {"lqr --timeout 1 " + inputs.basis + " " + hang, hang},
      {"overlap --timeout 1 " + hang + " --top 2", hang},
      {"lqr --timeout 1 " + inputs.basis + " " + r2 + "gheap_lqr_rc124_2.h5", r2 + "gheap_lqr_rc124_2.h5"},
      {"lqr --timeout 1 " + inputs.basis + " " + r2 + "gheap_lqr_rc124_6.h5", r2 + "gheap_lqr_rc124_6.h5"},
  };
  for (const auto& c : cases) {
    const CliResult result = run_bounded(c.args);
    INFO(c.args << "\nexit " << result.exit_code << ", stderr: " << result.err);
    CHECK((result.exit_code == 5 || result.exit_code == 1));
    CHECK(count_lines(result.err) == 1);
    CHECK(result.err.find("wam-separability: error: ") == 0);
    CHECK(result.err.find(c.file) != std::string::npos);
    if (result.exit_code == 5)
      CHECK((result.err.find(": error: crashed while reading " + c.file + ":/") != std::string::npos ||
             result.err.find(": error: hung while reading " + c.file + ":/") != std::string::npos));
  }
  // The r2 reproductions themselves: the crash and the hang are contained (exit 5), not met in-process.
  CHECK(run_bounded("lqr " + inputs.basis + " " + crash).exit_code == 5);
  CHECK(run_bounded("lqr --timeout 1 " + inputs.basis + " " + hang).exit_code == 5);
}

TEST_CASE("writer files: --trusted reads basis and dynamics files in-process, without the child", "[writer_files][containment]") {
  const auto inputs = result_files("trusted");
  const std::string crash_child = "WAM_TEST_CRASH_IN_VALIDATION_CHILD=1 ";
  for (const auto& [args, first] : std::vector<std::pair<std::string, std::string>>{
           {"lqr " + inputs.basis + " " + inputs.dynamics, inputs.dynamics},
           {"overlap " + inputs.dynamics + " " + inputs.dynamics + " --top 1", inputs.dynamics},
           {"dynamics " + example + " " + inputs.basis + " --perturbations camera --tasks task_0 --trusted", inputs.basis}}) {
    // dynamics' dumps are validated in children too: --trusted there covers both, so the crash
    // hook is tested on its basis file through lqr and overlap, and dynamics must pass trusted.
    if (args.starts_with("dynamics")) {
      const CliResult trusted = run_bounded(args, crash_child);
      INFO(args << ": " << trusted.err);
      CHECK(trusted.exit_code == 0);
      continue;
    }
    const CliResult contained = run_bounded(args, crash_child);
    INFO(args << ": " << contained.err);
    CHECK(contained.exit_code == 5);
    CHECK(contained.err == "wam-separability: error: crashed while reading " + first + ":/ (signal 11)\n");
    const CliResult trusted = run_bounded(args + " --trusted", crash_child);
    INFO(trusted.err);
    CHECK(trusted.exit_code == 0);
  }
}

TEST_CASE("writer files: three runs writing to one -o at once leave one run's set, whole (30 rounds)", "[writer_files][output_set]") {
  const std::string dir = fresh_test_dir("writer_files_concurrent");
  const std::string dump = dir + "/tiny.h5";
  REQUIRE(run_cli("synth --n-tasks 1 --n-layers 1 --n-timesteps 1 --pairs 16 --dim 24 --groups none -o " + dump).exit_code == 0);
  int mixed = 0;
  for (int round = 0; round < 30; ++round) {
    std::vector<std::thread> runs;
    std::vector<int> codes(3, -1);
    for (int s = 0; s < 3; ++s)
      runs.emplace_back([&, s] {
        // WAM_TEST_WRITE_DELAY_MS widens the write phase, where the sets would interleave.
        const std::string command = fmt::format("WAM_TEST_WRITE_DELAY_MS={} {} separability {} --threads 1 --permutations 2 --seed {} "
                                                "-o {}/run > /dev/null 2>&1",
                                                (round + s) % 3, WAM_CLI, dump, s + 1, dir);
        const int status = std::system(command.c_str());
        codes[static_cast<std::size_t>(s)] = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      });
    for (auto& run : runs) run.join();
    for (int code : codes) CHECK(code == 0);
    std::set<std::string> ids;
    for (const char* name : {"run.csv", "run_summary.csv"}) {
      const std::string text = read_whole_file(dir + "/" + name);
      const auto row_end = text.find('\n', text.find('\n') + 1);
      REQUIRE(row_end != std::string::npos);
      ids.insert(text.substr(row_end - 16, 16));
    }
    const std::string json = read_whole_file(dir + "/run.json");
    const auto at = json.find("\"run_id\": \"");
    REQUIRE(at != std::string::npos);
    ids.insert(json.substr(at + 11, 16));
    ids.insert(root_string(dir + "/run.h5", "run_id"));
    INFO("round " << round);
    CHECK(ids.size() == 1);
    mixed += ids.size() != 1;
  }
  CHECK(mixed == 0);
  for (const auto& entry : fs::directory_iterator(dir)) {
    INFO(entry.path());
    CHECK(entry.path().filename().string().find(".tmp-") == std::string::npos);
    CHECK(entry.path().filename() != ".wam-separability.lock");  // removed by its last holder
  }
}

TEST_CASE("writer files: synth checks --dim against the groups given (--groups none needs no room for groups)", "[writer_files]") {
  // The generator's own floor is 16 latent directions + 2, plus one per group and perturbation; the
  // default groups (two) were counted before --groups none replaced them.
  const std::string dir = fresh_test_dir("writer_files_synth");
  const CliResult none = run_cli("synth -o " + dir + "/s.h5 --groups none --dim 18 --n-tasks 2");
  INFO(none.err);
  CHECK(none.exit_code == 0);
  const CliResult narrow = run_cli("synth -o " + dir + "/n.h5 --groups none --dim 8 --n-tasks 2");
  CHECK(narrow.exit_code == 2);
  CHECK(narrow.err == "wam-separability: error: --dim: expected at least 18 for 0 groups\n");
  const CliResult planted = run_cli("synth -o " + dir + "/t.h5 --groups '0;1' --dim 19 --n-tasks 2");
  INFO(planted.err);
  CHECK(planted.exit_code == 2);
  CHECK(planted.err.find("--dim: expected at least 20 for 2 groups") != std::string::npos);
  CHECK_FALSE(fs::exists(dir + "/t.h5"));
  const CliResult tasks = run_cli("synth -o " + dir + "/u.h5 --groups 0,5 --n-tasks 0");  // --n-tasks before --groups
  CHECK(tasks.exit_code == 2);
  CHECK(tasks.err.find("--n-tasks") != std::string::npos);
}
