// The sign-flip evaluators of the paired-contrast statistics (analysis/contrast_flip_tables.hpp):
// the subset-sum tables (N <= 64, 4 flips a vector lane), the matrix products (N > 64) and the
// linear table of contrast_transfer, each against flipped_statistics / a plain product on the same
// sign words, within 1e-12 (they differ by the order of the sums only).
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "analysis/contrast_flip_tables.hpp"
#include "analysis/random_stream.hpp"
#include "paired_contrast_rows.hpp"
#include "wamsep/paired_contrast.hpp"

using namespace wam;
using Catch::Matchers::WithinAbs;

namespace {

// G and C of a made row with `extra` clean samples of no pair beside its own, and pair `unlinked`'s
// clean sample unpaired too (-1): the clean samples with and without a pair, more than the pairs.
struct FlipInputs {
  Eigen::MatrixXd G, C;
  std::vector<int> clean_pair;
};
FlipInputs flip_inputs(int n, bool random_signs, unsigned seed, int extra, int unlinked) {
  const testing::Row row = testing::make_row(n, 9, 1.5, 0.8, 0.6, random_signs, seed);
  const Eigen::MatrixXd D = row.d.cast<double>();
  Eigen::MatrixXd X(n + extra, 9);
  X.topRows(n) = row.neg.cast<double>();
  X.bottomRows(extra).setRandom();
  FlipInputs in{D * D.transpose(), X * D.transpose(), row.clean_pair()};
  in.clean_pair[static_cast<std::size_t>(unlinked)] = -1;
  for (int i = 0; i < extra; ++i) in.clean_pair.push_back(-1);
  return in;
}

// Sign words as random as the stream's, flip 0 the identity and flip 1 every sign flipped.
analysis::SignWords sign_words(Eigen::Index count, Eigen::Index per_flip, analysis::RandomStream stream) {
  analysis::SignWords signs;
  signs.count = count;
  signs.per_flip = per_flip;
  for (Eigen::Index b = 0; b < count; ++b)
    for (Eigen::Index w = 0; w < per_flip; ++w) signs.words.push_back(b == 0 ? 0 : b == 1 ? ~std::uint64_t{0} : stream.next());
  return signs;
}

void check_within_1e12(double value, double want) { CHECK_THAT(value, WithinAbs(want, 1e-12 * std::max(1.0, std::abs(want)))); }

// Column b of values against flipped_statistics' flip b.
void check_flip(const Eigen::MatrixXd& values, Eigen::Index b, const analysis::ContrastStatistics& want) {
  check_within_1e12(values(0, b), want.consistency);
  check_within_1e12(values(1, b), want.effect_size);
  check_within_1e12(values(2, b), want.shift_to_spread);
}

}  // namespace

TEST_CASE("contrast flip tables: every flipped statistic equals flipped_statistics' within 1e-12, words as the flips draw them") {
  // Pair counts around the table's chunk (4) and fold (5) sizes, up to its limit.
  for (const int n : {2, 3, 5, 7, 16, 33, 64}) {
    const FlipInputs in = flip_inputs(n, true, 40u + static_cast<unsigned>(n), 2, 0);
    analysis::ContrastFlipTables tables(in.G, in.C, in.clean_pair);
    const analysis::SignWords signs = sign_words(40, 1, analysis::RandomStream(3, static_cast<std::uint64_t>(n), 0));
    Eigen::MatrixXd values, part;
    tables.evaluate(signs, values);
    const auto want = analysis::flipped_statistics(in.G, in.C, in.clean_pair, analysis::sign_matrix(signs, n));
    REQUIRE(values.cols() == signs.count);
    // The flips are evaluated 4 at a time, one a vector lane: a flip's values do not depend on the
    // flips beside it (flips 1..7: groups of 4 and 3, shifted by one against the whole batch's).
    tables.evaluate(signs.span(1, 7), part);
    REQUIRE(part.cols() == 7);
    for (Eigen::Index b = 0; b < 7; ++b) CHECK((part.col(b).array() == values.col(b + 1).array()).all());
    for (Eigen::Index b = 0; b < signs.count; ++b) check_flip(values, b, want[static_cast<std::size_t>(b)]);
  }
  // The linear table (contrast_transfer's statistic) over several words: 150 signs, 3 words per flip.
  Eigen::VectorXd u = Eigen::VectorXd::LinSpaced(150, -2.0, 3.0);
  const analysis::LinearFlipTable along(u);
  analysis::SignWords signs;
  signs.per_flip = 3;
  signs.count = 20;
  analysis::RandomStream stream(5, 6, 7);
  for (int i = 0; i < 60; ++i) signs.words.push_back(stream.next());
  Eigen::MatrixXd values;
  along.evaluate(signs, values);
  const Eigen::MatrixXd want = u.transpose() * analysis::sign_matrix(signs, 150);
  for (Eigen::Index b = 0; b < signs.count; ++b) check_within_1e12(values(0, b), want(0, b));
}

TEST_CASE("contrast flip products: every flipped statistic equals flipped_statistics' within 1e-12 above the tables' limit") {
  // N > 64 (several words per flip, folds of unequal size).
  for (const int n : {65, 71, 130}) {
    const FlipInputs in = flip_inputs(n, n == 71, 60u + static_cast<unsigned>(n), 3, 1);
    analysis::ContrastFlipProducts products(in.G, in.C, in.clean_pair);
    const analysis::SignWords signs = sign_words(37, (n + 63) / 64, analysis::RandomStream(4, static_cast<std::uint64_t>(n), 0));
    const auto want = analysis::flipped_statistics(in.G, in.C, in.clean_pair, analysis::sign_matrix(signs, n));
    // A chunk of the batch (flips 5..16) gives the same values as the whole, up to the order of the
    // product's sums (its blocking depends on the number of flips).
    Eigen::MatrixXd values, part;
    products.evaluate(signs, values);
    products.evaluate(signs.span(5, 12), part);
    REQUIRE(values.cols() == signs.count);
    REQUIRE(part.cols() == 12);
    for (Eigen::Index b = 0; b < signs.count; ++b) {
      INFO("n = " << n << ", flip " << b);
      check_flip(values, b, want[static_cast<std::size_t>(b)]);
      if (b >= 5 && b < 17)
        for (Eigen::Index i = 0; i < 3; ++i) check_within_1e12(part(i, b - 5), values(i, b));
    }
  }
}
