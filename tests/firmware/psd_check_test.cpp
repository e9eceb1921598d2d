#include "firmware/psd_check.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace tether::fw {
namespace {

using Mat4 = Eigen::Matrix4d;
using Vec4 = Eigen::Vector4d;

// C = S^-1 P S^-1 computed exactly as Estimator::repair_psd does.
Mat4 correlation_of(const Mat4& P) {
  Vec4 inv;
  for (int i = 0; i < 4; ++i) {
    const double sd = std::sqrt(std::max(P(i, i), 0.0));
    inv(i) = sd > 0.0 ? 1.0 / sd : 0.0;
  }
  return inv.asDiagonal() * P * inv.asDiagonal();
}

// A random orthogonal 4x4 (QR of a Gaussian matrix).
Mat4 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Mat4 g;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) g(i, j) = n(rng);
  return Eigen::HouseholderQR<Mat4>(g).householderQ() * Mat4::Identity();
}

// Q diag(lambda) Q^T, symmetrised, scaled by variances 20 decades apart like the estimator's.
Mat4 covariance_with(std::mt19937_64& rng, const Vec4& lambda, bool wide_scales) {
  const Mat4 Q = random_rotation(rng);
  Mat4 P = Q * lambda.asDiagonal() * Q.transpose();
  if (wide_scales) {
    const Vec4 s(1e-8, 1e-4, 1e-2, 3e2);
    P = s.asDiagonal() * P * s.asDiagonal();
  }
  return 0.5 * (P + P.transpose());
}

struct Tally {
  int fast_accepts = 0;
  int reference_accepts = 0;
  int cases = 0;
};

void check_agrees(const Mat4& C, Tally& t) {
  ++t.cases;
  const bool fast = correlation_surely_pd(C);
  const bool ref = correlation_pivots_ok(C, 1e-12);
  if (fast) {
    ++t.fast_accepts;
    // Never accepts what the reference rejects, even at tolerance 0.
    ASSERT_TRUE(ref) << C;
    ASSERT_TRUE(correlation_pivots_ok(C, 0.0)) << C;
    ASSERT_GT(Eigen::SelfAdjointEigenSolver<Mat4>(C).eigenvalues().minCoeff(), 0.0) << C;
  }
  if (ref) ++t.reference_accepts;
}

TEST(PsdCheck, FastCheckAcceptsClearlyPositiveDefiniteCorrelations) {
  EXPECT_TRUE(correlation_surely_pd(Mat4::Identity()));
  Mat4 C = Mat4::Constant(0.99);
  C.diagonal().setOnes();
  EXPECT_TRUE(correlation_surely_pd(C));  // eigenvalues 3.97 and 0.01
  EXPECT_TRUE(correlation_pivots_ok(C, 1e-12));
}

TEST(PsdCheck, FastCheckRejectsSingularIndefiniteAndNonFinite) {
  Mat4 C = Mat4::Ones();  // rank 1: reference accepts (pivots 0), fast cannot prove it
  EXPECT_FALSE(correlation_surely_pd(C));
  Mat4 D = Mat4::Identity();
  D(1, 0) = D(0, 1) = 1.0 + 1e-9;  // indefinite 2x2 block
  EXPECT_FALSE(correlation_surely_pd(D));
  EXPECT_FALSE(correlation_pivots_ok(D, 1e-12));
  Mat4 Z = Mat4::Zero();  // every variance 0: left to the reference
  EXPECT_FALSE(correlation_surely_pd(Z));
  Mat4 N = Mat4::Identity();
  N(2, 1) = std::nan("");
  EXPECT_FALSE(correlation_surely_pd(N));
  N(2, 1) = INFINITY;
  EXPECT_FALSE(correlation_surely_pd(N));
  Mat4 W = Mat4::Identity();
  W(3, 3) = 1.0 + 1e-9;  // not a unit diagonal: outside the proof's premises
  EXPECT_FALSE(correlation_surely_pd(W));
}

TEST(PsdCheck, FastCheckReadsOnlyTheLowerTriangleLikeEigen) {
  Mat4 C = Mat4::Identity();
  C(0, 3) = 5.0;  // upper triangle ignored by both
  EXPECT_TRUE(correlation_surely_pd(C));
  EXPECT_TRUE(correlation_pivots_ok(C, 1e-12));
  C(3, 0) = 5.0;
  EXPECT_FALSE(correlation_surely_pd(C));
  EXPECT_FALSE(correlation_pivots_ok(C, 1e-12));
}

TEST(PsdCheck, FastCheckNeverAcceptsWhatEigenLdltRejectsOnRandomMatrices) {
  std::mt19937_64 rng(20261217);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Tally well, near, indef;
  for (int n = 0; n < 20000; ++n) {
    const bool wide = n % 2 == 0;
    // Well conditioned: eigenvalues in [1e-3, 1].
    Vec4 l;
    for (int i = 0; i < 4; ++i) l(i) = std::pow(10.0, -3.0 * u(rng));
    check_agrees(correlation_of(covariance_with(rng, l, wide)), well);
    // Near-singular and singular: the smallest eigenvalue 10^-(6..18) of the largest, or 0.
    for (int i = 0; i < 4; ++i) l(i) = u(rng) + 1e-3;
    l(n % 4) = n % 7 == 0 ? 0.0 : std::pow(10.0, -6.0 - 12.0 * u(rng)) * l.maxCoeff();
    check_agrees(correlation_of(covariance_with(rng, l, wide)), near);
    // Indefinite: one eigenvalue -10^-(1..16).
    l(n % 4) = -std::pow(10.0, -1.0 - 15.0 * u(rng));
    check_agrees(correlation_of(covariance_with(rng, l, wide)), indef);
    if (HasFatalFailure()) return;
  }
  // The fast check does its job in the ordinary case and falls back near the boundary.
  EXPECT_EQ(well.fast_accepts, well.cases);
  EXPECT_GT(near.fast_accepts, 0);
  EXPECT_LT(near.fast_accepts, near.reference_accepts);
  EXPECT_GT(indef.cases - indef.reference_accepts, 0);  // the reference rejects some of them
  RecordProperty("near_fast_accepts", near.fast_accepts);
  RecordProperty("near_reference_accepts", near.reference_accepts);
}

