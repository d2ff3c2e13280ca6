#include "analysis/slab_buffer.hpp"

#include <cstdlib>
#include <new>
#include <sys/mman.h>

namespace wam::analysis {

namespace {
constexpr std::size_t kHugePage = std::size_t{2} << 20;
}

void SlabBuffer::Free::operator()(float* p) const { std::free(p); }

float* SlabBuffer::reserve(std::size_t count) {
  if (count <= capacity_) return data_.get();
  const std::size_t bytes = (count * sizeof(float) + kHugePage - 1) / kHugePage * kHugePage;
  data_.reset();
  auto* p = static_cast<float*>(std::aligned_alloc(kHugePage, bytes));
  if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  madvise(p, bytes, MADV_HUGEPAGE);  // advice only: without huge pages the buffer works the same
#endif
  data_.reset(p);
  capacity_ = bytes / sizeof(float);
  return p;
}

}  // namespace wam::analysis
