// Round trips through the dump writer and reader: every dtype, compression, rows, pairs, success
// flags, and a file written by h5py the way FORMAT.md tells researchers to.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "wamsep/dump_reader.hpp"
#include "io/dump_writer.hpp"
#include "wamsep/error.hpp"

using namespace wam;

namespace {

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "test_dump_reader";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// Writes `name` with h5py: the script body gets the output path as sys.argv[1]. Returns the path.
std::string write_with_h5py(const std::string& name, const std::string& script_body) {
  const std::string path = temp_path(name), script = temp_path(name + ".py");
  std::ofstream(script) << "import h5py, numpy as np, sys\n" << script_body;
  REQUIRE(std::system((std::string(WAM_PYTHON) + " " + script + " " + path).c_str()) == 0);
  return path;
}

float value_at(int side, int n, int l, int t, int d) { return 0.25f * side + 0.5f * n - 0.125f * l + t + 0.0625f * d; }

std::string write_small_dump(const std::string& name, const io::DumpWriterOptions& options, int rows) {
  const std::string path = temp_path(name);
  io::DumpWriter writer(path, "tiny", "action", {3, 7}, {0.5, 1.5, 2.5}, options);
  writer.add_task("noise", "task_1", 4, 3, 8, rows);
  for (int side = 0; side < 2; ++side) {
    const int n = side == 0 ? 4 : 3;
    for (int l = 0; l < 2; ++l)
      for (int t = 0; t < 3; ++t) {
        std::vector<float> slab;
        for (int s = 0; s < n; ++s)
          for (int d = 0; d < 8; ++d) slab.push_back(value_at(side, s, l, t, d));
        writer.write_pooled("noise", "task_1", side == 0 ? io::Side::pos : io::Side::neg, l, t, slab.data());
        for (int s = 0; s < n && rows > 0; ++s) {
          std::vector<float> block;
          for (int r = 0; r < rows; ++r)
            for (int d = 0; d < 8; ++d) block.push_back(value_at(side, s, l, t, d) + r);
          writer.write_rows("noise", "task_1", side == 0 ? io::Side::pos : io::Side::neg, s, l, t, block.data());
        }
      }
  }
  writer.write_pairs("noise", "task_1", {{0, 0}, {3, 2}});
  writer.write_success("noise", "task_1", io::Side::pos, {1, 1, 0, 1});
  writer.commit();
  return path;
}

}  // namespace

TEST_CASE("dump round trip in float16, float32 and float64, plain and gzip", "[dump_reader]") {
  for (const std::string dtype : {"float16", "float32", "float64"})
    for (bool gzip : {false, true}) {
      INFO(dtype << (gzip ? " gzip" : ""));
      const auto path = write_small_dump("round_" + dtype + (gzip ? "_gz" : "") + ".h5", {dtype, gzip, true}, 2);
      const auto dumps = io::DumpSet::open({path});
      REQUIRE(dumps.entries().size() == 1);
      const auto& entry = dumps.entries()[0];
      CHECK(entry.model == "tiny");
      CHECK(entry.perturbation == "noise");
      CHECK(entry.task == "task_1");
      CHECK(entry.n_pos == 4);
      CHECK(entry.n_neg == 3);
      CHECK(entry.dim == 8);
      CHECK(entry.rows_per_sample == 2);
      CHECK(entry.pos.dtype == dtype);
      CHECK(entry.pairs == std::vector<std::pair<std::int64_t, std::int64_t>>{{0, 0}, {3, 2}});
      CHECK(entry.pos_success == std::vector<std::uint8_t>{1, 1, 0, 1});
      CHECK(dumps.files()[0].layers == std::vector<int>{3, 7});
      CHECK(dumps.files()[0].timesteps == std::vector<double>{0.5, 1.5, 2.5});
      std::vector<float> slab(4 * 8), rows(3 * 2 * 8);
      dumps.read_pooled(0, io::Side::neg, 1, 2, slab.data());
      for (int s = 0; s < 3; ++s)
        for (int d = 0; d < 8; ++d) CHECK(slab[s * 8 + d] == value_at(1, s, 1, 2, d));  // exact in binary16
      dumps.read_rows(0, io::Side::pos, 1, 3, 0, 1, rows.data());
      for (int s = 0; s < 3; ++s)
        for (int r = 0; r < 2; ++r)
          for (int d = 0; d < 8; ++d) CHECK(rows[(s * 2 + r) * 8 + d] == value_at(0, s + 1, 0, 1, d) + r);
      CHECK(dumps.scan_values(0).empty());
    }
}

