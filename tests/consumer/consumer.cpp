// Uses only the installed public headers: the metric on arrays, then a sweep over a dump.
#include <wamsep/wamsep.hpp>

#include <cmath>
#include <cstdio>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer DUMP.h5\n");
    return 2;
  }
  using namespace wam;
  try {
    // Two classes of 8 points in 5-D, apart along the first axis: separable.
    const std::int64_t n = 8, dim = 5;
    std::vector<float> pos(n * dim), neg(n * dim);
    for (std::int64_t i = 0; i < n * dim; ++i) {
      pos[i] = static_cast<float>(std::sin(0.7 * i));
      neg[i] = static_cast<float>(std::cos(1.3 * i));
    }
    for (std::int64_t i = 0; i < n; ++i) pos[i * dim] += 4.0f;
    std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
    for (std::int64_t i = 0; i < n; ++i) pairs.emplace_back(i, i);
    analysis::PooledSlab slab{pos.data(), n, neg.data(), n, &pairs, nullptr};
    analysis::MetricOptions options;
    options.chance.permutations = 20;
    analysis::MetricWorkspace workspace;
    const auto metric = analysis::measure_separability({slab}, dim, options, workspace);
    std::printf("arrays: hinge %.6g accuracy %.3g p %.3g\n", metric.svm.mean_hinge, metric.svm.accuracy, metric.p_value);
    if (!(metric.svm.mean_hinge < 0.25)) return 1;

    const auto dumps = io::DumpSet::open({argv[1]});
    analysis::SweepSelection selection;
    selection.layers = {dumps.files().front().layers.front()};
    const auto groups = analysis::select_task_groups(dumps, selection);
    const auto sets = analysis::single_task_sets(groups);
    options.chance.permutations = 0;
    const auto sweep = analysis::run_metric_sweep(dumps, groups, sets, options, 2);
    std::size_t rows = 0;
    for (const auto& set : sweep.results) {
      for (const auto& result : set) {
        if (!std::isfinite(result.svm.mean_hinge)) return 1;
        ++rows;
      }
    }
    std::printf("sweep: %zu rows over %zu task sets\n", rows, sets.size());
    return rows > 0 ? 0 : 1;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "consumer: %s\n", error.what());
    return 1;
  }
}
