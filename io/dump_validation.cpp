#include <filesystem>
#include <map>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "io/dump_state.hpp"
#include "io/file_validator.hpp"
#include "io/hdf5_util.hpp"
#include "io/input_file.hpp"
#include "io/read_trace.hpp"

namespace wam::io {
namespace {

// What an attribute that is not a single integer holds, for a message: "a string", "a float64",
// "3 values of int64".
std::string attribute_kind(hid_t object, const char* name) {
  Hdf5Handle attribute(H5Aopen(object, name, H5P_DEFAULT));
  if (!attribute) return "unreadable";
  Hdf5Handle type(H5Aget_type(attribute.get()));
  Hdf5Handle space(H5Aget_space(attribute.get()));
  if (!type || !space) return "unreadable";
  const std::string kind = describe_type(type.get());
  const hssize_t points = H5Sget_simple_extent_npoints(space.get());
  if (points != 1) return fmt::format("{} values of {}", points, kind);
  return (std::string("aeiou").find(kind.front()) != std::string::npos ? "an " : "a ") + kind;
}

std::optional<std::vector<std::uint8_t>> read_success(FileValidator& v, hid_t group, const std::string& group_path,
                                                      const char* name, std::int64_t n) {
  Hdf5Handle dataset = v.open_child(group, group_path, name, H5O_TYPE_DATASET, false);
  if (!dataset) return std::nullopt;
  const std::string path = group_path + "/" + name;
  if (!v.require_one_dimensional(dataset.get(), path, "integer success flags (0 or 1), one per sample")) return std::nullopt;
  auto values = read_integers(dataset.get());
  if (!values || static_cast<std::int64_t>(values->size()) != n) {
    v.problem(path, fmt::format("expected {} integer success flags (0 or 1), one per sample", n));
    return std::nullopt;
  }
  std::vector<std::uint8_t> flags;
  for (auto value : *values) {
    if (value != 0 && value != 1) {
      v.problem(path, fmt::format("expected success flags 0 or 1, found {}", value));
      return std::nullopt;
    }
    flags.push_back(static_cast<std::uint8_t>(value));
  }
  return flags;
}

void load_task(FileValidator& v, DumpSet::State& state, const FileInfo& file, hid_t task_group,
               const std::string& task_path, const std::string& perturbation, const std::string& task) {
  const auto L = static_cast<std::int64_t>(file.layers.size());
  const auto T = static_cast<std::int64_t>(file.timesteps.size());
  TaskEntry entry;
  entry.model = file.model;
  entry.perturbation = perturbation;
  entry.task = task;
  entry.file_index = state.files.size();
  entry.group_path = task_path;
  OpenDatasets open;
  open.pos = v.open_child(task_group, task_path, names::pos, H5O_TYPE_DATASET, true);
  open.neg = v.open_child(task_group, task_path, names::neg, H5O_TYPE_DATASET, true);
  if (!open.pos || !open.neg) return;
  const std::int64_t D = file.dim;  // 0 until the file's first task fixes it
  auto pos = v.check_float_array(open.pos.get(), task_path + "/pos", {-1, L, T, D > 0 ? D : -1}, "[N+, L, T, D]");
  auto neg = v.check_float_array(open.neg.get(), task_path + "/neg", {-1, L, T, D > 0 ? D : -1}, "[N-, L, T, D]");
  if (!pos || !neg) return;
  if (pos->dims[3] != neg->dims[3]) {
    v.problem(task_path + "/neg", fmt::format("D = {} differs from pos's D = {}", neg->dims[3], pos->dims[3]));
    return;
  }
  if (pos->dims[3] == 0) {
    v.problem(task_path + "/pos", fmt::format("has D = 0 features, shape {}; expected D >= 1", shape_text(pos->dims)));
    return;
  }
  entry.pos = *pos;
  entry.neg = *neg;
  open.float16 = pos->dtype == "float16" && neg->dtype == "float16";
  entry.n_pos = static_cast<std::int64_t>(pos->dims[0]);
  entry.n_neg = static_cast<std::int64_t>(neg->dims[0]);
  entry.dim = static_cast<std::int64_t>(pos->dims[3]);

  if (Hdf5Handle pairs = v.open_child(task_group, task_path, names::pairs, H5O_TYPE_DATASET, false)) {
    const std::string path = task_path + "/pairs";
    auto layout = describe_dataset(pairs.get(), path);
    auto values = read_integers(pairs.get());
    if (!layout || !values || layout->dims.size() != 2 || layout->dims[1] != 2 || layout->dims[0] == 0) {
      v.problem(path, fmt::format("expected integer pairs of shape [P, 2] with P >= 1, found {} {}",
                                  layout ? layout->dtype : "?", layout ? shape_text(layout->dims) : "?"));
      return;
    }
    for (std::size_t i = 0; i < values->size(); i += 2) {
      const auto p = (*values)[i], n = (*values)[i + 1];
      if (p < 0 || p >= entry.n_pos || n < 0 || n >= entry.n_neg) {
        v.problem(path, fmt::format("pair {} = ({}, {}) is out of range: pos index must be < N+ = {}, neg index < N- = {}",
                                    i / 2, p, n, entry.n_pos, entry.n_neg));
        return;
      }
      entry.pairs.emplace_back(p, n);
    }
  }

  const bool has_pos_rows = link_exists(task_group, names::pos_rows);
  const bool has_neg_rows = link_exists(task_group, names::neg_rows);
  if (has_pos_rows != has_neg_rows) {
    v.problem(task_path + (has_pos_rows ? "/neg_rows" : "/pos_rows"),
              "missing dataset: unpooled rows must be given for both sides or neither");
    return;
  }
  if (has_pos_rows) {
    open.pos_rows = v.open_child(task_group, task_path, names::pos_rows, H5O_TYPE_DATASET, true);
    open.neg_rows = v.open_child(task_group, task_path, names::neg_rows, H5O_TYPE_DATASET, true);
    if (!open.pos_rows || !open.neg_rows) return;
    auto pos_rows = v.check_float_array(open.pos_rows.get(), task_path + "/pos_rows",
                                        {entry.n_pos, L, T, -1, entry.dim}, "[N+, L, T, R, D]");
    if (!pos_rows) return;
    const auto R = static_cast<std::int64_t>(pos_rows->dims[3]);
    auto neg_rows = v.check_float_array(open.neg_rows.get(), task_path + "/neg_rows",
                                        {entry.n_neg, L, T, R, entry.dim}, "[N-, L, T, R, D]");
    if (!neg_rows) return;
    if (R == 0) {
      v.problem(task_path + "/pos_rows", "has R = 0 rows per sample; expected at least one");
      return;
    }
    entry.rows_per_sample = R;
    open.float16_rows = pos_rows->dtype == "float16" && neg_rows->dtype == "float16";
  }

  auto pos_success = read_success(v, task_group, task_path, names::pos_success, entry.n_pos);
  auto neg_success = read_success(v, task_group, task_path, names::neg_success, entry.n_neg);
  if (pos_success) entry.pos_success = *pos_success;
  if (neg_success) entry.neg_success = *neg_success;

  if (auto truth = read_integer_attribute(task_group, "truth_group")) entry.truth_group = *truth;
  state.entries.push_back(std::move(entry));
  state.datasets.push_back(std::move(open));
}

// A root string attribute that must be present, non-empty and free of NUL bytes (a fixed-length
// string "ab\0cd" would otherwise read as "ab" to C readers and as "ab\0cd" to others).
std::string read_text_attribute(FileValidator& v, hid_t file_id, const char* name, const char* example) {
  const auto value = read_string_attribute(file_id, name);
  if (!value || value->empty()) {
    v.problem("/", fmt::format("missing string attribute '{}' (e.g. {})", name, example));
    return {};
  }
  if (const auto nul = value->find('\0'); nul != std::string::npos) {
    v.problem("/", fmt::format("string attribute '{}' holds a NUL byte (byte {} of {}); expected text without NUL bytes",
                               name, nul, value->size()));
    return {};
  }
  return *value;
}

bool read_axes(FileValidator& v, hid_t file_id, FileInfo& info) {
  bool ok = true;
  if (Hdf5Handle layers = v.open_child(file_id, "/", names::layers, H5O_TYPE_DATASET, true)) {
    const bool list = v.require_one_dimensional(layers.get(), "/layers", "distinct layer indices >= 0");
    auto values = list ? read_integers(layers.get()) : std::nullopt;
    std::set<std::int64_t> unique;
    if (values) unique.insert(values->begin(), values->end());
    if (!values || values->empty() || unique.size() != values->size() || *unique.begin() < 0) {
      if (list) v.problem("/layers", "expected a non-empty 1-D integer dataset of distinct layer indices >= 0");
      ok = false;
    } else {
      info.layers.assign(values->begin(), values->end());
    }
  } else {
    ok = false;
  }
  if (Hdf5Handle timesteps = v.open_child(file_id, "/", names::timesteps, H5O_TYPE_DATASET, true)) {
    const bool list = v.require_one_dimensional(timesteps.get(), "/timesteps", "distinct, finite timestep values");
    auto values = list ? read_doubles(timesteps.get()) : std::nullopt;
    std::set<double> unique;
    bool finite = true;
    if (values)
      for (double t : *values) finite = finite && std::isfinite(t), unique.insert(t);
    if (!values || values->empty() || unique.size() != values->size() || !finite) {
      if (list) v.problem("/timesteps", "expected a non-empty 1-D numeric dataset of distinct, finite timestep values");
      ok = false;
    } else {
      info.timesteps = *values;
    }
  } else {
    ok = false;
  }
  return ok;
}

}  // namespace

bool load_dump_file(const std::string& path, DumpSet::State& state, std::vector<std::string>& problems) {
  if (auto refusal = refuse_input_file(path, "an HDF5 activation dump")) {  // before any open: a FIFO's blocks
    problems.push_back(*refusal);
    return false;
  }
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    problems.push_back(fmt::format("{}: not an HDF5 file (no HDF5 signature found); expected an activation dump", path));
    return false;
  }
  Hdf5Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG);
  std::error_code error;
  return load_opened_file(path, std::filesystem::file_size(path, error), fapl.get(), state, problems);
}

