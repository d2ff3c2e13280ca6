#include "io/hdf5_util.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>

namespace wam::io {

void silence_hdf5_errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

bool link_exists(hid_t location, const std::string& name) {
  return H5Lexists(location, name.c_str(), H5P_DEFAULT) > 0;
}

std::optional<std::string> read_string_attribute(hid_t object, const char* name) {
  if (H5Aexists(object, name) <= 0) return std::nullopt;
  Hdf5Handle attribute(H5Aopen(object, name, H5P_DEFAULT));
  if (!attribute) return std::nullopt;
  Hdf5Handle type(H5Aget_type(attribute.get()));
  if (!type || H5Tget_class(type.get()) != H5T_STRING) return std::nullopt;
  Hdf5Handle space(H5Aget_space(attribute.get()));
  if (!space || H5Sget_simple_extent_npoints(space.get()) != 1) return std::nullopt;
  if (H5Tis_variable_str(type.get()) > 0) {
    Hdf5Handle memory_type(H5Tcopy(H5T_C_S1));
    H5Tset_size(memory_type.get(), H5T_VARIABLE);
    H5Tset_cset(memory_type.get(), H5Tget_cset(type.get()));
    char* value = nullptr;
    if (H5Aread(attribute.get(), memory_type.get(), &value) < 0 || value == nullptr) return std::nullopt;
    std::string result(value);
    H5free_memory(value);
    return result;
  }
  const std::size_t size = H5Tget_size(type.get());
  if (size == 0 || size > (1u << 20)) return std::nullopt;
  std::string buffer(size, '\0');
  Hdf5Handle memory_type(H5Tcopy(H5T_C_S1));
  H5Tset_size(memory_type.get(), size);
  if (H5Aread(attribute.get(), memory_type.get(), buffer.data()) < 0) return std::nullopt;
  buffer.resize(std::strlen(buffer.c_str()));
  return buffer;
}

std::optional<std::int64_t> read_integer_attribute(hid_t object, const char* name) {
  if (H5Aexists(object, name) <= 0) return std::nullopt;
  Hdf5Handle attribute(H5Aopen(object, name, H5P_DEFAULT));
  if (!attribute) return std::nullopt;
  Hdf5Handle type(H5Aget_type(attribute.get()));
  Hdf5Handle space(H5Aget_space(attribute.get()));
  if (!type || !space || !is_integer_type(type.get()) || H5Sget_simple_extent_npoints(space.get()) != 1)
    return std::nullopt;
  std::int64_t value = 0;
  if (H5Aread(attribute.get(), H5T_NATIVE_INT64, &value) < 0) return std::nullopt;
  return value;
}

bool is_float_type(hid_t type) { return H5Tget_class(type) == H5T_FLOAT; }
bool is_integer_type(hid_t type) { return H5Tget_class(type) == H5T_INTEGER; }

std::string describe_type(hid_t type) {
  const std::size_t size = H5Tget_size(type);
  switch (H5Tget_class(type)) {
    case H5T_FLOAT: return "float" + std::to_string(8 * size);
    case H5T_INTEGER: return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + std::to_string(8 * size);
    case H5T_STRING: return "string";
    case H5T_COMPOUND: return "compound";
    case H5T_ENUM: return "enum";
    case H5T_ARRAY: return "array";
    case H5T_OPAQUE: return "opaque";
    case H5T_BITFIELD: return "bitfield";
    case H5T_REFERENCE: return "reference";
    case H5T_VLEN: return "variable-length";
    default: return "unknown type";
  }
}

std::optional<DatasetLayout> describe_dataset(hid_t dataset, const std::string& path) {
  DatasetLayout layout;
  layout.path = path;
  Hdf5Handle space(H5Dget_space(dataset));
  Hdf5Handle type(H5Dget_type(dataset));
  Hdf5Handle plist(H5Dget_create_plist(dataset));
  if (!space || !type || !plist) return std::nullopt;
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 32) return std::nullopt;
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  layout.dims.assign(dims.begin(), dims.end());
  layout.dtype = describe_type(type.get());
  if (H5Pget_layout(plist.get()) == H5D_CHUNKED) {
    std::vector<hsize_t> chunk(rank);
    if (H5Pget_chunk(plist.get(), rank, chunk.data()) == rank) layout.chunk.assign(chunk.begin(), chunk.end());
  }
  const int n_filters = H5Pget_nfilters(plist.get());
  for (int i = 0; i < n_filters && i < 32; ++i) {
    unsigned flags = 0;
    std::size_t n_values = 0;
    char name[64] = {0};
    unsigned config = 0;
    const H5Z_filter_t filter = H5Pget_filter2(plist.get(), i, &flags, &n_values, nullptr, sizeof name, name, &config);
    switch (filter) {
      case H5Z_FILTER_DEFLATE: layout.filters.push_back("gzip"); break;
      case H5Z_FILTER_SHUFFLE: layout.filters.push_back("shuffle"); break;
      case H5Z_FILTER_FLETCHER32: layout.filters.push_back("fletcher32"); break;
      case H5Z_FILTER_SZIP: layout.filters.push_back("szip"); break;
      case H5Z_FILTER_NBIT: layout.filters.push_back("nbit"); break;
      case H5Z_FILTER_SCALEOFFSET: layout.filters.push_back("scaleoffset"); break;
      default: layout.filters.push_back("filter " + std::to_string(filter)); break;
    }
  }
  layout.storage_bytes = H5Dget_storage_size(dataset);
  return layout;
}

