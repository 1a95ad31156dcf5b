// Jacobi-preconditioned conjugate gradients on the PPE matrix in CSR form
// (off-diagonal entries in col/val, the diagonal apart). The matrix is
// symmetric positive definite, so CG applies; the start vector is the previous
// pressure (warm start).
#pragma once
#include "exec/hd.hpp"

namespace mps {

struct CsrMatrix {
  const int* row_ptr;
  const int* col;
  const real* val;
  const real* diag;
};

struct SolveInfo {
  int iterations = 0;
  real residual = 0;  // final ||b - A x|| / ||b||
  bool converged = true;
};

namespace pcg_detail {
struct Pair {
  real a, b;
};
struct AddPair {
  MPS_HD Pair operator()(Pair x, Pair y) const { return {x.a + y.a, x.b + y.b}; }
};
struct Add {
  MPS_HD real operator()(real x, real y) const { return x + y; }
};
// y = A x
struct SpMV {
  CsrMatrix A;
  const real* x;
  real* y;
  MPS_HD void operator()(int i) const {
    real s = A.diag[i] * x[i];
    for (int k = A.row_ptr[i]; k < A.row_ptr[i + 1]; ++k) s += A.val[k] * x[A.col[k]];
    y[i] = s;
  }
};
// r = b - A x; z = r / diag; p = z
struct Start {
  CsrMatrix A;
  const real* b;
  const real* x;
  real *r, *z, *p;
  MPS_HD void operator()(int i) const {
    real s = A.diag[i] * x[i];
    for (int k = A.row_ptr[i]; k < A.row_ptr[i + 1]; ++k) s += A.val[k] * x[A.col[k]];
    r[i] = b[i] - s;
    z[i] = r[i] / A.diag[i];
    p[i] = z[i];
  }
};
struct Dot {
  const real *u, *v;
  MPS_HD real operator()(int i) const { return u[i] * v[i]; }
};
// x += alpha p; r -= alpha q; z = r / diag; returns (r.r, r.z) through DotRZ
struct Update {
  const real* diag;
  const real *p, *q;
  real alpha;
  real *x, *r, *z;
  MPS_HD void operator()(int i) const {
    x[i] += alpha * p[i];
    r[i] -= alpha * q[i];
    z[i] = r[i] / diag[i];
  }
};
struct DotRZ {
  const real *r, *z;
  MPS_HD Pair operator()(int i) const { return {r[i] * r[i], r[i] * z[i]}; }
};
struct Zero {
  real* x;
  MPS_HD void operator()(int i) const { x[i] = 0; }
};
struct Direction {
  const real* z;
  real beta;
  real* p;
  MPS_HD void operator()(int i) const { p[i] = z[i] + beta * p[i]; }
};
}  // namespace pcg_detail

template <class Exec>
class Pcg {
 public:
  using vec = typename Exec::template vector<real>;

  SolveInfo solve(const CsrMatrix& A, const real* b, real* x, int n, real tol, int max_iter) {
    using namespace pcg_detail;
    if (int(r_.size()) < n) {
      r_.resize(n); z_.resize(n); p_.resize(n); q_.resize(n);
    }
    real *r = r_.data(), *z = z_.data(), *p = p_.data(), *q = q_.data();
    SolveInfo info;
    const real bb = Exec::reduce(n, real(0), Dot{b, b}, Add{});
    if (bb == 0) {  // nothing drives the pressure: P = 0
      Exec::for_each(n, Zero{x});
      return info;
    }
    Exec::for_each(n, Start{A, b, x, r, z, p});
    Pair rz = Exec::reduce(n, Pair{0, 0}, DotRZ{r, z}, AddPair{});
    const real stop = tol * tol * bb;
    while (rz.a > stop && info.iterations < max_iter) {
      Exec::for_each(n, SpMV{A, p, q});
      const real pq = Exec::reduce(n, real(0), Dot{p, q}, Add{});
      Exec::for_each(n, Update{A.diag, p, q, rz.b / pq, x, r, z});
      const Pair next = Exec::reduce(n, Pair{0, 0}, DotRZ{r, z}, AddPair{});
      Exec::for_each(n, Direction{z, next.b / rz.b, p});
      rz = next;
      ++info.iterations;
    }
    info.residual = sqrt(rz.a / bb);
    info.converged = rz.a <= stop;
    return info;
  }

 private:
  vec r_, z_, p_, q_;
};

}  // namespace mps