bool load_dump_image(const std::string& name, const void* data, std::size_t size, DumpSet::State& state,
                     std::vector<std::string>& problems) {
  Hdf5Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG);
  // The core driver reads the image from memory (copied by HDF5); no backing file is touched.
  if (H5Pset_fapl_core(fapl.get(), 1 << 16, 0) < 0 ||
      (size > 0 && H5Pset_file_image(fapl.get(), const_cast<void*>(data), size) < 0)) {
    problems.push_back(fmt::format("{}: cannot set up HDF5's in-memory driver for the image", name));
    return false;
  }
  return load_opened_file(name, size, fapl.get(), state, problems);
}

bool load_opened_file(const std::string& path, std::uint64_t file_size, hid_t fapl, DumpSet::State& state,
                      std::vector<std::string>& problems) {
  FileValidator v(path, problems);
  v.set_file_size(file_size);
  trace_read(path, "/");
  Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl));
  if (!file) {
    problems.push_back(fmt::format("{}: HDF5 cannot open it: the file is truncated or corrupt", path));
    return false;
  }
  FileInfo info;
  info.path = path;
  info.size_on_disk = file_size;
  const auto version = read_integer_attribute(file.get(), names::format_version);
  if (!version && H5Aexists(file.get(), names::format_version) > 0)
    v.problem("/", fmt::format("attribute 'format_version' is {}; expected the integer {}",
                               attribute_kind(file.get(), names::format_version), kFormatVersion));
  else if (!version)
    v.problem("/", "missing integer attribute 'format_version' (expected 1); is this an activation dump?");
  else if (*version != kFormatVersion)
    v.problem("/", fmt::format("format_version = {} is not supported; expected {}", *version, kFormatVersion));
  else
    info.format_version = static_cast<int>(*version);
  info.model = read_text_attribute(v, file.get(), names::model, "\"cosmos-policy-2b\"");
  info.module = read_text_attribute(v, file.get(), names::module, "\"action\" or \"video\"");
  const std::size_t problems_before_axes = problems.size();
  const bool axes_ok = read_axes(v, file.get(), info);
  v.set_axes(&info);
  Hdf5Handle perturbations = v.open_child(file.get(), "/", names::perturbations, H5O_TYPE_GROUP, true);
  if (!axes_ok || !perturbations || problems.size() > problems_before_axes) {
    state.files.push_back(info);
    state.file_handles.push_back(std::move(file));
    return false;
  }
  const auto perturbation_names = list_children(perturbations.get());
  if (perturbation_names.empty()) v.problem("/perturbations", "is empty; expected one group per perturbation");
  for (const auto& perturbation : perturbation_names) {
    const std::string perturbation_path = "/perturbations/" + perturbation;
    Hdf5Handle group = v.open_child(perturbations.get(), "/perturbations", perturbation, H5O_TYPE_GROUP, true);
    if (!group) continue;
    const auto task_names = list_children(group.get());
    if (task_names.empty()) v.problem(perturbation_path, "is empty; expected one group per task");
    for (const auto& task : task_names) {
      Hdf5Handle task_group = v.open_child(group.get(), perturbation_path, task, H5O_TYPE_GROUP, true);
      if (!task_group) continue;
      load_task(v, state, info, task_group.get(), perturbation_path + "/" + task, perturbation, task);
      if (info.dim == 0 && !state.entries.empty() && state.entries.back().file_index == state.files.size())
        info.dim = state.entries.back().dim;
    }
  }
  state.files.push_back(info);
  state.file_handles.push_back(std::move(file));
  return true;
}

