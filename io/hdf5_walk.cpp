#include "io/hdf5_walk.hpp"

#include <filesystem>
#include <fmt/format.h>
#include <set>
#include <vector>

#include "io/hdf5_handle.hpp"
#include "io/hdf5_util.hpp"
#include "io/input_file.hpp"
#include "io/printable_text.hpp"
#include "io/read_trace.hpp"
#include "wamsep/error.hpp"

namespace wam::io {
namespace {

constexpr int kMaxDepth = 64;                        // groups nested deeper are not ours
constexpr std::size_t kMaxObjects = 1 << 20;         // links visited
constexpr std::uint64_t kMaxValueBytes = 1ull << 30;  // one attribute's or dataset's values in memory

class Walk {
 public:
  Walk(const std::string& path, std::uint64_t file_size) : path_(path), file_size_(file_size) {}

  void root(hid_t root) {
    H5O_info_t info{};
    if (H5Oget_info2(root, &info, H5O_INFO_BASIC) < 0) fail("/", "cannot read the object header");
    visited_.insert(info.addr);  // a link back to the root is not walked again
    attributes(root, "/");
    group(root, "/", 0);
  }

  void group(hid_t group, const std::string& group_path, int depth) {
    if (depth > kMaxDepth) fail(group_path, "groups nested too deep");
    const auto names = list_children(group);
    for (const auto& name : names) {
      const std::string child = (group_path == "/" ? "/" : group_path + "/") + name;
      trace_read(path_, child);
      if (++objects_ > kMaxObjects) fail(child, "too many objects");
      H5L_info_t link{};
      if (H5Lget_info(group, name.c_str(), &link, links_.get()) < 0) fail(child, "cannot read the link");
      if (link.type != H5L_TYPE_HARD) continue;  // never followed by the readers either
      H5O_info_t info{};
      if (H5Oget_info_by_name2(group, name.c_str(), &info, H5O_INFO_BASIC, links_.get()) < 0)
        fail(child, "cannot read the object header");
      if (!visited_.insert(info.addr).second) continue;  // a second hard link to an object read already
      Hdf5Handle object(H5Oopen(group, name.c_str(), links_.get()));
      if (!object) fail(child, "cannot be opened");
      attributes(object.get(), child);
      if (info.type == H5O_TYPE_GROUP) this->group(object.get(), child, depth + 1);
      else if (info.type == H5O_TYPE_DATASET) dataset(object.get(), child);
    }
  }

  void attributes(hid_t object, const std::string& object_path) {
    H5O_info_t info{};
    if (H5Oget_info2(object, &info, H5O_INFO_NUM_ATTRS) < 0) fail(object_path, "cannot count its attributes");
    for (hsize_t i = 0; i < info.num_attrs; ++i) {
      const std::string where = fmt::format("{} attribute {}", object_path, i);
      trace_read(path_, where);
      Hdf5Handle attribute(H5Aopen_by_idx(object, ".", H5_INDEX_NAME, H5_ITER_NATIVE, i, H5P_DEFAULT, H5P_DEFAULT));
      if (!attribute) fail(where, "cannot be opened");
      Hdf5Handle type(H5Aget_type(attribute.get())), space(H5Aget_space(attribute.get()));
      if (!type || !space) fail(where, "cannot read its type or shape");
      Values values(type.get(), space.get(), path_, where);
      if (values.count() > 0 && H5Aread(attribute.get(), values.memory_type(), values.data()) < 0) values.unread(), fail(where, "cannot be read");
    }
  }

  void dataset(hid_t dataset, const std::string& dataset_path) {
    if (const auto refusal = refuse_storage(dataset, file_size_)) fail(dataset_path, *refusal);
    Hdf5Handle type(H5Dget_type(dataset)), space(H5Dget_space(dataset));
    if (!type || !space) fail(dataset_path, "cannot read its type or shape");
    Values values(type.get(), space.get(), path_, dataset_path);
    if (values.count() > 0 && H5Dread(dataset, values.memory_type(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
      values.unread(), fail(dataset_path, "cannot be read");
  }

 private:
  // A buffer for an object's values in their native memory type; variable-length ones reclaimed.
  class Values {
   public:
    Values(hid_t file_type, hid_t space, const std::string& file, const std::string& object)
        : memory_(H5Tget_native_type(file_type, H5T_DIR_DEFAULT)), space_(H5Scopy(space)) {
      const hssize_t count = H5Sget_simple_extent_npoints(space);
      const std::size_t size = memory_ ? H5Tget_size(memory_.get()) : 0;
      if (!memory_ || !space_ || count < 0 || size == 0 || double(count) * double(size) > double(kMaxValueBytes))
        throw InputError(printable(fmt::format("{}: {}: has values of an unreadable type or size", file, object)));
      count_ = static_cast<std::size_t>(count);
      bytes_.assign(count_ * size, 0);
      variable_ = H5Tdetect_class(memory_.get(), H5T_VLEN) > 0 || H5Tis_variable_str(memory_.get()) > 0 ||
                  (H5Tget_class(memory_.get()) == H5T_COMPOUND && H5Tdetect_class(memory_.get(), H5T_STRING) > 0);
    }
    ~Values() {
      if (variable_ && count_ > 0) H5Dvlen_reclaim(memory_.get(), space_.get(), H5P_DEFAULT, bytes_.data());
    }
    Values(const Values&) = delete;
    Values& operator=(const Values&) = delete;
    std::size_t count() const { return count_; }
    hid_t memory_type() const { return memory_.get(); }
    void* data() { return bytes_.data(); }
    void unread() { variable_ = false; }  // a failed read: no heap pointers to free

   private:
    Hdf5Handle memory_, space_;
    std::vector<unsigned char> bytes_;
    std::size_t count_ = 0;
    bool variable_ = false;
  };

  [[noreturn]] void fail(const std::string& object, const std::string& what) const {
    throw InputError(printable(fmt::format("{}: {}: {}", path_, object, what)));
  }

  std::string path_;
  std::uint64_t file_size_;
  std::size_t objects_ = 0;
  std::set<haddr_t> visited_;
  Hdf5Handle links_ = make_safe_link_access();
};

}  // namespace

void read_every_object(const std::string& path, const std::string& expected) {
  silence_hdf5_errors();
  trace_read(path, "/");
  if (const auto refusal = refuse_input_file(path, expected)) throw InputError(*refusal);
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(printable(fmt::format("{}: not an HDF5 file; expected {}", path, expected)));
  std::error_code error;
  const auto size = std::filesystem::file_size(path, error);
  Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file) throw InputError(printable(fmt::format("{}: HDF5 cannot open it: the file is truncated or corrupt", path)));
  Walk walk(path, error ? 0 : size);
  Hdf5Handle root(H5Oopen(file.get(), "/", H5P_DEFAULT));
  if (!root) throw InputError(printable(fmt::format("{}: /: cannot be opened", path)));
  walk.root(root.get());
}

}  // namespace wam::io
