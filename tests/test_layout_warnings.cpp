// inspect's warnings on valid dumps in layouts data/FORMAT.md advises against (issue 13 item 6):
// one line each on stderr, counted in the report's last line, listed in --json, exit 0.
#include <catch2/catch.hpp>
#include <vector>

#include "cli_runner.hpp"
#include "wamsep/dump_reader.hpp"

namespace {

const std::string corpus = std::string(WAM_BINARY_DIR) + "/layout_dumps/";
const std::string warning_prefix = "wam-separability: warning: ";

// The one warning inspect gives on `path` (stderr), after checking the report and the JSON agree.
std::string only_warning(const std::string& path, const std::string& environment = "") {
  const CliResult result = run_cli("inspect " + path, environment);
  INFO(result.out << result.err);
  CHECK(result.exit_code == 0);
  CHECK(result.out.find("no problems found") == std::string::npos);
  CHECK(result.out.find("1 warning on stderr") != std::string::npos);
  CHECK(count_lines(result.err) == 1);
  CHECK(result.err.find(warning_prefix + path + ": ") == 0);
  const CliResult json = run_cli("inspect --json " + path, environment);
  CHECK(json.exit_code == 0);
  CHECK(json.out.find("\"valid\": true") != std::string::npos);
  const std::string line = result.err.substr(warning_prefix.size(), result.err.size() - warning_prefix.size() - 1);
  CHECK(json.out.find("\"warnings\": [") != std::string::npos);
  CHECK(json.out.find(line.substr(0, 60)) != std::string::npos);
  return line;
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The last word of each task row of inspect --digest: the values digests.
std::vector<std::string> task_digests(const std::string& out) {
  std::vector<std::string> digests;
  for (std::size_t start = 0, end; (end = out.find('\n', start)) != std::string::npos; start = end + 1) {
    const std::string line = out.substr(start, end - start);
    if (line.starts_with("  camera ")) digests.push_back(line.substr(line.rfind(' ') + 1));
  }
  return digests;
}

// Runs the h5repack command a warning gives, where h5repack is installed; false if it is not.
bool run_fix(const std::string& warning) {
  if (std::system("command -v h5repack > /dev/null 2>&1") != 0) return false;
  const auto fix = warning.find("fix");
  const std::string command = warning.substr(warning.find("h5repack", fix));
  REQUIRE(std::system((command + " > /dev/null").c_str()) == 0);
  return true;
}

}  // namespace

TEST_CASE("inspect layout warnings: none for the advised layout", "[inspect]") {
  const std::string path = corpus + "advised.h5";
  const CliResult result = run_cli("inspect " + path);
  INFO(result.err);
  CHECK(result.exit_code == 0);
  CHECK(result.err.empty());
  CHECK(has(result.out, "valid: 1 file, 2 task entries, no problems found"));
  CHECK(has(run_cli("inspect --json " + path).out, "\"warnings\": []"));
  const std::string synth = corpus + "synth.h5";
  REQUIRE(run_cli("synth -o " + synth + " --n-tasks 2 --groups 0,1 --n-layers 3 --n-timesteps 2 --pairs 8 --dim 64 --rows 4").exit_code == 0);
  CHECK(run_cli("inspect " + synth).err.empty());
}

TEST_CASE("inspect layout warnings: one chunk per sample", "[inspect]") {
  const std::string path = corpus + "per_sample.h5";
  const std::string warning = only_warning(path);
  CHECK(has(warning, ": /perturbations/camera/task_0/pos (and 3 more datasets): chunks [1,3,2,16] of [6,3,2,16]: "
                     "a (layer, timestep) slab read touches 6 chunks (one per sample) and each chunk holds 6 (layer, timestep) "
                     "slabs, which its filters (fletcher32) make every read decode whole; FORMAT.md advises one chunk per "
                     "read: chunks (6, 1, 1, 16); fix: h5repack --low=2 --high=2 -l /perturbations/camera/task_0/pos,"
                     "/perturbations/camera/task_0/neg,/perturbations/camera/task_1/pos,/perturbations/camera/task_1/neg"
                     ":CHUNK=6x1x1x16 " + path + " " + corpus + "per_sample_repacked.h5"));
  const auto dumps = wam::io::DumpSet::open({path});
  CHECK(dumps.layout_warnings().size() == 1);
  if (run_fix(warning)) {  // the command fixes it, and the values read the same
    const CliResult fixed = run_cli("inspect --digest " + corpus + "per_sample_repacked.h5");
    CHECK(fixed.err.empty());
    CHECK(has(fixed.out, "[6,1,1,16]"));
    CHECK(task_digests(fixed.out) == task_digests(run_cli("inspect --digest " + path).out));
  }
}

TEST_CASE("inspect layout warnings: rows chunked by sample over every (layer, timestep)", "[inspect]") {
  const std::string warning = only_warning(corpus + "rows_per_sample.h5");
  CHECK(has(warning, ": /perturbations/camera/task_0/pos_rows (and 3 more datasets): chunks [1,3,2,4,16] of [6,3,2,4,16]: "
                     "each chunk holds 6 (layer, timestep) slabs"));
  CHECK(has(warning, "chunks (1, 1, 1, 4, 16)"));
  CHECK(has(warning, ":CHUNK=1x1x1x4x16 "));
}

TEST_CASE("inspect layout warnings: variable-length string attributes", "[inspect]") {
  const std::string warning = only_warning(corpus + "vlen_strings.h5");
  CHECK(has(warning, "vlen_strings.h5: /: attributes 'model', 'module' are variable-length strings (and 2 more on 2 other "
                     "objects): they live in the global heap, outside every checksum"));
  CHECK(has(warning, "FORMAT.md advises fixed-length strings (numpy.bytes_ in h5py)"));
}

TEST_CASE("inspect layout warnings: gzip on a large dump, with the read time and the h5repack command", "[inspect]") {
  const std::string path = corpus + "gzip.h5";
  REQUIRE(run_cli("synth -o " + path + " --n-tasks 2 --groups 0,1 --n-layers 3 --n-timesteps 2 --pairs 8 --dim 64 --gzip").exit_code == 0);
  // 2 tasks x 2 sides x 8 x 3 x 2 x 64 float32 = 49152 bytes of values; "large" from WAM_GZIP_WARNING_BYTES.
  CHECK(run_cli("inspect " + path).err.empty());  // far below the default, 2e8 bytes
  CHECK(run_cli("inspect " + path, "WAM_GZIP_WARNING_BYTES=49153 ").err.empty());
  const std::string warning = only_warning(path, "WAM_GZIP_WARNING_BYTES=49152 ");
  CHECK(has(warning, "gzip.h5: /perturbations/camera/task_0/pos (and 3 more datasets): gzip (deflate) on 4.92e-05 GB of values ("));
  CHECK(has(warning, "takes ~0.000246 s decoding at ~0.2 GB/s (HDF5 deflate + shuffle on these machines, FORMAT.md) against "
                     "~4.92e-06 s uncompressed at ~10 GB/s"));
  CHECK(has(warning, "fix (no filter but the fletcher32 checksum): h5repack --low=2 --high=2 -f NONE -f FLET " + path + " " +
                         corpus + "gzip_repacked.h5"));
  if (run_fix(warning)) {
    const CliResult fixed = run_cli("inspect " + corpus + "gzip_repacked.h5", "WAM_GZIP_WARNING_BYTES=1 ");
    CHECK(fixed.err.empty());
    CHECK(has(fixed.out, " fletcher32\n"));  // gzip and shuffle gone, the checksum kept
  }
}

TEST_CASE("inspect layout warnings: none for a dump with problems (errors come first)", "[inspect]") {
  const std::string bad = corpus + "bad.h5";
  REQUIRE(std::system(("cp " + corpus + "per_sample.h5 " + bad + " && " + WAM_PYTHON +
                       " -c \"import h5py; h5py.File('" + bad + "', 'a').attrs['format_version'] = 7\"").c_str()) == 0);
  const CliResult result = run_cli("inspect " + bad);
  CHECK(result.exit_code == 1);
  CHECK(count_lines(result.err) == 1);
  CHECK(result.err.find("wam-separability: error: ") == 0);
}
