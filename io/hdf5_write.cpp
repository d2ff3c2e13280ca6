#include "io/hdf5_write.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <stdexcept>

#include "wamsep/error.hpp"
#include "io/hdf5_util.hpp"

namespace wam::io {

void check_hdf5(long long status, const std::string& file, const std::string& object, const char* what) {
  if (status < 0) throw InputError(fmt::format("{}: {}: {} failed (disk full or unwritable?)", file, object, what));
}

Hdf5Handle make_checksummed_file_access() {
  Hdf5Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  if (!fapl || H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_V110) < 0)
    throw std::runtime_error("HDF5 cannot set up the 1.10 file format");
  return fapl;
}

Hdf5Handle make_untimed_file_create() {
  Hdf5Handle fcpl(H5Pcreate(H5P_FILE_CREATE));
  if (!fcpl || H5Pset_obj_track_times(fcpl.get(), 0) < 0) throw std::runtime_error("HDF5 cannot set up a file-creation list");
  return fcpl;
}

MemoryHdf5File::MemoryHdf5File(const std::string& name, std::size_t size_hint) : name_(name) {
  silence_hdf5_errors();
  Hdf5Handle fapl = make_checksummed_file_access();
  // One growth step for the whole file where the hint is right: no copies of a large image.
  check_hdf5(H5Pset_fapl_core(fapl.get(), std::max<std::size_t>(1 << 20, size_hint + size_hint / 8), 0), name_, "/", "setting up the in-memory file");
  file_ = Hdf5Handle(H5Fcreate(name_.c_str(), H5F_ACC_TRUNC, make_untimed_file_create().get(), fapl.get()));
  check_hdf5(file_.get(), name_, "/", "creating file");
}

namespace {

// Bob Jenkins' lookup3 hashlittle(), the checksum of HDF5's metadata (H5_checksum_lookup3).
std::uint32_t lookup3(const unsigned char* k, std::size_t length) {
  auto rot = [](std::uint32_t x, int r) { return (x << r) | (x >> (32 - r)); };
  std::uint32_t a, b, c;
  a = b = c = 0xdeadbeef + static_cast<std::uint32_t>(length);
  auto word = [&](std::size_t at) {
    return std::uint32_t(k[at]) | std::uint32_t(k[at + 1]) << 8 | std::uint32_t(k[at + 2]) << 16 | std::uint32_t(k[at + 3]) << 24;
  };
  for (; length > 12; length -= 12, k += 12) {
    a += word(0), b += word(4), c += word(8);
    a -= c, a ^= rot(c, 4), c += b, b -= a, b ^= rot(a, 6), a += c, c -= b, c ^= rot(b, 8), b += a;
    a -= c, a ^= rot(c, 16), c += b, b -= a, b ^= rot(a, 19), a += c, c -= b, c ^= rot(b, 4), b += a;
  }
  if (length == 0) return c;
  unsigned char tail[12] = {};
  std::copy(k, k + length, tail);
  k = tail;
  a += word(0), b += word(4), c += word(8);
  c ^= b, c -= rot(b, 14), a ^= c, a -= rot(c, 11), b ^= a, b -= rot(a, 25);
  c ^= b, c -= rot(b, 16), a ^= c, a -= rot(c, 4), b ^= a, b -= rot(a, 14);
  c ^= b, c -= rot(b, 24);
  return c;
}

// HDF5 1.10.8's H5Fget_file_image clears a version-3 superblock's "open for writing" flag in the
// image but leaves the checksum computed with it set, so the image fails its own check on open
// ("incorrect metadata checksum"). The checksum is made again over the superblock as it is.
void repair_superblock_checksum(std::vector<char>& image) {
  static constexpr unsigned char kSignature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  constexpr std::size_t kChecked = 44;  // v3 with 8-byte addresses: 12 bytes, 4 addresses, then the checksum
  if (image.size() < kChecked + 4 || !std::equal(kSignature, kSignature + 8, reinterpret_cast<const unsigned char*>(image.data())) ||
      image[8] != 3 || image[9] != 8)
    return;
  const std::uint32_t sum = lookup3(reinterpret_cast<const unsigned char*>(image.data()), kChecked);
  for (int i = 0; i < 4; ++i) image[kChecked + static_cast<std::size_t>(i)] = static_cast<char>((sum >> (8 * i)) & 0xff);
}

}  // namespace

