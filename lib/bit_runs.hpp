// Runs of set bits of a 64-bit mask, shared by the fluid's row passes and the IBM's
// block marks.
#pragma once

#include <cstdint>

namespace lbib {

// Calls fn(b0, len) for each maximal run of set bits [b0, b0 + len) of `bits`, in
// increasing order.
template <class Fn>
inline void for_each_bit_run(uint64_t bits, Fn&& fn) {
  while (bits) {
    const int b0 = __builtin_ctzll(bits);
    const uint64_t from = bits >> b0;
    const int len = ~from ? __builtin_ctzll(~from) : 64 - b0;
    fn(b0, len);
    bits = b0 + len >= 64 ? 0 : bits & ~(((uint64_t(1) << len) - 1) << b0);
  }
}

}  // namespace lbib