TEST_CASE("a dataset that is one chunk larger than HDF5's chunk cache is stored", "[dump_reader]") {
  // One layer, one timestep: the pooled sets are single chunks of 600 x 512 floats (1.2 MB).
  const std::string path = temp_path("single_big_chunk.h5");
  io::DumpWriter writer(path, "tiny", "action", {0}, {0.0}, {"float32", false, false});
  writer.add_task("camera", "task_0", 600, 600, 512, 0);
  std::vector<float> slab(600 * 512);
  for (std::size_t i = 0; i < slab.size(); ++i) slab[i] = 1.0f + static_cast<float>(i % 97);
  writer.write_pooled("camera", "task_0", io::Side::pos, 0, 0, slab.data());
  writer.write_pooled("camera", "task_0", io::Side::neg, 0, 0, slab.data());
  writer.commit();
  const auto dumps = io::DumpSet::open({path});
  std::vector<float> back(slab.size());
  dumps.read_pooled(0, io::Side::pos, 0, 0, back.data());
  CHECK(back == slab);
}

TEST_CASE("the writer leaves no file behind unless committed", "[dump_reader]") {
  const std::string path = temp_path("uncommitted.h5");
  std::filesystem::remove(path);
  {
    io::DumpWriter writer(path, "tiny", "action", {0}, {0}, {});
    writer.add_task("p", "t", 1, 1, 4, 0);
  }
  CHECK_FALSE(std::filesystem::exists(path));
  for (const auto& item : std::filesystem::directory_iterator(std::filesystem::path(path).parent_path()))
    CHECK(item.path().filename().string().find("uncommitted.h5.tmp") == std::string::npos);
}

TEST_CASE("a dump written by h5py from FORMAT.md's example reads", "[dump_reader]") {
  const std::string path = write_with_h5py(
      "from_h5py.h5",
      "L, T, D = 4, 2, 16\n"
      "rng = np.random.default_rng(0)\n"
      "with h5py.File(sys.argv[1], 'w') as f:\n"
      "    f.attrs['format_version'] = 1\n"
      "    f.attrs['model'] = 'cosmos-policy-2b'\n"
      "    f.attrs['module'] = 'action'\n"
      "    f['layers'] = np.array([0, 9, 18, 27])\n"
      "    f['timesteps'] = np.arange(T, dtype=np.float64)\n"
      "    for task in ['task_10', 'task_2']:\n"
      "        g = f.create_group(f'perturbations/camera/{task}')\n"
      "        for name in ('pos', 'neg'):\n"
      "            x = (rng.normal(size=(5, L, T, D)) + (name == 'pos')).astype(np.float16)\n"
      "            g.create_dataset(name, data=x, chunks=(5, 1, 1, D), compression='gzip', shuffle=True, fletcher32=True)\n"
      "        g['neg_success'] = np.zeros(5, np.uint8)\n");
  const auto dumps = io::DumpSet::open({path});
  REQUIRE(dumps.entries().size() == 2);
  CHECK(dumps.entries()[0].task == "task_2");  // natural order
  CHECK(dumps.entries()[1].task == "task_10");
  CHECK(dumps.files()[0].layers == std::vector<int>{0, 9, 18, 27});
  CHECK(dumps.entries()[0].pos.filters == std::vector<std::string>{"shuffle", "gzip", "fletcher32"});
  CHECK(dumps.entries()[0].neg_success.size() == 5);
  std::vector<float> slab(5 * 16);
  dumps.read_pooled(1, io::Side::pos, 3, 1, slab.data());
  for (float v : slab) CHECK(std::isfinite(v));
}