std::vector<char> MemoryHdf5File::image() {
  // H5Fget_file_image copies the driver's bytes: the metadata cache must be written to them first.
  check_hdf5(H5Fflush(file_.get(), H5F_SCOPE_GLOBAL), name_, "/", "flushing");
  const ssize_t size = H5Fget_file_image(file_.get(), nullptr, 0);
  check_hdf5(size, name_, "/", "flushing");
  std::vector<char> bytes(static_cast<std::size_t>(size));
  check_hdf5(H5Fget_file_image(file_.get(), bytes.data(), bytes.size()), name_, "/", "flushing");
  check_hdf5(H5Fclose(file_.release()), name_, "/", "closing");
  repair_superblock_checksum(bytes);
  return bytes;
}

namespace {

constexpr hsize_t kMaxCompactBytes = 32 * 1024;  // HDF5's limit is 64 KiB per header message
constexpr hsize_t kMaxChunkBytes = 1 << 20;       // HDF5's default chunk cache holds one such chunk

// Strings as one fixed-length type, as long as the longest (HDF5 refuses a size of 0), NUL-padded.
class FixedStrings {
 public:
  explicit FixedStrings(const std::vector<std::string>& values) : type_(H5Tcopy(H5T_C_S1)) {
    std::size_t width = 1;
    for (const auto& value : values) width = std::max(width, value.size());
    H5Tset_size(type_.get(), width);
    H5Tset_strpad(type_.get(), H5T_STR_NULLPAD);
    H5Tset_cset(type_.get(), H5T_CSET_UTF8);
    bytes_.assign(values.size() * width, '\0');
    for (std::size_t i = 0; i < values.size(); ++i) std::copy(values[i].begin(), values[i].end(), bytes_.begin() + i * width);
  }
  hid_t type() const { return type_.get(); }
  const char* data() const { return bytes_.data(); }