// Correlation pairs at |rho| -> 1 (the estimator's 2x2 blocks that rounding pushes past 1).
TEST(PsdCheck, FastCheckNeverAcceptsCorrelationsAtOrPastOne) {
  Tally t;
  for (int e = 0; e <= 17; ++e) {
    for (const double sign : {1.0, -1.0}) {
      for (const double past : {-1.0, 0.0, 1.0}) {
        Mat4 C = Mat4::Identity();
        const double rho = sign * (1.0 + past * std::pow(10.0, -e));
        C(1, 0) = C(0, 1) = rho;
        C(3, 2) = C(2, 3) = 0.5;
        check_agrees(C, t);
        if (HasFatalFailure()) return;
        if (past >= 0.0) {
          EXPECT_FALSE(correlation_surely_pd(C)) << rho;
        }
      }
    }
  }
}

// The check on the covariance itself (before C is formed): never accepts a P whose computed
// correlation matrix the reference rejects, even at tolerance 0; accepts the ordinary ones.
struct CovTally {
  int accepts = 0;
  int cases = 0;
};

void check_covariance(const Mat4& P, CovTally& t) {
  ++t.cases;
  if (!covariance_surely_pd(P)) return;
  ++t.accepts;
  const Mat4 C = correlation_of(P);
  ASSERT_TRUE(correlation_pivots_ok(C, 0.0)) << P;
  ASSERT_GT(Eigen::SelfAdjointEigenSolver<Mat4>(C).eigenvalues().minCoeff(), 0.0) << P;
}

TEST(PsdCheck, CovarianceCheckNeverAcceptsWhatEigenLdltRejectsOnRandomCovariances) {
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  CovTally well, near, indef, scaled;
  for (int n = 0; n < 20000; ++n) {
    const bool wide = n % 2 == 0;
    Vec4 l;
    for (int i = 0; i < 4; ++i) l(i) = std::pow(10.0, -3.0 * u(rng));
    check_covariance(covariance_with(rng, l, wide), well);
    for (int i = 0; i < 4; ++i) l(i) = u(rng) + 1e-3;
    l(n % 4) = n % 7 == 0 ? 0.0 : std::pow(10.0, -6.0 - 12.0 * u(rng)) * l.maxCoeff();
    check_covariance(covariance_with(rng, l, wide), near);
    l(n % 4) = -std::pow(10.0, -1.0 - 15.0 * u(rng));
    check_covariance(covariance_with(rng, l, wide), indef);
    // Variances 10^-140 .. 10^140 apart, near-singular: the scaling is what the check skips.
    for (int i = 0; i < 4; ++i) l(i) = u(rng) + 1e-3;
    l(n % 4) = std::pow(10.0, -9.0 - 6.0 * u(rng)) * l.maxCoeff();
    const Mat4 Q = random_rotation(rng);
    Mat4 P = Q * l.asDiagonal() * Q.transpose();
    Vec4 sc;
    for (int i = 0; i < 4; ++i) sc(i) = std::pow(10.0, 70.0 * (2.0 * u(rng) - 1.0));
    P = sc.asDiagonal() * P * sc.asDiagonal();
    check_covariance(0.5 * (P + P.transpose()), scaled);
    if (HasFatalFailure()) return;
  }
  EXPECT_EQ(well.accepts, well.cases);  // the ordinary case never falls back
  EXPECT_GT(near.accepts, 0);
  EXPECT_LT(near.accepts, near.cases);
  EXPECT_LT(indef.accepts, indef.cases);
  EXPECT_GT(scaled.accepts, 0);
  RecordProperty("near_accepts", near.accepts);
  RecordProperty("scaled_accepts", scaled.accepts);
}

TEST(PsdCheck, CovarianceCheckRefusesOutOfRangeOrNonFiniteEntries) {
  const Mat4 I = Mat4::Identity();
  EXPECT_TRUE(covariance_surely_pd(I));
  Mat4 P = I;
  P(2, 2) = 1e-160;  // below 2^-500: not judged here (the check on C decides)
  EXPECT_FALSE(covariance_surely_pd(P));
  P = I;
  P(1, 1) = 1e160;
  EXPECT_FALSE(covariance_surely_pd(P));
  P = I;
  P(3, 3) = 0.0;
  EXPECT_FALSE(covariance_surely_pd(P));
  P = I;
  P(3, 1) = std::nan("");
  EXPECT_FALSE(covariance_surely_pd(P));
  P = I;
  P(3, 1) = 1e300;  // the factorization overflows
  EXPECT_FALSE(covariance_surely_pd(P));
  P = I;
  P(1, 0) = 1.0;  // singular (correlation exactly 1)
  EXPECT_FALSE(covariance_surely_pd(P));
  P(1, 0) = 1.0 - 1e-13;  // positive definite, but inside the shift's margin
  EXPECT_FALSE(covariance_surely_pd(P));
  P(1, 0) = 1.0 - 1e-9;
  EXPECT_TRUE(covariance_surely_pd(P));
  P(0, 1) = 7.0;  // the upper triangle is not read
  EXPECT_TRUE(covariance_surely_pd(P));
}

}  // namespace
}  // namespace tether::fw
