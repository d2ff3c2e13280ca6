#include "analysis/dynamics_overlap.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <map>
#include <set>
#include <stdexcept>

#include "analysis/result_file_checks.hpp"
#include "analysis/subspace_overlap.hpp"
#include "io/printable_text.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {

namespace {


void check_same_axes(const LatentDynamics& first, const LatentDynamics& other) {
  const auto differ = [&](const std::string& object, const std::string& mine, const std::string& theirs) {
    return file_error(other.path, object, fmt::format("is '{}' but {}'s is '{}': the files must describe the same model and perturbation",
                                                      theirs, first.path, mine));
  };
  if (other.model != first.model) throw differ("/ attribute 'model'", first.model, other.model);
  if (other.perturbation != first.perturbation) throw differ("/ attribute 'perturbation'", first.perturbation, other.perturbation);
  if (other.layers != first.layers)
    throw file_error(other.path, "/layers", fmt::format("differs from {}'s: the files must hold the same stages", first.path));
  bool same = other.timesteps.size() == first.timesteps.size();
  for (std::size_t t = 0; same && t < first.timesteps.size(); ++t) same = same_timestep(other.timesteps[t], first.timesteps[t]);
  if (!same) throw file_error(other.path, "/timesteps", fmt::format("differ from {}'s: the files must hold the same timesteps", first.path));
}

// The file labels: the task where the files' tasks differ, else the file names (the paths where those clash).
std::vector<std::string> file_labels(const std::vector<LatentDynamics>& files) {
  std::set<std::string> tasks, names;
  std::vector<std::string> labels;
  for (const auto& f : files) {
    tasks.insert(f.task);
    names.insert(std::filesystem::path(f.path).filename().string());
  }
  for (const auto& f : files) {
    if (tasks.size() == files.size() && !f.task.empty()) labels.push_back(f.task);
    else if (names.size() == files.size()) labels.push_back(std::filesystem::path(f.path).filename().string());
    else labels.push_back(f.path);
  }
  return labels;
}

// The files' tasks and d_z (alike unless lifted), top within each d_z, per-input maps where asked.
void check_sources(const std::vector<LatentDynamics>& files, const OverlapOptions& options, bool lifted) {
  const LatentDynamics& first = files.front();
  for (const auto& f : files) {
    if (!lifted && f.task != first.task)
      throw file_error(f.path, "/ attribute 'task'",
                       fmt::format("is '{}' but {}'s is '{}': their maps are in different bases' coordinates; give the basis output of "
                                   "both to compare them in activation space",
                                   f.task, first.path, first.task));
    if (!lifted && f.dz != first.dz)
      throw file_error(f.path, "/A", fmt::format("has d_z = {} but {}'s has {}", f.dz, first.path, first.dz));
    if (options.top < 1 || options.top > f.dz) throw std::invalid_argument("compute_dynamics_overlap: top must be 1 to d_z");
    if (options.sources == OverlapSources::inputs && f.A_inputs.empty())
      throw file_error(f.path, "/A_inputs", "missing: the per-input sources need per-input maps (docs/dynamics-format.md)");
  }
}

using StageBases = std::vector<std::vector<StageBasis>>;  // [t][stage]

// Lifted: each file's bases, per (perturbation, task), read once, all of one D (result.space_dim).
std::map<std::string, StageBases> lifting_bases(const std::vector<LatentDynamics>& files, const std::string& bases_path,
                                                DynamicsOverlap& result) {
  std::map<std::string, StageBases> bases;
  for (const auto& f : files) {
    if (bases.count(f.task)) continue;
    StageQuery query = stage_query(f);
    query.with_V = true;
    bases[f.task] = read_stage_bases(bases_path, query);
    const Eigen::Index D = bases[f.task].front().front().V.rows();
    if (result.space_dim != 0 && D != result.space_dim)
      throw file_error(bases_path, bases[f.task].front().front().path + "/V", "has another D than the other bases");
    result.space_dim = D;
  }
  return bases;
}

struct SourceMaps {
  std::size_t file;
  const std::vector<std::vector<Eigen::MatrixXd>>* A;  // [t][l]
};

// The sources (appended to result.sources) and their maps: each file's /A, or each of its per-input maps.
std::vector<SourceMaps> source_maps(const std::vector<LatentDynamics>& files, OverlapSources sources, DynamicsOverlap& result) {
  const auto labels = file_labels(files);
  std::vector<SourceMaps> maps;
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (sources == OverlapSources::files) {
      result.sources.push_back({labels[i], files[i].path, -1});
      maps.push_back({i, &files[i].A});
      continue;
    }
    for (std::size_t n = 0; n < files[i].A_inputs.size(); ++n) {
      result.sources.push_back({files.size() == 1 ? fmt::format("input_{}", n) : fmt::format("{}:{}", labels[i], n), files[i].path,
                                static_cast<std::int64_t>(n)});
      maps.push_back({i, &files[i].A_inputs[n]});
    }
  }
  if (maps.size() < 2) throw std::invalid_argument("compute_dynamics_overlap: two sources needed");
  return maps;
}

