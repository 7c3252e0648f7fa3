// OpenMP versions of the serial N_Vector operations that ERKStep and CVODE spend their
// time in (ode.hpp, use_threaded_ops). Element-wise operations give the same bits for any
// thread count (each entry is computed alone, with the serial vector's special cases of
// N_VLinearSum); the sums (dot product, weighted root-mean-square norm) add fixed blocks
// of kBlock entries, then the blocks in order, so they too are the same for any thread
// count (they differ from the serial vector's single running sum by round-off). Below
// kThreadedMin entries everything runs on the calling thread: a fork/join would cost more.
// Thread scaling: docs/performance.md, "Threads".
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <nvector/nvector_serial.h>

#include "integrators/ode.hpp"

namespace spmode::ode {

namespace {

constexpr sunindextype kThreadedMin = 1 << 15;  // entries; below, one thread
constexpr sunindextype kBlock = 1 << 12;        // entries per partial sum

inline sunindextype length(N_Vector v) { return NV_LENGTH_S(v); }
inline realtype* data(N_Vector v) { return NV_DATA_S(v); }

// Applies f(i) for every entry, on the team when the vector is long enough.
template <class F>
inline void for_each_entry(sunindextype n, F&& f) {
#pragma omp parallel for if (n >= kThreadedMin) schedule(static)
  for (sunindextype i = 0; i < n; ++i) f(i);
}

// Sum of term(i) over [0, n): per block of kBlock entries in index order, then the block
// sums in order (the same bits whatever the thread count).
template <class Term>
realtype blocked_sum(sunindextype n, Term&& term) {
  const sunindextype blocks = (n + kBlock - 1) / kBlock;
  if (blocks <= 1) {
    realtype s = 0.0;
    for (sunindextype i = 0; i < n; ++i) s += term(i);
    return s;
  }
  static thread_local std::vector<realtype> partial;
  if (partial.size() < static_cast<std::size_t>(blocks)) partial.resize(static_cast<std::size_t>(blocks));
  realtype* p = partial.data();
#pragma omp parallel for if (n >= kThreadedMin) schedule(static)
  for (sunindextype b = 0; b < blocks; ++b) {
    const sunindextype end = std::min(n, (b + 1) * kBlock);
    realtype s = 0.0;
    for (sunindextype i = b * kBlock; i < end; ++i) s += term(i);
    p[b] = s;
  }
  realtype s = 0.0;
  for (sunindextype b = 0; b < blocks; ++b) s += p[b];
  return s;
}

// z = a x + b y, with the serial vector's special cases (the same bits as N_VLinearSum_Serial
// entry by entry).
void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const realtype* xd = data(x);
  const realtype* yd = data(y);
  realtype* zd = data(z);
  const sunindextype n = length(x);
  if (a == 1.0 && b == 1.0) return for_each_entry(n, [=](sunindextype i) { zd[i] = xd[i] + yd[i]; });
  if (a == 1.0 && b == -1.0) return for_each_entry(n, [=](sunindextype i) { zd[i] = xd[i] - yd[i]; });
  if (a == -1.0 && b == 1.0) return for_each_entry(n, [=](sunindextype i) { zd[i] = yd[i] - xd[i]; });
  if (a == 1.0) return for_each_entry(n, [=](sunindextype i) { zd[i] = b * yd[i] + xd[i]; });
  if (b == 1.0) return for_each_entry(n, [=](sunindextype i) { zd[i] = a * xd[i] + yd[i]; });
  if (a == -1.0) return for_each_entry(n, [=](sunindextype i) { zd[i] = b * yd[i] - xd[i]; });
  if (b == -1.0) return for_each_entry(n, [=](sunindextype i) { zd[i] = a * xd[i] - yd[i]; });
  if (a == b) return for_each_entry(n, [=](sunindextype i) { zd[i] = a * (xd[i] + yd[i]); });
  if (a == -b) return for_each_entry(n, [=](sunindextype i) { zd[i] = a * (xd[i] - yd[i]); });
  for_each_entry(n, [=](sunindextype i) { zd[i] = a * xd[i] + b * yd[i]; });
}

void set_const(realtype c, N_Vector z) {
  realtype* zd = data(z);
  for_each_entry(length(z), [=](sunindextype i) { zd[i] = c; });
}

void prod(N_Vector x, N_Vector y, N_Vector z) {
  const realtype *xd = data(x), *yd = data(y);
  realtype* zd = data(z);
  for_each_entry(length(x), [=](sunindextype i) { zd[i] = xd[i] * yd[i]; });
}

void div(N_Vector x, N_Vector y, N_Vector z) {
  const realtype *xd = data(x), *yd = data(y);
  realtype* zd = data(z);
  for_each_entry(length(x), [=](sunindextype i) { zd[i] = xd[i] / yd[i]; });
}

void scale(realtype c, N_Vector x, N_Vector z) {
  const realtype* xd = data(x);
  realtype* zd = data(z);
  for_each_entry(length(x), [=](sunindextype i) { zd[i] = c * xd[i]; });
}

void abs_value(N_Vector x, N_Vector z) {
  const realtype* xd = data(x);
  realtype* zd = data(z);
  for_each_entry(length(x), [=](sunindextype i) { zd[i] = std::abs(xd[i]); });
}

void inv(N_Vector x, N_Vector z) {
  const realtype* xd = data(x);
  realtype* zd = data(z);
  for_each_entry(length(x), [=](sunindextype i) { zd[i] = 1.0 / xd[i]; });
}

void add_const(N_Vector x, realtype b, N_Vector z) {
  const realtype* xd = data(x);
  realtype* zd = data(z);
  for_each_entry(length(x), [=](sunindextype i) { zd[i] = xd[i] + b; });
}

realtype dot_prod(N_Vector x, N_Vector y) {
  const realtype *xd = data(x), *yd = data(y);
  return blocked_sum(length(x), [=](sunindextype i) { return xd[i] * yd[i]; });
}

realtype wsqr_sum(N_Vector x, N_Vector w) {
  const realtype *xd = data(x), *wd = data(w);
  return blocked_sum(length(x), [=](sunindextype i) {
    const realtype p = xd[i] * wd[i];
    return p * p;
  });
}

realtype wrms_norm(N_Vector x, N_Vector w) {
  return std::sqrt(wsqr_sum(x, w) / static_cast<realtype>(length(x)));
}

realtype max_norm(N_Vector x) {
  const realtype* xd = data(x);
  const sunindextype n = length(x);
  realtype m = 0.0;
#pragma omp parallel for if (n >= kThreadedMin) schedule(static) reduction(max : m)
  for (sunindextype i = 0; i < n; ++i) m = std::max(m, std::abs(xd[i]));
  return m;
}

// z = sum_j c_j X_j, accumulated in j order per entry: the same bits as SUNDIALS' fallback
// (N_VScale, then N_VLinearSum(c_j, X_j, 1, z, z) for each j), in one pass over memory.
int linear_combination(int nvec, realtype* c, N_Vector* X, N_Vector z) {
  realtype* zd = data(z);
  const sunindextype n = length(z);
  if (nvec == 1) {
    scale(c[0], X[0], z);
    return 0;
  }
  std::vector<const realtype*> xs(static_cast<std::size_t>(nvec));
  for (int j = 0; j < nvec; ++j) xs[static_cast<std::size_t>(j)] = data(X[j]);
  const realtype* const* xp = xs.data();
  for_each_entry(n, [=](sunindextype i) {
    realtype s = c[0] * xp[0][i];
    for (int j = 1; j < nvec; ++j) s = c[j] == 1.0 ? xp[j][i] + s : c[j] == -1.0 ? s - xp[j][i] : c[j] * xp[j][i] + s;
    zd[i] = s;
  });
  return 0;
}

}  // namespace

void use_threaded_ops(N_Vector v) {
  N_Vector_Ops ops = v->ops;
  ops->nvlinearsum = linear_sum;
  ops->nvconst = set_const;
  ops->nvprod = prod;
  ops->nvdiv = div;
  ops->nvscale = scale;
  ops->nvabs = abs_value;
  ops->nvinv = inv;
  ops->nvaddconst = add_const;
  ops->nvdotprod = dot_prod;
  ops->nvmaxnorm = max_norm;
  ops->nvwrmsnorm = wrms_norm;
  ops->nvwsqrsumlocal = wsqr_sum;
  ops->nvdotprodlocal = dot_prod;
  ops->nvmaxnormlocal = max_norm;
  ops->nvlinearcombination = linear_combination;
}

}  // namespace spmode::ode
