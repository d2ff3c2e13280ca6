#pragma once
// 64-bit FNV-1a, the digest behind inspect's value digests and the outputs' run ids.
#include <cstdint>
#include <string>

namespace wam::io {

inline constexpr std::uint64_t kFnv1aOffset = 0xcbf29ce484222325ull;

inline void fnv1a_mix(std::uint64_t& digest, unsigned char byte) { digest = (digest ^ byte) * 0x100000001b3ull; }

// A digest as 16 lowercase hex digits.
std::string digest_text(std::uint64_t digest);

}  // namespace wam::io
