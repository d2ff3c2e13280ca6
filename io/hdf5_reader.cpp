#include "io/hdf5_reader.hpp"

#include <filesystem>
#include <fmt/format.h>

#include "io/hdf5_handle.hpp"
#include "io/hdf5_util.hpp"
#include "io/input_file.hpp"
#include "io/printable_text.hpp"
#include "wamsep/error.hpp"

namespace wam::io {

struct Hdf5Reader::File {
  Hdf5Handle id;
};

namespace {

InputError object_error(const std::string& path, const std::string& object, const std::string& what) {
  return InputError(printable(fmt::format("{}: {}: {}", path, object, what)));
}

Hdf5Handle open_object(hid_t file, const std::string& path, const std::string& object, H5I_type_t kind, const char* noun) {
  if (object != "/" && H5Lexists(file, object.c_str(), H5P_DEFAULT) <= 0)
    throw object_error(path, object, fmt::format("no such {} (is this the right file?)", noun));
  static const Hdf5Handle links = make_safe_link_access();
  Hdf5Handle handle(H5Oopen(file, object.c_str(), object == "/" ? H5P_DEFAULT : links.get()));
  if (!handle || H5Iget_type(handle.get()) != kind) throw object_error(path, object, fmt::format("is not a {}", noun));
  return handle;
}

Hdf5Handle open_any(hid_t file, const std::string& path, const std::string& object) {
  if (object != "/" && H5Lexists(file, object.c_str(), H5P_DEFAULT) <= 0) throw object_error(path, object, "no such object");
  Hdf5Handle handle(H5Oopen(file, object.c_str(), H5P_DEFAULT));
  if (!handle) throw object_error(path, object, "cannot be opened (corrupt file?)");
  return handle;
}

}  // namespace

Hdf5Reader::Hdf5Reader(const std::string& path, const std::string& expected) : path_(path), file_(std::make_unique<File>()) {
  silence_hdf5_errors();
  if (const auto refusal = refuse_input_file(path, expected)) throw InputError(*refusal);
  std::error_code error;
  file_size_ = std::filesystem::file_size(path, error);
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(printable(fmt::format("{}: not an HDF5 file; expected {}", path, expected)));
  file_->id = Hdf5Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file_->id) throw InputError(printable(fmt::format("{}: HDF5 cannot open it: the file is truncated or corrupt", path)));
}

Hdf5Reader::~Hdf5Reader() = default;

