#pragma once
// The per-object checks of dump validation: each child object opened through a hard link of the
// expected type, a dataset's storage and chunk index checked before anything reads it, float
// arrays of the expected shape, 1-D metadata lists. Problems are collected, one line each, as
// "FILE: /object: what was expected".
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "io/dump_state.hpp"
#include "io/hdf5_handle.hpp"
#include "io/hdf5_util.hpp"

namespace wam::io {

std::string shape_text(const std::vector<std::uint64_t>& dims);

class FileValidator {
 public:
  FileValidator(const std::string& path, std::vector<std::string>& problems) : path_(path), problems_(problems) {}
  void set_file_size(std::uint64_t bytes) { file_size_ = bytes; }

  void problem(const std::string& object, const std::string& what);

  // Opens a child that must be a hard link to an object of the given type; no soft or
  // external link is ever followed (the link access lists also refuse external traversal).
  // A dataset's storage is checked (refuse_storage) before anything reads it.
  Hdf5Handle open_child(hid_t parent, const std::string& parent_path, const std::string& name, H5O_type_t type,
                        bool required);

  // A float dataset of the given rank whose dims match `expected` where expected is >= 0.
  std::optional<DatasetLayout> check_float_array(hid_t dataset, const std::string& path,
                                                 const std::vector<std::int64_t>& expected, const char* shape_name);

  // A metadata dataset read whole into a list must be 1-D: [3, 1] is not a list of 3.
  bool require_one_dimensional(hid_t dataset, const std::string& path, const char* what);

  const std::string& path() const { return path_; }
  // The file's layers and timesteps, once read: messages then name a slab by them.
  void set_axes(const FileInfo* axes) { axes_ = axes; }

 private:
  std::string unindexed_chunk_text(hid_t dataset, const std::vector<hsize_t>& offset) const;

  std::string path_;
  std::vector<std::string>& problems_;
  std::uint64_t file_size_ = 0;
  const FileInfo* axes_ = nullptr;
  Hdf5Handle link_access_ = make_safe_link_access();
  Hdf5Handle dataset_access_ = make_safe_dataset_access();
};

}  // namespace wam::io