 private:
  Hdf5Handle type_;
  std::vector<char> bytes_;
};

// numpy's bool as h5py stores it: an int8 enum with FALSE = 0 and TRUE = 1.
Hdf5Handle boolean_type() {
  Hdf5Handle type(H5Tenum_create(H5T_NATIVE_INT8));
  const std::int8_t no = 0, yes = 1;
  H5Tenum_insert(type.get(), "FALSE", &no);
  H5Tenum_insert(type.get(), "TRUE", &yes);
  return type;
}

void write_attribute(Hdf5Target target, const std::string& name, hid_t file_type, hid_t memory_type,
                     const std::vector<hsize_t>& shape, const void* data) {
  if (H5Aexists(target.location, name.c_str()) > 0) H5Adelete(target.location, name.c_str());
  Hdf5Handle space(shape.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(static_cast<int>(shape.size()), shape.data(), nullptr));
  Hdf5Handle attribute(H5Acreate2(target.location, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  check_hdf5(attribute.get(), target.file, name, "creating attribute");
  static const std::int64_t nothing = 0;  // an empty list's buffer: HDF5 refuses a null one
  check_hdf5(H5Awrite(attribute.get(), memory_type, data ? data : &nothing), target.file, name, "writing attribute");
}

// Chunk extents of at most kMaxChunkBytes: whole trailing dimensions, as many leading rows as fit.
std::vector<hsize_t> chunk_extents(const std::vector<hsize_t>& dims, std::size_t element_bytes) {
  std::vector<hsize_t> chunk(dims);
  for (std::size_t i = 0; i < chunk.size(); ++i) {
    hsize_t inner = element_bytes;
    for (std::size_t j = i + 1; j < chunk.size(); ++j) inner *= chunk[j];
    if (inner * chunk[i] <= kMaxChunkBytes) break;
    chunk[i] = std::max<hsize_t>(1, kMaxChunkBytes / inner);
    if (inner * chunk[i] <= kMaxChunkBytes) break;
  }
  return chunk;
}

void write_whole(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape, hid_t file_type,
                 hid_t memory_type, const void* data, DatasetStorage storage) {
  const std::vector<hsize_t> dims(shape.begin(), shape.end());
  Hdf5Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  check_hdf5(space.get(), target.file, name, "creating dataspace");
  Hdf5Handle plist(H5Pcreate(H5P_DATASET_CREATE));
  check_hdf5(plist.get(), target.file, name, "creating property list");
  check_hdf5(H5Pset_obj_track_times(plist.get(), 0), target.file, name, "setting property");  // identical results, identical bytes
  hsize_t count = 1;
  for (auto d : dims) count *= d;
  const std::size_t element_bytes = H5Tget_size(file_type);
  if (count * element_bytes <= kMaxCompactBytes) {
    check_hdf5(H5Pset_layout(plist.get(), H5D_COMPACT), target.file, name, "setting the compact layout");
  } else if (storage == DatasetStorage::checksummed) {
    const auto chunk = chunk_extents(dims, element_bytes);
    check_hdf5(H5Pset_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data()), target.file, name, "setting the chunks");
    check_hdf5(H5Pset_fletcher32(plist.get()), target.file, name, "setting the checksum filter");
  }
  Hdf5Handle link_plist(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(link_plist.get(), 1);  // names may be paths: "camera/hinge"
  Hdf5Handle dataset(H5Dcreate2(target.location, name.c_str(), file_type, space.get(), link_plist.get(), plist.get(),
                                H5P_DEFAULT));
  check_hdf5(dataset.get(), target.file, name, "creating dataset");
  // A small conversion buffer: HDF5's default 1 MiB buffer per write is fresh memory, costly to
  // touch, for a few kilobytes of text.
  Hdf5Handle transfer(H5Pcreate(H5P_DATASET_XFER));
  H5Pset_buffer(transfer.get(), 64 * 1024, nullptr, nullptr);
  if (count > 0)
    check_hdf5(H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, transfer.get(), data), target.file, name,
               "writing dataset");
  check_hdf5(H5Dclose(dataset.release()), target.file, name, "closing dataset");
}

void write_scalar(Hdf5Target target, const std::string& name, hid_t file_type, hid_t memory_type, const void* value) {
  Hdf5Handle space(H5Screate(H5S_SCALAR));
  check_hdf5(space.get(), target.file, name, "creating dataspace");
  Hdf5Handle plist(H5Pcreate(H5P_DATASET_CREATE));
  check_hdf5(plist.get(), target.file, name, "creating property list");
  check_hdf5(H5Pset_obj_track_times(plist.get(), 0), target.file, name, "setting property");
  check_hdf5(H5Pset_layout(plist.get(), H5D_COMPACT), target.file, name, "setting the compact layout");
  Hdf5Handle dataset(H5Dcreate2(target.location, name.c_str(), file_type, space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT));
  check_hdf5(dataset.get(), target.file, name, "creating dataset");
  check_hdf5(H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value), target.file, name, "writing dataset");
}

}  // namespace

void write_scalar_dataset(Hdf5Target target, const std::string& name, double value) {
  write_scalar(target, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value);
}
void write_scalar_dataset(Hdf5Target target, const std::string& name, float value) {
  write_scalar(target, name, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, &value);
}
void write_scalar_dataset(Hdf5Target target, const std::string& name, std::int64_t value) {
  write_scalar(target, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value);
}

