#pragma once
/// On x86-64 with GCC, a hot function marked MAGLEV_TARGET_CLONES is compiled three times, for
/// x86-64-v4 (AVX-512; GCC 12 and later), for AVX2 and for the baseline, and the loader picks
/// the one the CPU runs (GNU ifunc). Without FMA contraction (-ffp-contract=off) and without
/// reassociation the clones compute the same bits.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 12
#define MAGLEV_TARGET_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#elif defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
// GCC before 12 does not take arch= in target_clones.
#define MAGLEV_TARGET_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MAGLEV_TARGET_CLONES
#endif


#include <bit>
#include <cstdint>

namespace maglev {

/// Sign-clearing mask of a double's bit pattern, and +inf's pattern. For doubles >= 0 the IEEE
/// order is the order of their patterns as unsigned integers, and every NaN with its sign
/// cleared lies above +inf: so "NaN or |x| > b" is magnitudeBits(x) > magnitudeBits(b), and
/// "NaN or infinite" is magnitudeBits(x) >= kInfBits, tests that vectorise as integer maxima.
inline constexpr std::uint64_t kMagnitudeMask = 0x7fffffffffffffffULL;
inline constexpr std::uint64_t kInfBits = 0x7ff0000000000000ULL;
[[gnu::always_inline]] inline std::uint64_t magnitudeBits(double x) {
  return std::bit_cast<std::uint64_t>(x) & kMagnitudeMask;
}

}  // namespace maglev
