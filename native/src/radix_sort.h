#pragma once
// The spatial orders of the closest-point search (the scan's triangles and the queries, each
// along a Morton curve): the curve's codes, and a parallel radix sort of 64-bit words by some
// of their bits. Private to the core's sources.

#include <omp.h>

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace mimic::detail {

/// The 10 low bits of x spread out to every third bit: one axis of a 30-bit Morton code (axis
/// k's shifted left by k).
inline std::uint32_t morton_axis(std::uint32_t x) {
  x &= 0x3ffu;
  x = (x | (x << 16)) & 0x030000ffu;
  x = (x | (x << 8)) & 0x0300f00fu;
  x = (x | (x << 4)) & 0x030c30c3u;
  x = (x | (x << 2)) & 0x09249249u;
  return x;
}

/// Sorts key[0, n) by bits [low, low + passes * digit_bits) of each word, stably (words equal
/// there keep their order), least significant digit first; scratch holds n words. On return
/// `key` points at the sorted words, which may be scratch's (the two pointers are swapped).
/// Each thread counts and moves its own block of words, behind the blocks before it, so the
/// result does not depend on the number of threads. Call from outside a parallel region.
inline void radix_sort(std::uint64_t*& key, std::uint64_t*& scratch, size_t n, int low, int passes,
                       int digit_bits) {
  const size_t digits = size_t{1} << digit_bits;
  std::vector<std::vector<size_t>> at;
#pragma omp parallel
  {
#pragma omp single
    at.resize(static_cast<size_t>(omp_get_num_threads()));
    const auto me = static_cast<size_t>(omp_get_thread_num());
    const size_t threads = at.size();
    const size_t k0 = n * me / threads, k1 = n * (me + 1) / threads;
    std::vector<size_t>& mine = at[me];
    for (int pass = 0; pass < passes; ++pass) {
      const int shift = low + digit_bits * pass;
      mine.assign(digits, 0);
      for (size_t k = k0; k < k1; ++k) ++mine[(key[k] >> shift) & (digits - 1)];
#pragma omp barrier
#pragma omp single
      {
        size_t sum = 0;
        for (size_t d = 0; d < digits; ++d) {
          for (auto& counts : at) {
            const size_t c = counts[d];
            counts[d] = sum;
            sum += c;
          }
        }
      }
      for (size_t k = k0; k < k1; ++k) scratch[mine[(key[k] >> shift) & (digits - 1)]++] = key[k];
#pragma omp barrier
#pragma omp single
      std::swap(key, scratch);
    }
  }
}

}  // namespace mimic::detail
