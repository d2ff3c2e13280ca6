#include "io/dump_writer.hpp"

#include <fmt/format.h>
#include <map>

#include "io/atomic_output.hpp"
#include "wamsep/error.hpp"
#include "io/hdf5_util.hpp"
#include "io/hdf5_write.hpp"

namespace wam::io {

struct TaskDatasets {
  Hdf5Handle group, pos, neg, pos_rows, neg_rows;
  std::int64_t n_pos = 0, n_neg = 0, dim = 0, rows = 0;
  // The first close that failed, of any task: closing a dataset writes its cached chunks, and on a
  // full disk it is that write which fails, told only by the close's result.
  std::string* close_failure = nullptr;
  std::string group_path;  // for the message

  TaskDatasets() = default;
  TaskDatasets(TaskDatasets&&) = default;
  // Closed in the order the members' own destructors would close them (the reverse of their
  // declaration), so that the chunks are allocated, and the dumps' bytes laid out, as always.
  ~TaskDatasets() {
    for (auto [handle, name] : {std::pair<Hdf5Handle*, const char*>{&neg_rows, "neg_rows"}, {&pos_rows, "pos_rows"}, {&neg, "neg"},
                                {&pos, "pos"}, {&group, ""}}) {
      if (!*handle) continue;
      const hid_t id = handle->release();
      if (H5Idec_ref(id) < 0 && close_failure && close_failure->empty()) *close_failure = group_path + (*name ? "/" : "") + name;
    }
  }
};

struct DumpWriter::State {
  std::string path;
  AtomicOutput output;
  DumpWriterOptions options;
  Hdf5Handle file;
  Hdf5Handle file_type;
  std::map<std::string, TaskDatasets> tasks;  // key "perturbation/task"
  std::int64_t layers = 0, timesteps = 0;

  explicit State(const std::string& final_path) : path(final_path), output(final_path) {}
  ~State() {
    if (file) abandon();  // not committed: a write failed (or the writer was dropped) with the file open
  }
  State(const State&) = delete;
  State& operator=(const State&) = delete;

  // After a failed write the file is given up without closing its objects: closing a dataset
  // whose cached chunks cannot be written fails, and HDF5 1.10.8 then frees the dataset but keeps
  // its ID, which H5_term_library closes again at exit (SIGSEGV in H5D_close). Left open, they
  // are closed once at exit, where the failing flush is only an error; the temporary is unlinked.
  void abandon() {
    for (auto& [name, datasets] : tasks)
      for (Hdf5Handle* handle : {&datasets.pos_rows, &datasets.neg_rows, &datasets.pos, &datasets.neg, &datasets.group})
        handle->release();
    tasks.clear();
    file.release();
  }

  TaskDatasets& task(const std::string& perturbation, const std::string& task_name) {
    auto it = tasks.find(perturbation + "/" + task_name);
    if (it == tasks.end())
      throw InputError(fmt::format("{}: /perturbations/{}/{}: task was not added", path, perturbation, task_name));
    return it->second;
  }

  hid_t object(const std::string& name) {
    if (name.empty()) return file.get();
    return task(name.substr(0, name.find('/')), name.substr(name.find('/') + 1)).group.get();
  }

  Hdf5Handle create_array(hid_t group, const std::string& object, const std::vector<hsize_t>& dims,
                          const std::vector<hsize_t>& chunk) {
    Hdf5Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
    Hdf5Handle plist(H5Pcreate(H5P_DATASET_CREATE));
    H5Pset_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data());
    if (options.fletcher32) H5Pset_fletcher32(plist.get());
    if (options.gzip) {
      H5Pset_shuffle(plist.get());
      H5Pset_deflate(plist.get(), 4);
    }
    // No H5Pset_fill_time(H5D_FILL_TIME_NEVER): with HDF5 1.10's single-chunk index (a dataset that
    // is one chunk, e.g. a pooled set with one layer and one timestep), libhdf5 1.10.8 then drops a
    // chunk larger than its chunk cache (1 MiB) without an error. The default never writes fill
    // values either, as no fill value is set.
    H5Pset_obj_track_times(plist.get(), 0);  // no timestamps: the same dump gives the same bytes
    const std::string name = object.substr(object.rfind('/') + 1);
    Hdf5Handle dataset(H5Dcreate2(group, name.c_str(), file_type.get(), space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT));
    check_hdf5(dataset.get(), path, object, "creating dataset");
    return dataset;
  }

