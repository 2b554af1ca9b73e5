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