// The N x N overlaps of the spans (1 on the diagonal) and their mean off the diagonal.
Eigen::MatrixXd overlap_matrix(const std::vector<Eigen::MatrixXd>& spans, double& mean_off_diagonal) {
  const auto N = static_cast<Eigen::Index>(spans.size());
  Eigen::MatrixXd matrix = Eigen::MatrixXd::Identity(N, N);
  double sum = 0.0;
  for (Eigen::Index a = 0; a < N; ++a)
    for (Eigen::Index b = a + 1; b < N; ++b) {
      const double value = subspace_overlap(spans[static_cast<std::size_t>(a)], spans[static_cast<std::size_t>(b)]);
      matrix(a, b) = matrix(b, a) = value;
      sum += 2 * value;
    }
  mean_off_diagonal = sum / static_cast<double>(N * (N - 1));
  return matrix;
}

}  // namespace

DynamicsOverlap compute_dynamics_overlap(const std::vector<LatentDynamics>& files, const OverlapOptions& options) {
  if (files.empty()) throw std::invalid_argument("compute_dynamics_overlap: no files");
  const LatentDynamics& first = files.front();
  for (std::size_t i = 1; i < files.size(); ++i) check_same_axes(first, files[i]);
  DynamicsOverlap result;
  result.model = first.model;
  result.perturbation = first.perturbation;
  result.layers = first.layers;
  result.timesteps = first.timesteps;
  result.top = options.top;
  result.lifted = !options.bases_path.empty();
  result.dz = first.dz;
  check_sources(files, options, result.lifted);
  std::map<std::string, StageBases> bases;
  if (result.lifted) bases = lifting_bases(files, options.bases_path, result);
  else result.space_dim = first.dz;
  result.chance = static_cast<double>(options.top) / static_cast<double>(result.space_dim);
  const std::vector<SourceMaps> maps = source_maps(files, options.sources, result);
  for (std::size_t t = 0; t < result.timesteps.size(); ++t) {
    result.overlap.emplace_back();
    result.mean_off_diagonal.emplace_back();
    for (std::size_t l = 0; l + 1 < result.layers.size(); ++l) {
      std::vector<Eigen::MatrixXd> spans;
      for (const auto& m : maps) {
        Eigen::MatrixXd W = top_right_singular_vectors((*m.A)[t][l], options.top);
        if (result.lifted) W = bases.at(files[m.file].task)[t][l].V * W;  // orthonormal: V has orthonormal columns
        spans.push_back(std::move(W));
      }
      result.overlap[t].push_back(overlap_matrix(spans, result.mean_off_diagonal[t].emplace_back()));
    }
  }
  return result;
}