bool Hdf5Reader::exists(const std::string& object) const {
  if (object == "/") return true;
  // H5Lexists needs every intermediate link to exist: check each prefix.
  for (std::size_t slash = object.find('/', 1);; slash = object.find('/', slash + 1)) {
    const std::string prefix = object.substr(0, slash);
    if (H5Lexists(file_->id.get(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (slash == std::string::npos) return true;
  }
}

std::vector<std::string> Hdf5Reader::children(const std::string& group) const {
  if (group != "/" && !exists(group)) throw object_error(path_, group, "no such group (is this the right file?)");
  const Hdf5Handle handle = open_object(file_->id.get(), path_, group, H5I_GROUP, "group");
  return list_children(handle.get());
}

NumericArray Hdf5Reader::numbers(const std::string& dataset) const {
  if (!exists(dataset)) throw object_error(path_, dataset, "no such dataset (is this the right file?)");
  const Hdf5Handle handle = open_object(file_->id.get(), path_, dataset, H5I_DATASET, "dataset");
  if (const auto refusal = refuse_storage(handle.get(), file_size_)) throw object_error(path_, dataset, *refusal);
  const auto layout = describe_dataset(handle.get(), dataset);
  if (!layout) throw object_error(path_, dataset, "cannot read its shape (corrupt file?)");
  Hdf5Handle type(H5Dget_type(handle.get()));
  if (!type || !(is_integer_type(type.get()) || is_float_type(type.get())))
    throw object_error(path_, dataset, fmt::format("is {}; expected numbers", type ? describe_type(type.get()) : "unreadable"));
  auto values = read_doubles(handle.get());
  if (!values) throw object_error(path_, dataset, "cannot be read (corrupt file, or over 16M values?)");
  return {std::vector<std::uint64_t>(layout->dims.begin(), layout->dims.end()), std::move(*values)};
}

std::vector<std::string> Hdf5Reader::strings(const std::string& dataset) const {
  if (!exists(dataset)) throw object_error(path_, dataset, "no such dataset (is this the right file?)");
  // refuse_storage's size accounting is for numbers: variable-length strings live in the heap.
  const Hdf5Handle handle = open_object(file_->id.get(), path_, dataset, H5I_DATASET, "dataset");
  Hdf5Handle type(H5Dget_type(handle.get())), space(H5Dget_space(handle.get()));
  if (!type || !space || H5Tget_class(type.get()) != H5T_STRING) throw object_error(path_, dataset, "is not a dataset of strings");
  const hssize_t count = H5Sget_simple_extent_npoints(space.get());
  if (count < 0 || count > (1 << 20)) throw object_error(path_, dataset, "has an unreadable number of strings");
  std::vector<std::string> result;
  if (H5Tis_variable_str(type.get()) > 0) {
    Hdf5Handle memory(H5Tcopy(H5T_C_S1));
    H5Tset_size(memory.get(), H5T_VARIABLE);
    H5Tset_cset(memory.get(), H5Tget_cset(type.get()));
    std::vector<char*> pointers(static_cast<std::size_t>(count), nullptr);
    if (count > 0 && H5Dread(handle.get(), memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()) < 0)
      throw object_error(path_, dataset, "cannot be read (corrupt file?)");
    for (char* p : pointers) result.emplace_back(p != nullptr ? p : "");
    H5Dvlen_reclaim(memory.get(), space.get(), H5P_DEFAULT, pointers.data());
    return result;
  }
  const std::size_t size = H5Tget_size(type.get());
  if (size == 0 || size > (1u << 16)) throw object_error(path_, dataset, "has strings of an unreadable size");
  std::vector<char> buffer(size * static_cast<std::size_t>(count));
  Hdf5Handle memory(H5Tcopy(H5T_C_S1));
  H5Tset_size(memory.get(), size);
  H5Tset_cset(memory.get(), H5Tget_cset(type.get()));
  H5Tset_strpad(memory.get(), H5T_STR_NULLPAD);
  if (count > 0 && H5Dread(handle.get(), memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()) < 0)
    throw object_error(path_, dataset, "cannot be read (corrupt file?)");
  for (hssize_t i = 0; i < count; ++i) {
    std::string text(buffer.data() + i * size, size);
    while (!text.empty() && text.back() == '\0') text.pop_back();
    result.push_back(std::move(text));
  }
  return result;
}

std::optional<std::string> Hdf5Reader::string_attribute(const std::string& object, const std::string& name) const {
  if (!exists(object)) throw object_error(path_, object, "no such object (is this the right file?)");
  const Hdf5Handle handle = open_any(file_->id.get(), path_, object);
  if (H5Aexists(handle.get(), name.c_str()) <= 0) return std::nullopt;
  auto value = read_string_attribute(handle.get(), name.c_str());
  if (!value) throw object_error(path_, object, fmt::format("attribute '{}' is not one string", name));
  return value;
}

namespace {

// An attribute of `object` with its type and space (handles that may be invalid where HDF5 failed);
// nothing where the object has no attribute of that name.
struct OpenAttribute {
  Hdf5Handle attribute, type, space;
};

std::optional<OpenAttribute> open_attribute(hid_t file, const std::string& path, const std::string& object,
                                            const std::string& name) {
  const Hdf5Handle handle = open_any(file, path, object);
  if (H5Aexists(handle.get(), name.c_str()) <= 0) return std::nullopt;
  Hdf5Handle attribute(H5Aopen(handle.get(), name.c_str(), H5P_DEFAULT));
  Hdf5Handle type(attribute ? H5Aget_type(attribute.get()) : H5I_INVALID_HID);
  Hdf5Handle space(attribute ? H5Aget_space(attribute.get()) : H5I_INVALID_HID);
  return OpenAttribute{std::move(attribute), std::move(type), std::move(space)};
}

}  // namespace

std::optional<double> Hdf5Reader::number_attribute(const std::string& object, const std::string& name) const {
  if (!exists(object)) throw object_error(path_, object, "no such object (is this the right file?)");
  const auto opened = open_attribute(file_->id.get(), path_, object, name);
  if (!opened) return std::nullopt;
  const auto& [attribute, type, space] = *opened;
  double value = 0;
  if (!type || !space || !(is_integer_type(type.get()) || is_float_type(type.get())) ||
      H5Sget_simple_extent_npoints(space.get()) != 1 || H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, &value) < 0)
    throw object_error(path_, object, fmt::format("attribute '{}' is not one number", name));
  return value;
}

std::optional<bool> Hdf5Reader::boolean_attribute(const std::string& object, const std::string& name) const {
  if (!exists(object)) throw object_error(path_, object, "no such object (is this the right file?)");
  const auto opened = open_attribute(file_->id.get(), path_, object, name);
  if (!opened) return std::nullopt;
  const auto& [attribute, type, space] = *opened;
  const auto failure = [&] { return object_error(path_, object, fmt::format("attribute '{}' is not one boolean (TRUE or FALSE)", name)); };
  if (!type || !space || H5Sget_simple_extent_npoints(space.get()) != 1) throw failure();
  if (is_integer_type(type.get())) {
    long long value = 0;
    if (H5Aread(attribute.get(), H5T_NATIVE_LLONG, &value) < 0) throw failure();
    return value != 0;
  }
  if (H5Tget_class(type.get()) != H5T_ENUM || H5Tget_size(type.get()) > 8) throw failure();
  Hdf5Handle memory(H5Tget_native_type(type.get(), H5T_DIR_ASCEND));
  unsigned char value[8] = {};
  char member[16] = {};
  if (!memory || H5Aread(attribute.get(), memory.get(), value) < 0 || H5Tenum_nameof(memory.get(), value, member, sizeof member) < 0)
    throw failure();
  const std::string text(member);
  if (text == "TRUE") return true;
  if (text == "FALSE") return false;
  throw failure();
}

}  // namespace wam::io
