// io/half_to_float: the widening of float16 dumps' halves, against Eigen::half's cast (what the
// reader used before it was vectorised) for every bit pattern and for every tail length.
#include <catch2/catch.hpp>
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include "io/half_to_float.hpp"

using namespace wam;

namespace {

float eigen_cast(std::uint16_t bits) { return static_cast<float>(Eigen::half(Eigen::half_impl::raw_uint16_to_half(bits))); }

std::uint32_t bits_of(float x) {
  std::uint32_t u;
  std::memcpy(&u, &x, sizeof u);
  return u;
}

// The same float bit for bit; a NaN only needs to stay a NaN (F16C and Eigen's portable code may
// differ in its quiet bit).
bool same(float got, float want) { return std::isnan(want) ? std::isnan(got) : bits_of(got) == bits_of(want); }

using Widen = void (*)(const std::uint16_t*, float*, std::size_t);
// The function the reader calls (vectorised where it can be) and its scalar fallback, on every build.
const std::vector<std::pair<const char*, Widen>> kWidenings = {{"half_to_float", io::half_to_float},
                                                                {"half_to_float_scalar", io::half_to_float_scalar}};

}  // namespace

TEST_CASE("half_to_float: every one of the 65536 halves widens as Eigen::half's cast does", "[half_to_float]") {
  std::vector<std::uint16_t> all(65536);
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::uint16_t>(i);
  for (const auto& [name, widen] : kWidenings) {
    INFO(name);
    std::vector<float> out(all.size());
    widen(all.data(), out.data(), all.size());
    std::size_t wrong = 0, nan = 0;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (!same(out[i], eigen_cast(all[i])) && wrong++ < 5)
        FAIL_CHECK("half 0x" << std::hex << i << ": got 0x" << bits_of(out[i]) << ", Eigen gives 0x"
                             << bits_of(eigen_cast(all[i])));
      nan += std::isnan(out[i]);
    }
    CHECK(wrong == 0);
    CHECK(nan == 2 * 1023);  // exponent all ones, mantissa non-zero, either sign
    // A few by value: signed zeros, subnormals, one, the largest finite half, infinities.
    CHECK(bits_of(out[0x0000]) == bits_of(0.0f));
    CHECK(bits_of(out[0x8000]) == bits_of(-0.0f));
    CHECK(out[0x0001] == std::ldexp(1.0f, -24));
    CHECK(out[0x83ff] == -std::ldexp(1023.0f, -24));
    CHECK(out[0x3c00] == 1.0f);
    CHECK(out[0x7bff] == 65504.0f);
    CHECK((std::isinf(out[0x7c00]) && out[0x7c00] > 0));
    CHECK((std::isinf(out[0xfc00]) && out[0xfc00] < 0));
  }
}

TEST_CASE("half_to_float: every length and alignment converts exactly n values and writes nothing past them",
          "[half_to_float]") {
  std::vector<std::uint16_t> source(80);
  for (std::size_t i = 0; i < source.size(); ++i) source[i] = static_cast<std::uint16_t>(i * 40503u + 0x3555u);
  constexpr float kSentinel = -12345.5f;
  for (const auto& [name, widen] : kWidenings)
    for (std::size_t offset = 0; offset < 4; ++offset)
      for (std::size_t n = 0; offset + n <= source.size() && n <= 70; ++n) {
        std::vector<float> out(offset + n + 8, kSentinel);
        widen(source.data() + offset, out.data() + offset, n);
        std::size_t wrong = 0;
        for (std::size_t i = 0; i < out.size(); ++i) {
          const bool inside = i >= offset && i < offset + n;
          wrong += inside ? !same(out[i], eigen_cast(source[i])) : bits_of(out[i]) != bits_of(kSentinel);
        }
        if (wrong) FAIL_CHECK(name << ": n " << n << ", offset " << offset << ": " << wrong << " values wrong or written outside");
      }
}
