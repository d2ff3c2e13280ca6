// io/float16_read: a float16 hyperslab read a block of halves at a time gives the floats of one
// whole read, for every block size, selection and byte order.
#include <catch2/catch.hpp>
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <vector>

#include "io/float16_read.hpp"
#include "io/hdf5_util.hpp"

using namespace wam;

namespace {

// An HDF5 file in memory (core driver, nothing on disk) holding one float16 dataset.
struct MemoryDataset {
  io::Hdf5Handle file, dataset;
  std::vector<std::uint16_t> bits;  // what it holds, row-major
  std::vector<hsize_t> dims;
};

MemoryDataset make_dataset(const std::vector<hsize_t>& dims, bool big_endian) {
  static int counter = 0;
  MemoryDataset m;
  m.dims = dims;
  io::Hdf5Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fapl_core(fapl.get(), 1 << 20, 0);
  m.file = io::Hdf5Handle(H5Fcreate(("float16_read_" + std::to_string(counter++) + ".h5").c_str(), H5F_ACC_TRUNC,
                                    H5P_DEFAULT, fapl.get()));
  REQUIRE(m.file);
  const std::size_t n = std::accumulate(dims.begin(), dims.end(), std::size_t{1}, std::multiplies<>());
  m.bits.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto b = static_cast<std::uint16_t>(i * 40503u + 0x1234u);
    if ((b & 0x7c00) == 0x7c00) b &= 0x83ff;  // no NaN or infinity: comparable by value
    m.bits[i] = b;
  }
  io::Hdf5Handle file_type = io::make_float16_type();
  if (big_endian) H5Tset_order(file_type.get(), H5T_ORDER_BE);
  io::Hdf5Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  m.dataset = io::Hdf5Handle(H5Dcreate2(m.file.get(), "x", file_type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  REQUIRE(m.dataset);
  const io::Hdf5Handle memory_type = io::make_float16_type();
  REQUIRE(H5Dwrite(m.dataset.get(), memory_type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, m.bits.data()) >= 0);
  return m;
}

// The selection's values as floats, from the halves the test wrote (Eigen::half's cast).
std::vector<float> expected(const MemoryDataset& m, const std::vector<hsize_t>& start, const std::vector<hsize_t>& count) {
  std::vector<float> out;
  std::vector<hsize_t> at(count.size(), 0);
  const std::size_t total = std::accumulate(count.begin(), count.end(), std::size_t{1}, std::multiplies<>());
  for (std::size_t k = 0; k < total; ++k) {
    std::size_t offset = 0;
    for (std::size_t d = 0; d < count.size(); ++d) offset = offset * m.dims[d] + start[d] + at[d];
    out.push_back(static_cast<float>(Eigen::half(Eigen::half_impl::raw_uint16_to_half(m.bits[offset]))));
    for (std::size_t d = count.size(); d-- > 0;) {
      if (++at[d] < count[d]) break;
      at[d] = 0;
    }
  }
  return out;
}

std::vector<float> read(const MemoryDataset& m, const std::vector<hsize_t>& start, const std::vector<hsize_t>& count,
                        std::size_t block_values) {
  const std::size_t total = std::accumulate(count.begin(), count.end(), std::size_t{1}, std::multiplies<>());
  std::vector<float> out(total + 1, -7.0f);
  const io::Hdf5Handle space(H5Dget_space(m.dataset.get()));
  const io::Hdf5Handle half = io::make_float16_type();
  REQUIRE(io::read_float16_hyperslab(m.dataset.get(), space.get(), half.get(), start, count, out.data(), block_values));
  CHECK(out.back() == -7.0f);  // nothing written past the selection
  out.pop_back();
  return out;
}

}  // namespace

TEST_CASE("float16 read: blocks of any size give the whole selection's floats (pooled and unpooled shapes)", "[float16_read]") {
  io::silence_hdf5_errors();
  struct Case { std::vector<hsize_t> dims, start, count; };
  const std::vector<Case> cases = {
      {{6, 3, 2, 5}, {0, 1, 1, 0}, {6, 1, 1, 5}},            // a pooled slab [N, L, T, D]
      {{6, 3, 2, 5}, {2, 0, 1, 1}, {3, 2, 1, 3}},            // inner selections, several layers
      {{4, 2, 2, 3, 5}, {1, 1, 0, 0, 0}, {3, 1, 1, 3, 5}},   // unpooled rows [N, L, T, R, D]
      {{7}, {2}, {4}},                                       // rank 1
  };
  for (const bool big_endian : {false, true})
    for (const auto& c : cases) {
      const MemoryDataset m = make_dataset(c.dims, big_endian);
      const std::vector<float> want = expected(m, c.start, c.count);
      for (std::size_t block = 1; block <= want.size() + 2; ++block) {
        INFO("rank " << c.dims.size() << ", big endian " << big_endian << ", block " << block);
        CHECK(read(m, c.start, c.count, block) == want);
      }
    }
}

TEST_CASE("float16 read: the default block splits samples larger than it and slabs of many samples", "[float16_read]") {
  io::silence_hdf5_errors();
  const auto d_large = static_cast<hsize_t>(io::kFloat16BlockValues + io::kFloat16BlockValues / 7);  // one sample: two blocks
  const auto d_small = static_cast<hsize_t>(io::kFloat16BlockValues / 3 + 5);                      // three samples a block at most
  for (const hsize_t d : {d_large, d_small}) {
    const MemoryDataset m = make_dataset({4, 1, 2, d}, false);
    const std::vector<hsize_t> start{0, 0, 1, 0}, count{4, 1, 1, d};
    CHECK(read(m, start, count, io::kFloat16BlockValues) == expected(m, start, count));
  }
}

TEST_CASE("float16 read: an empty selection reads nothing; a failing read returns false", "[float16_read]") {
  io::silence_hdf5_errors();
  const MemoryDataset m = make_dataset({3, 4}, false);
  const io::Hdf5Handle space(H5Dget_space(m.dataset.get()));
  const io::Hdf5Handle half = io::make_float16_type();
  float out = -7.0f;
  CHECK(io::read_float16_hyperslab(m.dataset.get(), space.get(), half.get(), {1, 0}, {0, 4}, &out));
  CHECK(out == -7.0f);
  std::vector<float> values(8);
  CHECK_FALSE(io::read_float16_hyperslab(m.dataset.get(), space.get(), half.get(), {2, 0}, {2, 4}, values.data()));  // past the end
}