TEST_CASE("a dump written the recommended way (1.10 format, fixed-length strings) reads", "[dump_reader]") {
  const std::string path = write_with_h5py(
      "from_h5py_v110.h5",
      "rng = np.random.default_rng(0)\n"
      "with h5py.File(sys.argv[1], 'w', libver=('v110', 'v110')) as f:\n"
      "    f.attrs['format_version'] = 1\n"
      "    f.attrs['model'] = np.bytes_('cosmos-policy-2b')\n"
      "    f.attrs['module'] = np.bytes_('action')\n"
      "    f.create_dataset('layers', data=np.array([0, 9]), fletcher32=True)\n"
      "    f.create_dataset('timesteps', data=np.arange(2, dtype=np.float64), fletcher32=True)\n"
      "    g = f.create_group('perturbations/camera/task_0')\n"
      "    for name in ('pos', 'neg'):\n"
      "        g.create_dataset(name, data=rng.normal(size=(3, 2, 2, 8)).astype(np.float32), chunks=(3, 1, 1, 8), fletcher32=True)\n"
      "    g.create_dataset('pairs', data=np.array([[0, 1], [2, 2]]), fletcher32=True)\n");
  const auto dumps = io::DumpSet::open({path});
  CHECK(dumps.files()[0].model == "cosmos-policy-2b");  // every byte of a fixed-length string
  CHECK(dumps.files()[0].module == "action");
  CHECK(dumps.files()[0].layers == std::vector<int>{0, 9});
  REQUIRE(dumps.entries().size() == 1);
  CHECK(dumps.entries()[0].pairs.size() == 2);
  CHECK(dumps.entries()[0].pos.filters == std::vector<std::string>{"fletcher32"});
}

TEST_CASE("a dump opened from a memory image reads like the file", "[dump_reader]") {
  io::DumpWriterOptions options;
  options.dtype = "float16";
  const std::string path = write_small_dump("image.h5", options, 2);
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto from_file = io::DumpSet::open({path});
  std::vector<std::string> problems;
  const auto from_memory = io::DumpSet::open_image("image in memory", bytes.data(), bytes.size(), problems);
  INFO(problems.size());
  CHECK(problems.empty());
  REQUIRE(from_memory.entries().size() == 1);
  CHECK(from_memory.files()[0].path == "image in memory");
  CHECK(from_memory.files()[0].model == "tiny");
  CHECK(from_memory.entries()[0].rows_per_sample == 2);
  CHECK(from_memory.scan_values(0).empty());
  std::vector<float> a(4 * 8), b(4 * 8);
  from_file.read_pooled(0, io::Side::pos, 1, 2, a.data());
  from_memory.read_pooled(0, io::Side::pos, 1, 2, b.data());
  CHECK(a == b);
  // A damaged image is one clean problem, not a crash.
  std::vector<char> damaged(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2));
  problems.clear();
  io::DumpSet::open_image("half an image", damaged.data(), damaged.size(), problems);
  CHECK(!problems.empty());
}

TEST_CASE("DumpSet::open throws one line naming the first problem and the count", "[dump_reader]") {
  try {
    io::DumpSet::open({temp_path("nope.h5"), temp_path("nope2.h5")});
    FAIL("expected an InputError");
  } catch (const InputError& error) {
    const std::string message = error.what();
    CHECK(message.find("nope.h5: cannot open: no such file") != std::string::npos);
    CHECK(message.find("and 1 more problem") != std::string::npos);
    CHECK(message.find('\n') == std::string::npos);
  }
}

