#include "io/hdf5_util.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <H5PLpublic.h>

namespace wam::io {
namespace {

// HDF5's exit handler (H5_term_library, registered when the library starts) is turned off before
// it starts. It closes every identifier still open, and in HDF5 1.10.8 a file or dataset whose
// close failed (its writes failed: a full disk, a file-size limit) has been freed with its
// identifier kept, so that exit-time close read freed memory: SIGSEGV in H5D_close or
// H5F__close_cb after the error line. Our writers close what they complete and give up a failed
// file without closing it (DumpWriter); the OS reclaims the rest at exit.
[[maybe_unused]] const bool hdf5_exit_handler_off = [] {
  H5dont_atexit();
  return true;
}();

}  // namespace

void silence_hdf5_errors() {
  // HDF5 is built thread-safe here: its error printing is set per thread, once is enough.
  thread_local bool silenced = false;
  if (silenced) return;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  H5PLset_loading_state(0);  // never load filter plugins named by a file
  silenced = true;
}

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
  H5Tset_cset(memory_type.get(), H5Tget_cset(type.get()));  // HDF5 converts between equal character sets only
  H5Tset_strpad(memory_type.get(), H5T_STR_NULLPAD);          // NULLTERM would give the last byte to a terminator
  if (H5Aread(attribute.get(), memory_type.get(), buffer.data()) < 0) return std::nullopt;
  while (!buffer.empty() && buffer.back() == '\0') buffer.pop_back();  // the padding; a NUL inside is kept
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

namespace wam::io {
namespace {

constexpr const char* kNowhere = "/nonexistent/wam-separability-refuses-external-storage";

herr_t refuse_external_link(const char*, const char*, const char*, const char*, unsigned*, hid_t, void*) {
  return -1;  // never traverse an external link
}

bool multiply(std::uint64_t a, std::uint64_t b, std::uint64_t& out) { return !__builtin_mul_overflow(a, b, &out); }

std::string bytes_text(std::uint64_t bytes) { return std::to_string(bytes) + " bytes"; }

}  // namespace

std::uint64_t max_declared_bytes() {
  if (const char* text = std::getenv("WAM_MAX_DATASET_BYTES")) {
    char* end = nullptr;
    const unsigned long long value = std::strtoull(text, &end, 10);
    if (end != text && *end == '\0' && value > 0) return value;
  }
  return std::uint64_t{1} << 40;
}

Hdf5Handle make_safe_link_access() {
  Hdf5Handle lapl(H5Pcreate(H5P_LINK_ACCESS));
  H5Pset_elink_cb(lapl.get(), refuse_external_link, nullptr);
  return lapl;
}

Hdf5Handle make_safe_dataset_access() {
  Hdf5Handle dapl(H5Pcreate(H5P_DATASET_ACCESS));
  H5Pset_chunk_cache(dapl.get(), 0, 0, 1.0);
  H5Pset_elink_cb(dapl.get(), refuse_external_link, nullptr);
  H5Pset_efile_prefix(dapl.get(), kNowhere);
  H5Pset_virtual_prefix(dapl.get(), kNowhere);
  return dapl;
}

bool is_ieee_float_type(hid_t type) {
  if (H5Tget_class(type) != H5T_FLOAT) return false;
  const std::size_t size = H5Tget_size(type);
  std::size_t sign = 0, exponent_position = 0, exponent_size = 0, mantissa_position = 0, mantissa_size = 0;
  if (H5Tget_fields(type, &sign, &exponent_position, &exponent_size, &mantissa_position, &mantissa_size) < 0)
    return false;
  const H5T_order_t order = H5Tget_order(type);
  if (order != H5T_ORDER_LE && order != H5T_ORDER_BE) return false;
  if (H5Tget_offset(type) != 0 || H5Tget_precision(type) != 8 * size || H5Tget_norm(type) != H5T_NORM_IMPLIED)
    return false;
  struct Ieee { std::size_t size, sign, exponent_position, exponent_size, mantissa_size, bias; };
  for (const Ieee ieee : {Ieee{2, 15, 10, 5, 10, 15}, Ieee{4, 31, 23, 8, 23, 127}, Ieee{8, 63, 52, 11, 52, 1023}})
    if (size == ieee.size && sign == ieee.sign && exponent_position == ieee.exponent_position &&
        exponent_size == ieee.exponent_size && mantissa_position == 0 && mantissa_size == ieee.mantissa_size &&
        H5Tget_ebias(type) == ieee.bias)
      return true;
  return false;
}

std::optional<std::string> refuse_storage(hid_t dataset, std::uint64_t file_size) {
  Hdf5Handle plist(H5Dget_create_plist(dataset));
  Hdf5Handle space(H5Dget_space(dataset));
  Hdf5Handle type(H5Dget_type(dataset));
  if (!plist || !space || !type) return "cannot read the dataset's storage description (corrupt file?)";
  if (H5Pget_external_count(plist.get()) != 0)
    return "stores its values in external raw-data files; external storage is refused, store the values in the dump";
  const H5D_layout_t layout = H5Pget_layout(plist.get());
  if (layout == H5D_VIRTUAL) return "is a virtual dataset (it maps other files); store the values in the dump";
  if (layout != H5D_CONTIGUOUS && layout != H5D_CHUNKED && layout != H5D_COMPACT)
    return "has an unknown storage layout (corrupt file?)";
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 32) return "has an unreadable or unsupported dataspace rank (corrupt file?)";
  std::vector<hsize_t> dims(rank), max_dims(rank);
  if (H5Sget_simple_extent_dims(space.get(), dims.data(), max_dims.data()) < 0) return "cannot read the dataspace";
  const std::size_t element = H5Tget_size(type.get());
  if (element == 0) return "has an element type of size 0 (corrupt file?)";
  std::uint64_t declared = element;
  for (hsize_t d : dims)
    if (!multiply(declared, d, declared)) declared = UINT64_MAX;
  if (declared > max_declared_bytes())
    return "declares " + bytes_text(declared) + " of values, more than the cap of " + bytes_text(max_declared_bytes()) +
           " (WAM_MAX_DATASET_BYTES)";
  const int filters = H5Pget_nfilters(plist.get());
  if (filters < 0 || filters > 32) return "has an unreadable filter pipeline (corrupt file?)";
  for (int i = 0; i < filters; ++i) {
    unsigned flags = 0, config = 0;
    std::size_t n_values = 0;
    const H5Z_filter_t filter = H5Pget_filter2(plist.get(), i, &flags, &n_values, nullptr, 0, nullptr, &config);
    if (filter < 0 || H5Zfilter_avail(filter) <= 0)
      return "uses HDF5 filter " + std::to_string(filter) + ", which is not built in (filter plugins are not loaded)";
  }
  const hsize_t stored = H5Dget_storage_size(dataset);
  if (layout == H5D_CONTIGUOUS) {
    if (declared > 0 && stored != declared)
      return "declares " + bytes_text(declared) + " of values but stores " + bytes_text(stored) +
             " (unwritten, truncated or corrupt dataset)";
    const haddr_t offset = H5Dget_offset(dataset);
    if (declared > 0 && (offset == HADDR_UNDEF || offset > file_size || declared > file_size - offset))
      return "values lie beyond the end of the file (" + bytes_text(file_size) + "); the file is truncated or corrupt";
  }
  if (layout != H5D_CHUNKED) return std::nullopt;
  std::vector<hsize_t> chunk(rank);
  const int chunk_rank = H5Pget_chunk(plist.get(), rank, chunk.data());
  if (chunk_rank != rank)
    return "has chunks of rank " + std::to_string(chunk_rank) + " for a dataspace of rank " + std::to_string(rank) +
           " (corrupt file?)";
  std::uint64_t chunk_bytes = element, expected_chunks = 1;
  for (int i = 0; i < rank; ++i) {
    const bool extendible = max_dims[i] == H5S_UNLIMITED || max_dims[i] > dims[i];
    const hsize_t limit = extendible ? (max_dims[i] == H5S_UNLIMITED ? UINT32_MAX : max_dims[i]) : std::max<hsize_t>(dims[i], 1);
    if (chunk[i] < 1 || chunk[i] > limit)
      return "has chunk dimension " + std::to_string(i) + " = " + std::to_string(chunk[i]) + ", expected 1 to " +
             std::to_string(limit) + " (corrupt file?)";
    if (!multiply(chunk_bytes, chunk[i], chunk_bytes)) chunk_bytes = UINT64_MAX;
    if (!multiply(expected_chunks, (dims[i] + chunk[i] - 1) / chunk[i], expected_chunks)) expected_chunks = UINT64_MAX;
  }
  if (chunk_bytes >= (std::uint64_t{1} << 32)) return "has chunks of " + bytes_text(chunk_bytes) + ", more than HDF5's 4 GiB limit";
  if (declared == 0) return std::nullopt;
  hsize_t allocated = 0;
  if (H5Dget_num_chunks(dataset, space.get(), &allocated) < 0) return "cannot read the chunk index (corrupt file?)";
  if (allocated != expected_chunks)
    return "stores " + std::to_string(allocated) + " of its " + std::to_string(expected_chunks) +
           " chunks (unwritten, truncated or corrupt dataset)";
  if (filters == 0 && stored < declared)
    return "declares " + bytes_text(declared) + " of values but stores " + bytes_text(stored) + " (corrupt dataset)";
  if (stored > file_size) return "stores more bytes than the file holds; the file is truncated or corrupt";
  return std::nullopt;
}

std::optional<std::vector<hsize_t>> find_unindexed_chunk(hid_t dataset) {
  Hdf5Handle plist(H5Dget_create_plist(dataset));
  Hdf5Handle space(H5Dget_space(dataset));
  if (!plist || !space || H5Pget_layout(plist.get()) != H5D_CHUNKED) return std::nullopt;
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank <= 0 || rank > 32) return std::nullopt;
  std::vector<hsize_t> dims(rank), chunk(rank), offset(rank, 0);
  if (H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0 || H5Pget_chunk(plist.get(), rank, chunk.data()) != rank)
    return std::vector<hsize_t>(rank, 0);
  for (int i = 0; i < rank; ++i)
    if (dims[i] == 0) return std::nullopt;  // no values, no chunks
    else if (chunk[i] == 0) return std::vector<hsize_t>(rank, 0);
  while (true) {  // every cell of the grid, last dimension fastest
    hsize_t bytes = 0;
    if (H5Dget_chunk_storage_size(dataset, offset.data(), &bytes) < 0 || bytes == 0) return offset;
    int i = rank - 1;
    for (; i >= 0; --i) {
      offset[i] += chunk[i];
      if (offset[i] < dims[i]) break;
      offset[i] = 0;
    }
    if (i < 0) return std::nullopt;
  }
}

}  // namespace wam::io
