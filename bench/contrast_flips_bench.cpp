// bench/contrast_flips_bench.cpp: CPU seconds of one paired_contrast call (the statistics, G and C
// from the float rows, and the sign flips) on synthetic rows, the minimum over repeats (steadier than
// a whole run's time on a shared machine). Built by bench/contrast_flips_bench.sh against two
// source trees (e.g. main's and this one's), so that the two are timed in one invocation.
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <random>
#include <vector>

#include "wamsep/paired_contrast.hpp"

namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Row {
  std::vector<float> d, neg;
};

// N pairs of D floats: clean states x- of spread 1 and x+ = x- + offset along one axis + noise of
// s.d. 1 (null: x+ and x- independent draws, exchangeable in each pair).
Row make_row(int n, int dim, double offset, bool null, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  Row row;
  row.d.resize(static_cast<std::size_t>(n) * dim);
  row.neg.resize(row.d.size());
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < dim; ++j) {
      const float neg = normal(rng), pos = null ? normal(rng) : neg + (j == 0 ? static_cast<float>(offset) : 0.0f) + normal(rng);
      row.neg[static_cast<std::size_t>(k) * dim + j] = neg;
      row.d[static_cast<std::size_t>(k) * dim + j] = pos - neg;
    }
  }
  return row;
}

}  // namespace

int main() {
  struct Case {
    const char* name;
    int n, dim;
    double offset;
    bool null;
    int repeats;
  };
  const Case cases[] = {
      {"N = 16, D = 512, strong (all 2048 flips)", 16, 512, 3.0, false, 20},
      {"N = 30, D = 2048, strong", 30, 2048, 3.0, false, 10},
      {"N = 30, D = 2048, null (stops early)", 30, 2048, 0.0, true, 10},
      {"N = 60, D = 2048, strong (pooled pairs)", 60, 2048, 3.0, false, 10},
      {"N = 1000, D = 2048, strong", 1000, 2048, 3.0, false, 3},
      {"N = 1000, D = 2048, null (stops early)", 1000, 2048, 0.0, true, 3},
  };
  for (const Case& c : cases) {
    const Row row = make_row(c.n, c.dim, c.offset, c.null, 7u + static_cast<unsigned>(c.n));
    std::vector<const float*> contrasts, clean;
    std::vector<int> clean_pair;
    for (int k = 0; k < c.n; ++k) {
      contrasts.push_back(row.d.data() + static_cast<std::size_t>(k) * c.dim);
      clean.push_back(row.neg.data() + static_cast<std::size_t>(k) * c.dim);
      clean_pair.push_back(k);
    }
    double best = 1e300;
    wam::analysis::PairedContrast result;
    for (int r = 0; r < c.repeats; ++r) {
      const double start = cpu_seconds();
      result = wam::analysis::paired_contrast(contrasts, clean, clean_pair, c.dim, 1, 2);
      best = std::min(best, cpu_seconds() - start);
    }
    std::printf("%-44s %9.3f ms  flips %5lld  p %.6g %.6g %.6g\n", c.name, 1e3 * best, static_cast<long long>(result.flips),
                result.p_consistency, result.p_effect_size, result.p_shift_to_spread);
  }
}
