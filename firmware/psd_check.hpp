// Positive semi-definiteness checks of the estimator's 4x4 (5x5 with the torque scale)
// correlation matrix C = S^-1 P S^-1
// (S = diag sqrt P_ii; firmware/estimator.hpp, "PSD repair"). Pure, header-only, no heap.
//
// correlation_pivots_ok(C, tol): the reference check. Eigen's pivoting LDLT of C succeeds
// (info() == Success) and every pivot D_k >= -tol. The estimator repairs P when it is false.
//
// correlation_surely_pd(C): a cheap sufficient condition for the reference check, never a
// substitute for it: true only when correlation_pivots_ok(C, tol) is certainly true for any
// tol >= 0; false means "not proven", and the caller then runs the reference check. So the
// decision (repair or not) and the repaired matrix are exactly the reference's.
//   Both read only C's lower triangle (C computed as S^-1 P S^-1 need not be bitwise symmetric;
//   Eigen's LDLT takes the symmetric matrix of the lower triangle, and so does this check).
//   Conditions: every C_ij (i >= j) finite, 0 < C_ii <= 1 + 1e-12 (so tr C <= n (1 + 1e-12)), and the
//   unpivoted floating-point Cholesky of fl(C - s I), s = kShift = 1e-12, runs to completion
//   (every pivot > 0, no NaN).
//   Why it never accepts what the reference rejects (u = 2^-53, gamma_k = k u / (1 - k u),
//   n = 4 or 5; N. J. Higham, Accuracy and Stability of Numerical Algorithms, 2nd ed., SIAM 2002,
//   Thm. 10.3 and 10.7; S. M. Rump, "Verification of positive definiteness", BIT 46 (2006) 433):
//   1. Rump's Cholesky test: the computed factor R of fl(C - s I) satisfies
//      R^T R = C - s I + E with ||E||_2 <= gamma_{n+1} (tr C + n s) / (1 - 2 gamma_{n+1})
//      + O(underflow) (the subtraction's rounding included), so
//      lambda_min(C) >= s - ||E||_2 >= 1e-12 - 3.4e-15 (n = 5; 2.3e-15 for 4) > 9.9e-13.
//   2. Demmel's condition (Higham Thm. 10.7): floating-point Cholesky, and so LDLT (the same
//      recurrences without the square roots; the backward error bound
//      L D L^T = A + E, |E| <= gamma_{n+1} |L| |D| |L^T| is the same), of any symmetric A runs
//      to completion with positive pivots when lambda_min(H) > n gamma_{n+1} / (1 - n gamma_{n+1})
//      (~3.3e-15 for n = 5), H = diag(A)^-1/2 A diag(A)^-1/2. Eigen's pivoting LDLT of C is, arithmetic for
//      arithmetic, the unpivoted LDLT of Pi C Pi^T for the permutation Pi it ends up choosing;
//      Pi C Pi^T has C's eigenvalues and its H has lambda_min(H) >= lambda_min(C) / max C_ii
//      >= 9.9e-13 / (1 + 1e-12), far above 3.3e-15. So every Eigen pivot is > 0 (never a zero
//      pivot, so info() == Success) and >= -tol.
//   Entries of C are O(1) and the accepted pivots >= ~1e-12, so underflow adds at most a few
//   multiples of 2^-1074 to E. tests/firmware/psd_check_test.cpp compares both checks on random,
//   near-singular, singular and indefinite matrices.
#pragma once

#include <Eigen/Dense>
#include <cmath>

