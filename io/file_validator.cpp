#include "io/file_validator.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "io/read_trace.hpp"

namespace wam::io {

std::string shape_text(const std::vector<std::uint64_t>& dims) { return fmt::format("[{}]", fmt::join(dims, ", ")); }

void FileValidator::problem(const std::string& object, const std::string& what) {
  problems_.push_back(fmt::format("{}: {}: {}", path_, object, what));
}

Hdf5Handle FileValidator::open_child(hid_t parent, const std::string& parent_path, const std::string& name, H5O_type_t type,
                                      bool required) {
  const std::string path = (parent_path == "/" ? "/" : parent_path + "/") + name;
  trace_read(path_, path);
  if (H5Lexists(parent, name.c_str(), link_access_.get()) <= 0) {
    if (required) problem(path, type == H5O_TYPE_GROUP ? "missing group" : "missing dataset");
    return {};
  }
  H5L_info_t link{};
  if (H5Lget_info(parent, name.c_str(), &link, link_access_.get()) < 0) {
    problem(path, "cannot read the link (corrupt file?)");
    return {};
  }
  if (link.type != H5L_TYPE_HARD) {
    problem(path, "is a soft or external link; links are not followed, store the object itself");
    return {};
  }
  H5O_info_t info{};  // the basic fields only: the others would walk a dataset's whole chunk index
  if (H5Oget_info_by_name2(parent, name.c_str(), &info, H5O_INFO_BASIC, link_access_.get()) < 0) {
    problem(path, "cannot read the object header (corrupt file?)");
    return {};
  }
  if (info.type != type) {
    problem(path, type == H5O_TYPE_GROUP ? "expected a group, found a dataset or other object"
                                         : "expected a dataset, found a group or other object");
    return {};
  }
  // No chunk cache (make_safe_dataset_access): every slab read covers whole chunks, which HDF5
  // then reads straight into the caller's buffer instead of through the cache.
  Hdf5Handle handle(type == H5O_TYPE_GROUP ? H5Gopen2(parent, name.c_str(), link_access_.get())
                                           : H5Dopen2(parent, name.c_str(), dataset_access_.get()));
  if (!handle) {
    problem(path, "cannot be opened (corrupt file?)");
    return {};
  }
  if (type == H5O_TYPE_DATASET) {
    if (auto refusal = refuse_storage(handle.get(), file_size_)) {
      problem(path, *refusal);
      return {};
    }
    if (auto missing = find_unindexed_chunk(handle.get())) {
      problem(path, unindexed_chunk_text(handle.get(), *missing));
      return {};
    }
  }
  return handle;
}

std::optional<DatasetLayout> FileValidator::check_float_array(hid_t dataset, const std::string& path,
                                                             const std::vector<std::int64_t>& expected, const char* shape_name) {
  auto layout = describe_dataset(dataset, path);
  if (!layout) {
    problem(path, "cannot read the dataset's shape or type (corrupt file?)");
    return std::nullopt;
  }
  Hdf5Handle type(H5Dget_type(dataset));
  bool ok = true;
  if (!is_ieee_float_type(type.get())) {
    problem(path, fmt::format("expected float16, float32 or float64 values, found {}{}",
                              is_float_type(type.get()) ? "a non-IEEE " : "", layout->dtype));
    ok = false;
  }
  if (layout->dims.size() != expected.size()) {
    problem(path, fmt::format("expected rank {} {}, found rank {} {}", expected.size(), shape_name,
                              layout->dims.size(), shape_text(layout->dims)));
    return std::nullopt;
  }
  for (std::size_t i = 0; i < expected.size(); ++i) {
    if (expected[i] >= 0 && layout->dims[i] != static_cast<std::uint64_t>(expected[i])) {
      std::vector<std::string> want;
      for (auto e : expected) want.push_back(e >= 0 ? std::to_string(e) : "*");
      problem(path, fmt::format("expected shape {} = [{}], found {}", shape_name, fmt::join(want, ", "),
                                shape_text(layout->dims)));
      return std::nullopt;
    }
  }
  if (layout->dims.empty() || layout->dims[0] == 0) {
    problem(path, "has no samples (N = 0); expected at least one");
    ok = false;
  }
  return ok ? layout : std::nullopt;
}

bool FileValidator::require_one_dimensional(hid_t dataset, const std::string& path, const char* what) {
  const auto layout = describe_dataset(dataset, path);
  if (layout && layout->dims.size() == 1) return true;
  problem(path, fmt::format("expected a 1-D dataset of {}, found {}", what,
                            layout ? fmt::format("rank {} {}", layout->dims.size(), shape_text(layout->dims)) : "an unreadable shape"));
  return false;
}

std::string FileValidator::unindexed_chunk_text(hid_t dataset, const std::vector<hsize_t>& offset) const {
  std::string slab;  // [N, L, T, ...] datasets: name the (layer, timestep) slab the chunk holds
  const auto layout = describe_dataset(dataset, "");
  if (axes_ && layout && offset.size() >= 4 && layout->chunk.size() == offset.size() && offset[1] < axes_->layers.size() &&
      offset[2] < axes_->timesteps.size())
    slab = fmt::format(" (the slab{} of layer {}, timestep {})", layout->chunk[1] == 1 && layout->chunk[2] == 1 ? "" : "s from",
                       axes_->layers[offset[1]], axes_->timesteps[offset[2]]);
  return fmt::format("the chunk at [{}]{} is missing from the chunk index (damaged chunk B-tree?); its values would "
                     "read as zeros", fmt::join(offset, ", "), slab);
}

}  // namespace wam::io