namespace {

// The one-line message DumpSet::open throws for `path`, or "" when it opens.
std::string open_error(const std::string& path) {
  try {
    io::DumpSet::open({path});
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

// An h5py dump of one task whose root and task group are finished by `extra` (a Python snippet
// with `f` the file and `g` the task group).
std::string write_h5py_dump(const std::string& name, const std::string& layers, const std::string& extra) {
  return write_with_h5py(name,
                         "with h5py.File(sys.argv[1], 'w') as f:\n"
                         "    f.attrs['format_version'] = 1\n"
                         "    f.attrs['module'] = 'action'\n"
                         "    f['layers'] = " + layers + "\n"
                         "    f['timesteps'] = np.arange(2, dtype=np.float64)\n"
                         "    g = f.create_group('perturbations/camera/task_0')\n"
                         "    for side in ('pos', 'neg'):\n"
                         "        g[side] = np.random.default_rng(1).normal(size=(4, 3, 2, 8)).astype(np.float32)\n" +
                             extra);
}

}  // namespace

// Issue 12 item 13: a metadata dataset read whole as a list must be 1-D.
TEST_CASE("a 2-D /layers, /timesteps or success flag dataset is refused, not flattened", "[dump_reader]") {
  const std::string model = "    f.attrs['model'] = 'm'\n";
  const std::string layers = write_h5py_dump("layers_2d.h5", "np.arange(3).reshape(3, 1)", model);
  CHECK(open_error(layers) ==
        layers + ": /layers: expected a 1-D dataset of distinct layer indices >= 0, found rank 2 [3, 1]");
  const std::string scalar = write_h5py_dump("layers_scalar.h5", "np.int64(0)", model);
  CHECK(open_error(scalar).find(scalar + ": /layers: expected a 1-D dataset of distinct layer indices >= 0, found rank 0 []") == 0);
  const std::string timesteps = write_h5py_dump("timesteps_2d.h5", "np.arange(3)",
                                                model + "    del f['timesteps']\n    f['timesteps'] = np.arange(2.0).reshape(1, 2)\n");
  CHECK(open_error(timesteps).find(timesteps + ": /timesteps: expected a 1-D dataset of distinct, finite timestep values, "
                                   "found rank 2 [1, 2]") == 0);
  const std::string success = write_h5py_dump("success_2d.h5", "np.arange(3)", model + "    g['pos_success'] = np.ones((4, 1), np.uint8)\n");
  CHECK(open_error(success) == success + ": /perturbations/camera/task_0/pos_success: expected a 1-D dataset of integer "
                                         "success flags (0 or 1), one per sample, found rank 2 [4, 1]");
  const std::string good = write_h5py_dump("layers_1d.h5", "np.arange(3)", model);
  CHECK(open_error(good).empty());
}

// Issue 12 item 13: a fixed-length string "ab\0cd" is not silently read as "ab".
TEST_CASE("a string attribute holding a NUL byte is refused, NUL padding is not", "[dump_reader]") {
  const std::string nul = write_h5py_dump("model_with_nul.h5", "np.arange(3)", "    f.attrs['model'] = np.bytes_(b'ab\\x00cd')\n");
  CHECK(open_error(nul) ==
        nul + ": /: string attribute 'model' holds a NUL byte (byte 2 of 5); expected text without NUL bytes");
  const std::string padded = write_h5py_dump("model_nul_padded.h5", "np.arange(3)",
                                             "    f.attrs['model'] = np.array(b'tiny', dtype='S12')\n"
                                             "    f.attrs['module'] = np.array(b'action', dtype='S12')\n");
  CHECK(open_error(padded).empty());
  CHECK(io::DumpSet::open({padded}).files()[0].model == "tiny");
  CHECK(io::DumpSet::open({padded}).files()[0].module == "action");
}

// Issue 12 item 8: every cell of the chunk grid resolves to a stored chunk, in any file format.
TEST_CASE("dumps of the writer and of h5py pass the chunk index check, a hidden chunk does not", "[dump_reader]") {
  CHECK(open_error(write_small_dump("chunk_check.h5", {"float32", true, true}, 2)).empty());
  const std::string faults = std::string(WAM_SOURCE_DIR) + "/tests/faults/";
  CHECK(open_error(faults + "legacy.h5").empty());
  const std::string damaged = open_error(faults + "lf028.h5");
  CHECK(damaged.find("/perturbations/camera/task_2/pos: the chunk at [0, 0, 0, 0] (the slab of layer 0, timestep 0) is "
                     "missing from the chunk index") != std::string::npos);
}
