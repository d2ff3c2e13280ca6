#include "io/float16_read.hpp"

#include <algorithm>
#include <cstdint>

#include "io/half_to_float.hpp"

namespace wam::io {

bool read_float16_hyperslab(hid_t dataset, hid_t file_space, hid_t half_type, const std::vector<hsize_t>& start,
                            const std::vector<hsize_t>& count, float* out, std::size_t block_values) {
  const std::size_t rank = count.size();
  if (rank == 0 || std::find(count.begin(), count.end(), hsize_t{0}) != count.end()) return true;
  block_values = std::max<std::size_t>(1, block_values);
  // Blocks split dimension `split`: each is a run along it of whole sub-arrays of the dimensions after
  // it, and every index of the dimensions before it (those of extent 1 in the block) in turn.
  std::size_t split = rank - 1, inner = 1;  // inner: values of one index along `split`
  while (split > 0 && inner * count[split] <= block_values) inner *= count[split--];
  const hsize_t step = std::max<hsize_t>(1, block_values / inner);

  // Per thread, not in the DumpSet: its reads come from whichever thread the sweep's pipeline or a
  // prefetch runs them on. Those are one at a time today, but nothing here needs them to be.
  thread_local std::vector<std::uint16_t> halves;
  halves.resize(static_cast<std::size_t>(std::min(step, count[split])) * inner);

  std::vector<hsize_t> block_start(start), block_count(count), outer(split, 0);
  for (std::size_t d = 0; d < split; ++d) block_count[d] = 1;
  for (;;) {
    for (std::size_t d = 0; d < split; ++d) block_start[d] = start[d] + outer[d];
    for (hsize_t along = 0; along < count[split]; along += step) {
      block_start[split] = start[split] + along;
      block_count[split] = std::min(step, count[split] - along);
      const auto values = static_cast<std::size_t>(block_count[split]) * inner;
      // A memory space of the block's own shape keeps HDF5 on its fast contiguous-copy path.
      Hdf5Handle memory_space(H5Screate_simple(static_cast<int>(rank), block_count.data(), nullptr));
      if (!memory_space ||
          H5Sselect_hyperslab(file_space, H5S_SELECT_SET, block_start.data(), nullptr, block_count.data(), nullptr) < 0 ||
          H5Dread(dataset, half_type, memory_space.get(), file_space, H5P_DEFAULT, halves.data()) < 0)
        return false;
      half_to_float(halves.data(), out, values);
      out += values;
    }
    std::size_t d = split;  // the next index of the outer dimensions, last fastest
    while (d > 0 && ++outer[d - 1] == count[d - 1]) outer[--d] = 0;
    if (d == 0) return true;
  }
}

}  // namespace wam::io
