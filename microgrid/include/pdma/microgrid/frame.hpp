// Reference-frame transformations between an inverter's d-q frame and the common D-Q frame (Pogaku 2007):
// the inverter frame leads the common frame by delta, T(delta) = [[cos, -sin], [sin, cos]],
// x_DQ = T(delta) x_dq and x_dq = T(delta)^T x_DQ. Templated so the model's automatic differentiation uses them.
#pragma once

#include <cmath>

namespace pdma::microgrid {

/// A d-q (or D-Q) pair.
template <class T> struct Pair {
  T d, q;
};

/// Local (inverter d-q) -> common D-Q: T(delta) x, given cos(delta) and sin(delta).
template <class T> inline Pair<T> to_common(const T& c, const T& s, const T& d, const T& q) {
  return {c * d - s * q, s * d + c * q};
}

/// Common D-Q -> local (inverter d-q): T(delta)^T x, given cos(delta) and sin(delta).
template <class T> inline Pair<T> to_local(const T& c, const T& s, const T& D, const T& Q) {
  return {c * D + s * Q, -s * D + c * Q};
}

/// Complex power v conj(i) of a d-q pair (P = vd id + vq iq, Q = vq id - vd iq, eq. 1): frame invariant.
template <class T> inline Pair<T> power(const Pair<T>& v, const Pair<T>& i) {
  return {v.d * i.d + v.q * i.q, v.q * i.d - v.d * i.q};
}

}  // namespace pdma::microgrid
