// Times train_linear_svm on the SVM problems of a chance level (bench/null_svm_problems.py writes
// them from a run's OUT.h5 with --save-null): every (row, permutation) one SVM on the row's points
// with the permutation's labels, at the default C and tolerance, as fill_chance_level runs them.
//
// usage: null_svm_bench PROBLEMS.bin [--repeats R] [--results FILE]
// Prints the median over R passes of the CPU time per solve and the mean iterations and duality gap;
// --results writes one line per problem (row, permutation, mean hinge, objective, gap, iterations,
// converged) with %.17g, so that two builds' answers can be compared.
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <time.h>

#include "wamsep/linear_svm.hpp"

namespace {

// CPU seconds of this thread: steadier than the wall clock on a shared machine.
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Row {
  Eigen::MatrixXd points;
  std::vector<Eigen::VectorXd> labels;
};

template <class T>
T read_value(std::ifstream& in) {
  T v{};
  in.read(reinterpret_cast<char*>(&v), sizeof v);
  if (!in) throw std::runtime_error("truncated problem file");
  return v;
}

std::vector<Row> read_rows(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  const auto rows = read_value<std::int32_t>(in);
  std::vector<Row> out(static_cast<std::size_t>(rows));
  for (auto& row : out) {
    const auto n = read_value<std::int32_t>(in), d = read_value<std::int32_t>(in), K = read_value<std::int32_t>(in);
    std::vector<float> points(static_cast<std::size_t>(n) * static_cast<std::size_t>(d));
    in.read(reinterpret_cast<char*>(points.data()), static_cast<std::streamsize>(points.size() * sizeof(float)));
    row.points = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(points.data(), n, d).cast<double>();
    std::vector<std::int8_t> labels(static_cast<std::size_t>(n) * static_cast<std::size_t>(K));
    in.read(reinterpret_cast<char*>(labels.data()), static_cast<std::streamsize>(labels.size()));
    if (!in) throw std::runtime_error("truncated problem file");
    for (int k = 0; k < K; ++k) {
      Eigen::VectorXd y(n);
      for (int i = 0; i < n; ++i) y[i] = labels[static_cast<std::size_t>(k) * static_cast<std::size_t>(n) + static_cast<std::size_t>(i)];
      row.labels.push_back(y);
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: null_svm_bench PROBLEMS.bin [--repeats R] [--results FILE]\n");
    return 2;
  }
  int repeats = 3;
  std::string results_path;
  for (int a = 2; a + 1 < argc; a += 2) {
    const std::string flag = argv[a];
    if (flag == "--repeats") repeats = std::stoi(argv[a + 1]);
    else if (flag == "--results") results_path = argv[a + 1];
    else {
      std::fprintf(stderr, "unknown option %s\n", argv[a]);
      return 2;
    }
  }
  const std::vector<Row> rows = read_rows(argv[1]);
  std::vector<double> seconds;
  std::vector<wam::svm::SvmResult> results;
  for (int r = 0; r < std::max(1, repeats); ++r) {
    results.clear();
    const double start = cpu_seconds();
    for (const auto& row : rows)
      for (const auto& y : row.labels) results.push_back(wam::svm::train_linear_svm(row.points, y));
    seconds.push_back(cpu_seconds() - start);
  }
  std::sort(seconds.begin(), seconds.end());
  double iterations = 0, worst_gap = 0;
  int unconverged = 0;
  for (const auto& s : results) {
    iterations += s.iterations;
    worst_gap = std::max(worst_gap, s.duality_gap);
    unconverged += s.converged ? 0 : 1;
  }
  const double problems = static_cast<double>(results.size());
  fmt::print("{} problems: {:.2f} CPU-us a solve (median of {}), {:.2f} iterations a solve, largest gap {:.3g}, {} not converged\n",
             results.size(), 1e6 * seconds[seconds.size() / 2] / problems, seconds.size(), iterations / problems, worst_gap,
             unconverged);
  if (!results_path.empty()) {
    std::FILE* out = std::fopen(results_path.c_str(), "w");
    if (!out) return 1;
    std::size_t at = 0;
    for (std::size_t r = 0; r < rows.size(); ++r)
      for (std::size_t k = 0; k < rows[r].labels.size(); ++k, ++at) {
        const auto& s = results[at];
        fmt::print(out, "{} {} {:.17g} {:.17g} {:.17g} {} {}\n", r, k, s.mean_hinge, s.objective, s.duality_gap, s.iterations,
                   s.converged ? 1 : 0);
      }
    std::fclose(out);
  }
  return 0;
}
