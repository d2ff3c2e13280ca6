// DumpSet::layout_warnings: the layouts data/FORMAT.md advises against ("Chunking and
// compression", "Checksummed metadata"), found from the HDF5 metadata of a validated dump.
#include "io/layout_advice.hpp"

#include <algorithm>
#include <cstdlib>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <map>

#include "io/dump_state.hpp"
#include "io/printable_text.hpp"

namespace wam::io {

std::uint64_t gzip_warning_bytes() {
  if (const char* text = std::getenv("WAM_GZIP_WARNING_BYTES")) {
    char* end = nullptr;
    const unsigned long long value = std::strtoull(text, &end, 10);
    if (end != text && *end == '\0' && value > 0) return value;
  }
  return static_cast<std::uint64_t>(kGzipReadBytesPerSecond);  // one second of decoding
}

namespace {

std::uint64_t ceil_div(std::uint64_t a, std::uint64_t b) { return (a + b - 1) / b; }

std::uint64_t element_bytes(const std::string& dtype) {
  return dtype == "float16" ? 2 : dtype == "float64" ? 8 : 4;
}

std::uint64_t value_bytes(const DatasetLayout& layout) {
  std::uint64_t bytes = element_bytes(layout.dtype);
  for (auto dim : layout.dims) bytes *= dim;
  return bytes;
}

bool has_filter(const DatasetLayout& layout, const std::string& name) {
  return std::find(layout.filters.begin(), layout.filters.end(), name) != layout.filters.end();
}

// h5repack keeps the file format of FORMAT.md ("Checksummed metadata") with --low=2 --high=2 (v110).
std::string repack_command(const std::string& path, const std::string& options) {
  const std::string stem = path.ends_with(".h5") ? path.substr(0, path.size() - 3) : path;
  return fmt::format("h5repack --low=2 --high=2 {} {} {}", options, shell_word(path), shell_word(stem + "_repacked.h5"));
}

std::string and_more(std::size_t more, const char* what) {
  return more == 0 ? "" : fmt::format(" (and {} more {})", more, what);
}

struct ActivationDataset {
  DatasetLayout layout;
  bool rows = false;  // [N, L, T, R, D] rather than [N, L, T, D]
};

std::vector<ActivationDataset> activation_datasets(const DumpSet::State& state, std::size_t file_index) {
  std::vector<ActivationDataset> datasets;
  for (std::size_t i = 0; i < state.entries.size(); ++i) {
    const auto& entry = state.entries[i];
    if (entry.file_index != file_index) continue;
    datasets.push_back({entry.pos, false});
    datasets.push_back({entry.neg, false});
    const auto& open = state.datasets[i];
    for (const auto& [handle, name] : {std::pair{&open.pos_rows, "/pos_rows"}, std::pair{&open.neg_rows, "/neg_rows"}})
      if (*handle)
        if (auto layout = describe_dataset(handle->get(), entry.group_path + name)) datasets.push_back({*layout, true});
  }
  return datasets;
}

// The chunk FORMAT.md advises: one chunk per read the analyses make, (N, 1, 1, D) for a
// (layer, timestep) slab of pos / neg, (1, 1, 1, R, D) for one sample's rows at one (layer, timestep).
std::vector<std::uint64_t> advised_chunk(const ActivationDataset& dataset) {
  const auto& dims = dataset.layout.dims;
  if (dataset.rows) return {1, 1, 1, dims[3], dims[4]};
  return {dims[0], 1, 1, dims[3]};
}

struct ChunkCost {
  std::uint64_t chunks_per_read = 1;  // chunks one read touches
  std::uint64_t slabs_per_chunk = 1;  // (layer, timestep) slabs decoded with each chunk when filtered
};

// Contiguous storage is left alone: FORMAT.md advises chunking, but warns only about chunk shapes.
std::optional<ChunkCost> chunk_cost(const ActivationDataset& dataset) {
  const auto& layout = dataset.layout;
  if (layout.chunk.size() != layout.dims.size() || layout.dims.size() != (dataset.rows ? 5u : 4u)) return std::nullopt;
  const auto& c = layout.chunk;
  const auto& d = layout.dims;
  ChunkCost cost;
  cost.chunks_per_read = dataset.rows ? ceil_div(d[3], c[3]) * ceil_div(d[4], c[4]) : ceil_div(d[0], c[0]) * ceil_div(d[3], c[3]);
  // Without filters HDF5 reads the selected part of a chunk only; a filtered chunk (fletcher32
  // included: the checksum covers the whole chunk) is read and decoded whole.
  if (!layout.filters.empty()) cost.slabs_per_chunk = c[1] * c[2];
  if (cost.chunks_per_read == 1 && cost.slabs_per_chunk == 1) return std::nullopt;
  return cost;
}

std::optional<std::string> chunk_warning(const std::string& path, const std::vector<ActivationDataset>& datasets) {
  const ActivationDataset* first = nullptr;
  ChunkCost first_cost;
  std::size_t count = 0;
  std::map<std::string, std::vector<std::string>> objects_by_chunk;  // h5repack's CHUNK= text -> objects
  for (const auto& dataset : datasets) {
    const auto cost = chunk_cost(dataset);
    if (!cost) continue;
    if (!first) first = &dataset, first_cost = *cost;
    ++count;
    objects_by_chunk[fmt::format("{}", fmt::join(advised_chunk(dataset), "x"))].push_back(dataset.layout.path);
  }
  if (!first) return std::nullopt;
  const auto& layout = first->layout;
  std::string cost;
  if (first_cost.chunks_per_read > 1) {
    const bool per_sample = !first->rows && layout.chunk[0] == 1 && layout.dims[0] > 1;
    cost = fmt::format("{} read touches {} chunks{}", first->rows ? "one sample's rows at a (layer, timestep)" : "a (layer, timestep) slab",
                       first_cost.chunks_per_read, per_sample ? " (one per sample)" : "");
  }
  if (first_cost.slabs_per_chunk > 1)
    cost += fmt::format("{}each chunk holds {} (layer, timestep) slabs, which its filters ({}) make every read decode whole",
                        cost.empty() ? "" : " and ", first_cost.slabs_per_chunk, fmt::join(layout.filters, "+"));
  std::vector<std::string> options;
  for (const auto& [chunk, objects] : objects_by_chunk) options.push_back("-l " + shell_word(fmt::format("{}:CHUNK={}", fmt::join(objects, ","), chunk)));
  return fmt::format("{}: {}{}: chunks [{}] of [{}]: {}; FORMAT.md advises one chunk per read: chunks ({}); fix: {}", path,
                     layout.path, and_more(count - 1, "datasets"), fmt::join(layout.chunk, ","), fmt::join(layout.dims, ","), cost,
                     fmt::join(advised_chunk(*first), ", "), repack_command(path, fmt::format("{}", fmt::join(options, " "))));
}

std::optional<std::string> gzip_warning(const std::string& path, const std::vector<ActivationDataset>& datasets) {
  const DatasetLayout* first = nullptr;
  std::size_t count = 0;
  std::uint64_t values = 0, stored = 0;
  for (const auto& dataset : datasets) {
    if (!has_filter(dataset.layout, "gzip")) continue;
    if (!first) first = &dataset.layout;
    ++count;
    values += value_bytes(dataset.layout);
    stored += dataset.layout.storage_bytes;
  }
  if (!first || values < gzip_warning_bytes()) return std::nullopt;
  // The rates are of values delivered (SPEC.md, measured here): the decoded size is what a read pays for.
  return fmt::format(
      "{}: {}{}: gzip (deflate) on {:.3g} GB of values ({:.3g} GB stored): a full sweep, reading each value once, "
      "takes ~{:.3g} s decoding at ~{:g} GB/s (HDF5 deflate + shuffle on these machines, FORMAT.md) against ~{:.3g} s "
      "uncompressed at ~{:g} GB/s; fix (no filter but the fletcher32 checksum): {}",
      path, first->path, and_more(count - 1, "datasets"), values / 1e9, stored / 1e9, values / kGzipReadBytesPerSecond,
      kGzipReadBytesPerSecond / 1e9, values / kUncompressedReadBytesPerSecond, kUncompressedReadBytesPerSecond / 1e9,
      repack_command(path, "-f NONE -f FLET"));
}

herr_t collect_variable_string(hid_t object, const char* name, const H5A_info_t*, void* data) {
  Hdf5Handle attribute(H5Aopen(object, name, H5P_DEFAULT));
  Hdf5Handle type(attribute ? H5Aget_type(attribute.get()) : H5I_INVALID_HID);
  if (type && H5Tget_class(type.get()) == H5T_STRING && H5Tis_variable_str(type.get()) > 0)
    static_cast<std::vector<std::string>*>(data)->push_back(fmt::format("'{}'", name));
  return 0;
}

// The objects the reader opens: the root, its axes, the perturbation and task groups and their datasets.
std::vector<std::string> object_paths(const DumpSet::State& state, std::size_t file_index) {
  std::vector<std::string> paths = {"/", "/layers", "/timesteps", "/perturbations"};
  std::string last_perturbation;
  for (const auto& entry : state.entries) {
    if (entry.file_index != file_index) continue;
    if (entry.perturbation != last_perturbation) paths.push_back("/perturbations/" + entry.perturbation);
    last_perturbation = entry.perturbation;
    paths.push_back(entry.group_path);
    for (const char* name : {names::pos, names::neg, names::pairs, names::pos_rows, names::neg_rows, names::pos_success, names::neg_success})
      if (link_exists(state.file_handles[file_index].get(), entry.group_path + "/" + name)) paths.push_back(entry.group_path + "/" + name);
  }
  return paths;
}

std::optional<std::string> variable_string_warning(const DumpSet::State& state, std::size_t file_index) {
  const hid_t file = state.file_handles[file_index].get();
  const Hdf5Handle link_access = make_safe_link_access();
  std::string first_object;
  std::vector<std::string> first_names;
  std::size_t more_attributes = 0, more_objects = 0;
  for (const auto& path : object_paths(state, file_index)) {
    Hdf5Handle object(H5Oopen(file, path.c_str(), link_access.get()));
    if (!object) continue;
    std::vector<std::string> names;
    hsize_t position = 0;
    H5Aiterate2(object.get(), H5_INDEX_NAME, H5_ITER_INC, &position, collect_variable_string, &names);
    if (names.empty()) continue;
    if (first_object.empty()) first_object = path, first_names = names;
    else more_attributes += names.size(), ++more_objects;
  }
  if (first_object.empty()) return std::nullopt;
  const std::string more = more_objects == 0 ? ""
      : fmt::format(" (and {} more on {} other object{})", more_attributes, more_objects, more_objects == 1 ? "" : "s");
  return fmt::format("{}: {}: attribute{} {} {} variable-length string{}{}: they live in the global heap, outside every "
                     "checksum, where one damaged byte silently changes them or crashes HDF5 1.10; FORMAT.md advises "
                     "fixed-length strings (numpy.bytes_ in h5py)",
                     state.files[file_index].path, first_object, first_names.size() == 1 ? "" : "s", fmt::join(first_names, ", "),
                     first_names.size() == 1 ? "is a" : "are", first_names.size() == 1 ? "" : "s", more);
}

}  // namespace

std::vector<std::string> DumpSet::layout_warnings() const {
  std::vector<std::string> warnings;
  for (std::size_t f = 0; f < state_->files.size(); ++f) {
    const auto& path = state_->files[f].path;
    const auto datasets = activation_datasets(*state_, f);
    for (auto warning : {chunk_warning(path, datasets), gzip_warning(path, datasets), variable_string_warning(*state_, f)})
      if (warning) warnings.push_back(printable(*warning));
  }
  return warnings;
}

}  // namespace wam::io