void check_files_agree(const DumpSet::State& state, std::vector<std::string>& problems) {
  std::map<std::tuple<std::string, std::string, std::string>, std::size_t> seen;
  for (const auto& entry : state.entries) {
    auto [it, inserted] = seen.emplace(std::make_tuple(entry.model, entry.perturbation, entry.task), entry.file_index);
    if (!inserted)
      problems.push_back(fmt::format("{}: {}: model '{}' perturbation '{}' task '{}' is also in {}",
                                     state.files[entry.file_index].path, entry.group_path, entry.model,
                                     entry.perturbation, entry.task, state.files[it->second].path));
  }
  std::map<std::string, std::size_t> first_of_model;
  for (std::size_t i = 0; i < state.files.size(); ++i) {
    const auto& file = state.files[i];
    auto [it, inserted] = first_of_model.emplace(file.model, i);
    if (inserted) continue;
    const auto& first = state.files[it->second];
    auto mismatch = [&](const char* what, const std::string& mine, const std::string& theirs) {
      problems.push_back(fmt::format("{}: /: {} {} differs from {} in {} (same model '{}')", file.path, what, mine,
                                     theirs, first.path, file.model));
    };
    if (file.module != first.module) mismatch("module", file.module, first.module);
    if (file.layers != first.layers)
      mismatch("layers", fmt::format("[{}]", fmt::join(file.layers, ", ")), fmt::format("[{}]", fmt::join(first.layers, ", ")));
    if (file.timesteps != first.timesteps)
      mismatch("timesteps", fmt::format("[{}]", fmt::join(file.timesteps, ", ")),
               fmt::format("[{}]", fmt::join(first.timesteps, ", ")));
    if (file.dim != 0 && first.dim != 0 && file.dim != first.dim)
      mismatch("D", std::to_string(file.dim), std::to_string(first.dim));
  }
}

}  // namespace wam::io