  void write_slab(hid_t dataset, const std::string& object, const std::vector<hsize_t>& start,
                  const std::vector<hsize_t>& count, const float* values) {
    Hdf5Handle file_space(H5Dget_space(dataset));
    hsize_t elements = 1;
    for (auto c : count) elements *= c;
    Hdf5Handle memory_space(H5Screate_simple(1, &elements, nullptr));
    check_hdf5(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
               path, object, "selecting");
    check_hdf5(H5Dwrite(dataset, H5T_NATIVE_FLOAT, memory_space.get(), file_space.get(), H5P_DEFAULT, values), path,
               object, "writing");
  }
};

DumpWriter::DumpWriter(const std::string& path, const std::string& model, const std::string& module,
                       const std::vector<int>& layers, const std::vector<double>& timesteps,
                       const DumpWriterOptions& options)
    : state_(std::make_unique<State>(path)) {
  silence_hdf5_errors();
  state_->options = options;
  if (options.dtype == "float16") state_->file_type = make_float16_type();
  else if (options.dtype == "float32") state_->file_type = Hdf5Handle(H5Tcopy(H5T_IEEE_F32LE));
  else if (options.dtype == "float64") state_->file_type = Hdf5Handle(H5Tcopy(H5T_IEEE_F64LE));
  else
    throw ParameterError(Parameter::dump_dtype,
                         fmt::format("'{}' is not supported; expected float16, float32 or float64", options.dtype));
  // HDF5 1.10's file format: superblock, object headers and chunk indexes carry checksums, so
  // damaged metadata is an error instead of changed names or numbers (data/FORMAT.md). With
  // fixed-length strings and compact small datasets, nothing lives outside a checksummed header
  // but the fletcher32-checked chunks.
  state_->file = Hdf5Handle(H5Fcreate(state_->output.temporary_path().c_str(), H5F_ACC_TRUNC, make_untimed_file_create().get(),
                                      make_checksummed_file_access().get()));
  check_hdf5(state_->file.get(), path, "/", "creating file");
  const Hdf5Target root{state_->file.get(), path};
  write_integer_attribute(root, names::format_version, kFormatVersion);
  write_fixed_string_attribute(root, names::model, model);
  write_fixed_string_attribute(root, names::module, module);
  std::vector<std::int64_t> layer_values(layers.begin(), layers.end());
  write_dataset(root, names::layers, {layers.size()}, layer_values.data(), DatasetStorage::dump_metadata);
  write_dataset(root, names::timesteps, {timesteps.size()}, timesteps.data(), DatasetStorage::dump_metadata);
  state_->layers = static_cast<std::int64_t>(layers.size());
  state_->timesteps = static_cast<std::int64_t>(timesteps.size());
}

DumpWriter::~DumpWriter() = default;

void DumpWriter::add_task(const std::string& perturbation, const std::string& task, std::int64_t n_pos,
                          std::int64_t n_neg, std::int64_t dim, std::int64_t rows_per_sample) {
  auto& s = *state_;
  const std::string group_path = fmt::format("/perturbations/{}/{}", perturbation, task);
  TaskDatasets datasets;
  datasets.group_path = group_path;
  datasets.group = create_group({s.file.get(), s.path}, group_path);
  datasets.n_pos = n_pos;
  datasets.n_neg = n_neg;
  datasets.dim = dim;
  datasets.rows = rows_per_sample;
  const auto L = static_cast<hsize_t>(s.layers), T = static_cast<hsize_t>(s.timesteps), D = static_cast<hsize_t>(dim);
  // One chunk per (layer, timestep) slab: reading a slab touches exactly one chunk.
  datasets.pos = s.create_array(datasets.group.get(), group_path + "/pos", {hsize_t(n_pos), L, T, D}, {hsize_t(n_pos), 1, 1, D});
  datasets.neg = s.create_array(datasets.group.get(), group_path + "/neg", {hsize_t(n_neg), L, T, D}, {hsize_t(n_neg), 1, 1, D});
  if (rows_per_sample > 0) {
    const auto R = static_cast<hsize_t>(rows_per_sample);
    datasets.pos_rows = s.create_array(datasets.group.get(), group_path + "/pos_rows", {hsize_t(n_pos), L, T, R, D}, {1, 1, 1, R, D});
    datasets.neg_rows = s.create_array(datasets.group.get(), group_path + "/neg_rows", {hsize_t(n_neg), L, T, R, D}, {1, 1, 1, R, D});
  }
  s.tasks.emplace(perturbation + "/" + task, std::move(datasets));
}