namespace tether::fw {

template <int N>
inline bool correlation_pivots_ok(const Eigen::Matrix<double, N, N>& C, double tol) {
  const Eigen::LDLT<Eigen::Matrix<double, N, N>> ldlt(C);
  return ldlt.info() == Eigen::Success && (ldlt.vectorD().array() >= -tol).all();
}

template <int N>
inline bool correlation_surely_pd(const Eigen::Matrix<double, N, N>& C) {
  constexpr double kShift = 1e-12;
  constexpr double kDiagMax = 1.0 + 1e-12;
  double r[N][N];
  for (int j = 0; j < N; ++j) {
    const double cjj = C(j, j);
    if (!(cjj > 0.0 && cjj <= kDiagMax)) return false;  // NaN fails too
    double d = cjj - kShift;
    for (int k = 0; k < j; ++k) d -= r[k][j] * r[k][j];
    if (!(d > 0.0)) return false;
    const double rjj = std::sqrt(d);
    r[j][j] = rjj;
    for (int i = j + 1; i < N; ++i) {
      double a = C(i, j);  // the lower triangle, the part Eigen's LDLT reads
      if (!std::isfinite(a)) return false;
      for (int k = 0; k < j; ++k) a -= r[k][j] * r[k][i];
      r[j][i] = a / rjj;
    }
  }
  return true;
}

// covariance_surely_pd(P): the same kind of sufficient condition read on the covariance P
// itself, before C is formed (the estimator forms C only when it fails): true only when
// correlation_pivots_ok(C, tol) is certainly true for any tol >= 0, where C is the correlation
// matrix the estimator computes from P, C_ij = fl(fl(inv_i P_ij) inv_j),
// inv_i = fl(1 / fl(sqrt P_ii)) (Estimator::repair_psd). It saves the square roots and the
// divisions of the scaling on the common path (no repair), which the check on C waits for.
//   Reads P's lower triangle only. Conditions: every P_ii in [2^-500, 2^500], every P_ij
//   (i > j) finite, and the unpivoted floating-point Cholesky of A = fl(P - s diag P)
//   (A_ii = fl(P_ii - fl(s P_ii)), A_ij = P_ij; s = kShift = 1e-12) runs to completion (every
//   pivot > 0, no NaN or inf).
//   Why it never accepts what the reference rejects (S = diag(sqrt P_ii) exact, C* = S^-1 P S^-1
//   the exact correlation matrix of P's lower triangle, unit diagonal):
//   1. Higham Thm. 10.3 componentwise: R^T R = A + E, |E| <= gamma_{n+1} |R^T| |R|. S^-1 (A + E)
//      S^-1 = (R S^-1)^T (R S^-1) is positive semi-definite, and
//      ||S^-1 E S^-1||_2 <= gamma_{n+1} || (|R| S^-1)^T (|R| S^-1) ||_2 <= gamma_{n+1} tr(...)
//      = gamma_{n+1} sum_i (R^T R)_ii / P_ii <= gamma_{n+1} sum_i A_ii / ((1 - gamma_{n+1}) P_ii)
//      <= n gamma_{n+1} (1 + 2u) / (1 - gamma_{n+1}) < 3.4e-15 (n = 5; diagonal of |R^T||R| =
//      that of R^T R, and (R^T R)_ii <= A_ii / (1 - gamma_{n+1}) from the same bound).
//      S^-1 A S^-1 = C* - s I + D with D diagonal, |D_ii| <= u (1 + s) (the two roundings of
//      A_ii), so lambda_min(C*) >= s - 3.4e-15 - 1.2e-16 > 9.96e-13.
//   2. C* is then positive definite with unit diagonal, so |C*_ij| <= 1, and the computed C is
//      C*_ij (1 + eta_ij), |eta_ij| <= 6.1 u (sqrt, division and two products, each one
//      rounding): ||C - C*||_2 <= ||C - C*||_F <= n 6.1 u < 3.4e-15, lambda_min(C) > 9.9e-13,
//      0 < C_ii <= 1 + 7u.
//   3. Demmel's condition as in correlation_surely_pd's step 2: every pivot of Eigen's LDLT of C
//      is > 0, so the reference check passes.
//   P_ii in [2^-500, 2^500] keeps every intermediate of the factorization far from overflow and
//   puts gradual underflow's absolute errors (a few 2^-1074 per operation, at most 2^-574 after
//   scaling by S^-1) far below the margins. tests/firmware/psd_check_test.cpp checks it against
//   the reference on random, badly scaled, near-singular, singular and indefinite covariances.
template <int N>
inline bool covariance_surely_pd(const Eigen::Matrix<double, N, N>& P) {
  constexpr double kShift = 1e-12;
  constexpr double kDiagMin = 0x1p-500;
  constexpr double kDiagMax = 0x1p500;
  double r[N][N];
  for (int j = 0; j < N; ++j) {
    const double pjj = P(j, j);
    if (!(pjj >= kDiagMin && pjj <= kDiagMax)) return false;  // NaN fails too
    double d = pjj - kShift * pjj;
    for (int k = 0; k < j; ++k) d -= r[k][j] * r[k][j];
    if (!(d > 0.0)) return false;  // NaN and -inf fail
    const double rjj = std::sqrt(d);
    r[j][j] = rjj;
    for (int i = j + 1; i < N; ++i) {
      double a = P(i, j);  // the lower triangle
      if (!std::isfinite(a)) return false;
      for (int k = 0; k < j; ++k) a -= r[k][j] * r[k][i];
      r[j][i] = a / rjj;  // an overflow here ends as d = -inf or NaN in a later column
    }
  }
  return true;
}

// The 4x4 forms (any 4x4 expression converts).
inline bool correlation_pivots_ok(const Eigen::Matrix4d& C, double tol) {
  return correlation_pivots_ok<4>(C, tol);
}
inline bool correlation_surely_pd(const Eigen::Matrix4d& C) { return correlation_surely_pd<4>(C); }

}  // namespace tether::fw