void write_fixed_string_attribute(Hdf5Target target, const std::string& name, const std::string& value) {
  Hdf5Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), std::max<std::size_t>(1, value.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  write_attribute(target, name, type.get(), type.get(), {}, value.empty() ? "" : value.data());
}

void write_fixed_strings_attribute(Hdf5Target target, const std::string& name, const std::vector<std::string>& values) {
  const FixedStrings strings(values);
  write_attribute(target, name, strings.type(), strings.type(), {values.size()}, strings.data());
}

void write_unsigned_attribute(Hdf5Target target, const std::string& name, std::uint64_t value) {
  write_attribute(target, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, {}, &value);
}

void write_integers_attribute(Hdf5Target target, const std::string& name, const std::vector<std::int64_t>& values) {
  write_attribute(target, name, H5T_STD_I64LE, H5T_NATIVE_INT64, {values.size()}, values.data());
}

void write_boolean_attribute(Hdf5Target target, const std::string& name, bool value) {
  const Hdf5Handle type = boolean_type();
  const std::int8_t byte = value ? 1 : 0;
  write_attribute(target, name, type.get(), type.get(), {}, &byte);
}

void write_integer_attribute(Hdf5Target target, const std::string& name, std::int64_t value) {
  write_attribute(target, name, H5T_STD_I64LE, H5T_NATIVE_INT64, {}, &value);
}

void write_double_attribute(Hdf5Target target, const std::string& name, double value) {
  write_attribute(target, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, &value);
}

void write_doubles_attribute(Hdf5Target target, const std::string& name, const std::vector<double>& values,
                             const std::vector<std::uint64_t>& shape) {
  write_attribute(target, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, std::vector<hsize_t>(shape.begin(), shape.end()),
                  values.data());
}

void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const double* values, DatasetStorage storage) {
  write_whole(target, name, shape, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, values, storage);
}
void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const float* values, DatasetStorage storage) {
  write_whole(target, name, shape, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, values, storage);
}
void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const std::int64_t* values, DatasetStorage storage) {
  write_whole(target, name, shape, H5T_STD_I64LE, H5T_NATIVE_INT64, values, storage);
}

void write_strings_dataset(Hdf5Target target, const std::string& name, const std::vector<std::string>& values) {
  const FixedStrings strings(values);
  write_whole(target, name, {values.size()}, strings.type(), strings.type(), strings.data(), DatasetStorage::checksummed);
}

void write_booleans_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                            const std::vector<bool>& values) {
  const Hdf5Handle type = boolean_type();
  const std::vector<std::int8_t> bytes(values.begin(), values.end());
  write_whole(target, name, shape, type.get(), type.get(), bytes.data(), DatasetStorage::checksummed);
}

Hdf5Handle create_group(Hdf5Target target, const std::string& name) {
  Hdf5Handle group_plist(H5Pcreate(H5P_GROUP_CREATE));
  H5Pset_obj_track_times(group_plist.get(), 0);
  // Missing parents are made here with the same list: HDF5's intermediate groups would carry
  // timestamps in the object headers of 1.10-format files (DumpWriter), changing every run's bytes.
  for (std::size_t slash = name.find('/', 1); slash != std::string::npos; slash = name.find('/', slash + 1)) {
    const std::string parent = name.substr(0, slash);
    if (H5Lexists(target.location, parent.c_str(), H5P_DEFAULT) > 0) continue;
    Hdf5Handle made(H5Gcreate2(target.location, parent.c_str(), H5P_DEFAULT, group_plist.get(), H5P_DEFAULT));
    check_hdf5(made.get(), target.file, parent, "creating group");
  }
  Hdf5Handle group(H5Gcreate2(target.location, name.c_str(), H5P_DEFAULT, group_plist.get(), H5P_DEFAULT));
  check_hdf5(group.get(), target.file, name, "creating group");
  return group;
}

}  // namespace wam::io