io::ResultTable overlap_table(const DynamicsOverlap& o) {
  std::vector<std::string> model, perturbation, map, source_a, source_b;
  std::vector<double> timestep, value, chance;
  std::vector<std::int64_t> layer, next_layer, top;
  const std::size_t N = o.sources.size();
  for (std::size_t t = 0; t < o.timesteps.size(); ++t)
    for (std::size_t l = 0; l + 1 < o.layers.size(); ++l)
      for (std::size_t a = 0; a < N; ++a)
        for (std::size_t b = 0; b < N; ++b) {
          model.push_back(o.model);
          perturbation.push_back(o.perturbation);
          timestep.push_back(o.timesteps[t]);
          layer.push_back(o.layers[l]);
          next_layer.push_back(o.layers[l + 1]);
          source_a.push_back(o.sources[a].label);
          source_b.push_back(o.sources[b].label);
          value.push_back(o.overlap[t][l](static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)));
          top.push_back(static_cast<std::int64_t>(o.top));
          chance.push_back(o.chance);
        }
  io::ResultTable table;
  table.add("model", "the dynamics files' model", std::move(model));
  table.add("perturbation", "the dynamics files' perturbation", std::move(perturbation));
  table.add("timestep", "the denoising timestep", std::move(timestep));
  table.add("layer", "the map's input stage: the output of this block", std::move(layer));
  table.add("next_layer", "the map's output stage", std::move(next_layer));
  table.add("source_a", "the first map's source (a file's task or name; ':i' or input_i: its i-th per-input map)", std::move(source_a));
  table.add("source_b", "the second map's source", std::move(source_b));
  table.add("overlap", "mean squared cosine of the principal angles between the two maps' top-r right singular subspaces", std::move(value));
  table.add("top", "r, the singular vectors kept per map", std::move(top));
  table.add("chance", "r / n: the expected overlap of two random r-dim subspaces of the space compared in (R^d_z, or R^D lifted)",
            std::move(chance));
  return table;
}

io::Hdf5Document overlap_document(const DynamicsOverlap& o) {
  io::Hdf5Document document;
  const std::uint64_t T = o.timesteps.size(), L = o.layers.size() - 1, N = o.sources.size();
  std::vector<std::string> maps, labels, source_files;
  std::vector<std::int64_t> inputs;
  for (std::size_t l = 0; l < L; ++l) maps.push_back(map_label(o.layers[l], o.layers[l + 1]));
  for (const auto& s : o.sources) {
    labels.push_back(s.label);
    source_files.push_back(s.file);
    inputs.push_back(s.input);
  }
  std::vector<double> values, mean;
  for (std::size_t t = 0; t < T; ++t)
    for (std::size_t l = 0; l < L; ++l) {
      const Eigen::MatrixXd& m = o.overlap[t][l];
      for (Eigen::Index a = 0; a < m.rows(); ++a)
        for (Eigen::Index b = 0; b < m.cols(); ++b) values.push_back(m(a, b));
      mean.push_back(o.mean_off_diagonal[t][l]);
    }
  document.dataset("/", "timesteps", {T}, o.timesteps, "the denoising timesteps");
  document.dataset("/", "layers", {L + 1}, std::vector<std::int64_t>(o.layers.begin(), o.layers.end()), "the stages' layer indices");
  document.dataset("/", "maps", {L}, std::move(maps), "the layers each map goes between (stage l -> stage l + 1)");
  document.dataset("/", "sources", {N}, std::move(labels), "the label of each source");
  document.dataset("/", "source_file", {N}, std::move(source_files), "the dynamics file of each source");
  document.dataset("/", "source_input", {N}, std::move(inputs), "the index of each source in its file's /A_inputs (-1: the file's /A)");
  document.dataset("/", "overlap", {T, L, N, N}, std::move(values),
                   "mean squared cosine of the principal angles between the top-r right singular subspaces of two sources' maps",
                   {"timesteps", "maps", "sources", "sources"});
  document.dataset("/", "mean_off_diagonal", {T, L}, std::move(mean), "the mean overlap over the pairs of different sources",
                   {"timesteps", "maps"});
  return document;
}

}  // namespace wam::analysis
