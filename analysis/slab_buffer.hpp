#pragma once
// Float storage for whole (layer, timestep) slabs, allocated once per sweep and reused for every
// slab. Large allocations ask for transparent huge pages: on the target machines first-touching a
// fresh 4 KiB page costs ~15 us, so a 5 MB slab buffer would cost ~20 ms before the first read;
// 2 MiB pages cut that about threefold. The contents start uninitialised (reads overwrite them).
#include <cstddef>
#include <memory>

namespace wam::analysis {

class SlabBuffer {
 public:
  // Makes room for `count` floats (keeping nothing) and returns the start.
  float* reserve(std::size_t count);
  float* data() const { return data_.get(); }

 private:
  struct Free {
    void operator()(float* p) const;
  };
  std::unique_ptr<float, Free> data_;
  std::size_t capacity_ = 0;
};

}  // namespace wam::analysis