namespace {
template <typename T>
std::optional<std::vector<T>> read_all(hid_t dataset, hid_t memory_type, bool (*accept)(hid_t)) {
  Hdf5Handle type(H5Dget_type(dataset));
  Hdf5Handle space(H5Dget_space(dataset));
  if (!type || !space || !accept(type.get())) return std::nullopt;
  const hssize_t count = H5Sget_simple_extent_npoints(space.get());
  if (count < 0 || count > (1 << 24)) return std::nullopt;
  std::vector<T> values(static_cast<std::size_t>(count));
  if (count > 0 && H5Dread(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
    return std::nullopt;
  return values;
}
bool accept_integer(hid_t type) { return is_integer_type(type); }
bool accept_number(hid_t type) { return is_integer_type(type) || is_float_type(type); }
}  // namespace

std::optional<std::vector<std::int64_t>> read_integers(hid_t dataset) {
  return read_all<std::int64_t>(dataset, H5T_NATIVE_INT64, accept_integer);
}

std::optional<std::vector<double>> read_doubles(hid_t dataset) {
  return read_all<double>(dataset, H5T_NATIVE_DOUBLE, accept_number);
}

namespace {
herr_t collect_name(hid_t, const char* name, const H5L_info_t*, void* data) {
  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
  return 0;
}
}  // namespace

std::vector<std::string> list_children(hid_t group) {
  std::vector<std::string> children;
  hsize_t index = 0;
  H5Literate(group, H5_INDEX_NAME, H5_ITER_INC, &index, collect_name, &children);
  std::sort(children.begin(), children.end(), natural_less);
  return children;
}

bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t i_end = i, j_end = j;
      while (i_end < a.size() && std::isdigit(static_cast<unsigned char>(a[i_end]))) ++i_end;
      while (j_end < b.size() && std::isdigit(static_cast<unsigned char>(b[j_end]))) ++j_end;
      const std::string da = a.substr(i, i_end - i), db = b.substr(j, j_end - j);
      const std::string ta = da.substr(std::min(da.find_first_not_of('0'), da.size()));
      const std::string tb = db.substr(std::min(db.find_first_not_of('0'), db.size()));
      if (ta.size() != tb.size()) return ta.size() < tb.size();
      if (ta != tb) return ta < tb;
      i = i_end;
      j = j_end;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

Hdf5Handle make_float16_type() {
  Hdf5Handle type(H5Tcopy(H5T_IEEE_F32LE));
  H5Tset_fields(type.get(), 15, 10, 5, 0, 10);
  H5Tset_size(type.get(), 2);
  H5Tset_ebias(type.get(), 15);
  return type;
}

}  // namespace wam::io