void DumpWriter::write_pooled(const std::string& perturbation, const std::string& task, Side side, int layer_position,
                              int timestep_position, const float* values) {
  auto& t = state_->task(perturbation, task);
  const auto n = static_cast<hsize_t>(side == Side::pos ? t.n_pos : t.n_neg);
  state_->write_slab(side == Side::pos ? t.pos.get() : t.neg.get(),
                     fmt::format("/perturbations/{}/{}/{}", perturbation, task, side_name(side)),
                     {0, hsize_t(layer_position), hsize_t(timestep_position), 0}, {n, 1, 1, hsize_t(t.dim)}, values);
}

void DumpWriter::write_rows(const std::string& perturbation, const std::string& task, Side side, std::int64_t sample,
                            int layer_position, int timestep_position, const float* values) {
  auto& t = state_->task(perturbation, task);
  state_->write_slab(side == Side::pos ? t.pos_rows.get() : t.neg_rows.get(),
                     fmt::format("/perturbations/{}/{}/{}_rows", perturbation, task, side_name(side)),
                     {hsize_t(sample), hsize_t(layer_position), hsize_t(timestep_position), 0, 0},
                     {1, 1, 1, hsize_t(t.rows), hsize_t(t.dim)}, values);
}

void DumpWriter::write_pairs(const std::string& perturbation, const std::string& task,
                             const std::vector<std::pair<std::int64_t, std::int64_t>>& pairs) {
  std::vector<std::int64_t> flat;
  for (auto [p, n] : pairs) flat.push_back(p), flat.push_back(n);
  write_dataset({state_->task(perturbation, task).group.get(), state_->path}, names::pairs, {pairs.size(), 2}, flat.data(),
                DatasetStorage::dump_metadata);
}

void DumpWriter::write_success(const std::string& perturbation, const std::string& task, Side side,
                               const std::vector<std::uint8_t>& flags) {
  std::vector<std::int64_t> values(flags.begin(), flags.end());
  write_dataset({state_->task(perturbation, task).group.get(), state_->path},
                side == Side::pos ? names::pos_success : names::neg_success, {flags.size()}, values.data(), DatasetStorage::dump_metadata);
}

void DumpWriter::set_attribute(const std::string& object, const std::string& name, const std::string& value) {
  write_fixed_string_attribute({state_->object(object), state_->path}, name, value);
}
void DumpWriter::set_attribute(const std::string& object, const std::string& name, std::int64_t value) {
  write_integer_attribute({state_->object(object), state_->path}, name, value);
}
void DumpWriter::set_attribute(const std::string& object, const std::string& name, const std::vector<double>& values,
                               const std::vector<std::uint64_t>& shape) {
  write_doubles_attribute({state_->object(object), state_->path}, name, values, shape);
}

void DumpWriter::commit() {
  auto& s = *state_;
  // The datasets are closed first (writing their cached chunks), as always: flushing first would
  // change the order of allocation, and so the bytes of every dump. Each close is checked
  // (TaskDatasets::close_failure). A close that fails leaves a freed dataset behind its ID; nothing
  // touches it again (HDF5's exit handler is off).
  std::string failed;
  for (auto& [key, datasets] : s.tasks) datasets.close_failure = &failed;
  s.tasks.clear();
  if (!failed.empty()) check_hdf5(-1, s.path, failed, "writing the last chunks");
  check_hdf5(H5Fflush(s.file.get(), H5F_SCOPE_GLOBAL), s.path, "/", "flushing");
  check_hdf5(H5Fclose(s.file.release()), s.path, "/", "closing");
  s.output.sync();  // HDF5 wrote through a descriptor of its own; the data reach the disk before the rename
  s.output.commit();
}

}  // namespace wam::io
