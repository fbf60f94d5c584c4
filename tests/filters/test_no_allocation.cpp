// A fixed-size predict + update performs no heap allocation, counted by operator new and by
// Eigen (tests/support/counting_allocator.hpp).
#include "support/counting_allocator.hpp"

#include "test_support.hpp"
#include "uavkf/core.hpp"

namespace uavkf {
namespace test_no_allocation {

// Status checks allocate nothing: each test counts the calls that were not accepted.
bool accepted(Status s) { return s == Status::Accepted; }
template <class Report>
bool accepted(const Report& r) {
  return r.status == Status::Accepted;
}

using test::allocations_during;

const ConstantVelocity<2> cv{.q = 0.5};
const Mat<2, 2> R = 0.2 * Mat<2, 2>::Identity();
const Gaussian<Vec<4>> prior{Vec<4>(50.0, 40.0, 1.0, -1.0), Mat<4, 4>::Identity()};

Vec<2> position(int k) { return Vec<2>(50.0 + 0.1 * k, 40.0 - 0.1 * k); }
Vec<2> range_bearing(int k) { return RangeBearing{}(Vec<4>(50.0 + 0.1 * k, 40.0 - 0.1 * k, 1, -1)); }

TEST(NoAllocation, CountingAllocatorSeesHeapUse) {
  // A direct call of the allocation function cannot be elided, unlike a new-expression.
  const long n = allocations_during([](int) { ::operator delete(::operator new(16)); });
  EXPECT_EQ(n, 100);  // proves the replacement is in effect
}

TEST(NoAllocation, CountingSeesEigenHeapUse) {
  MatX m = MatX::Identity(8, 8);
  const long n = allocations_during([&](int) { m = m * m; });  // a dynamic temporary
  EXPECT_GE(n, 100);                                           // proves Eigen's malloc path is watched
}

TEST(NoAllocation, KfPredictUpdate) {
  int refused = 0;
  const Kf kf{cv};
  auto b = prior;
  EXPECT_EQ(allocations_during([&](int k) {
              refused += !accepted(kf.predict(b, 0.1));
              refused += !accepted(kf.update(b, PositionMeasurement<2>{}, position(k), R));
              refused += !accepted(kf.update_sequential(b, PositionMeasurement<2>{}, position(k), R));
            }),
            0);
  EXPECT_EQ(refused, 0);
}

TEST(NoAllocation, EkfAndIteratedEkfWithAutomaticJacobians) {
  int refused = 0;
  const Ekf ekf{cv};
  const Ekf iekf{cv, EkfOptions{.iterations = 3}};
  auto b = prior, c = prior;
  EXPECT_EQ(allocations_during([&](int k) {
              refused += !accepted(ekf.predict(b, 0.1));
              refused += !accepted(ekf.update(b, RangeBearing{}, range_bearing(k), R));
              refused += !accepted(iekf.predict(c, 0.1));
              refused += !accepted(iekf.update(c, RangeBearing{}, range_bearing(k), R));
            }),
            0);
  EXPECT_EQ(refused, 0);
}

TEST(NoAllocation, UkfAndSrUkfWithGate) {
  int refused = 0;
  const Ukf ukf{cv};
  const SrUkf srukf{cv};
  auto b = prior;
  SqrtGaussian<Vec<4>> s{prior.mean, Mat<4, 4>::Identity()};
  ChiSquareGate gate;
  Mat<2, 2> r_eff = R;
  gate(Innovation<2>{Vec<2>::Zero(), R, R, 0.0, 0}, r_eff);  // the quantile is cached after this
  EXPECT_EQ(allocations_during([&](int k) {
              refused += !accepted(ukf.predict(b, 0.1));
              refused += !accepted(ukf.update(b, RangeBearing{}, range_bearing(k), R, gate));
              refused += !accepted(srukf.predict(s, 0.1));
              refused += !accepted(srukf.update(s, RangeBearing{}, range_bearing(k), R, gate));
            }),
            0);
  EXPECT_EQ(refused, 0);
}

// Every robust and adaptive policy, with the KF, EKF and UKF. One warm-up update first: it
// caches the chi-square quantiles (Boost's root finder) and sizes nothing else; the window
// of the covariance matching is allocated in its constructor.
TEST(NoAllocation, RobustAndAdaptivePolicies) {
  int refused = 0;
  const Kf kf{cv};
  const Ekf ekf{cv};
  const Ukf ukf{cv};
  auto a = prior, b = prior, c = prior;
  ChiSquareGate gate;
  HuberWeighting huber;
  StudentTWeighting student;
  FaultNoiseScaling fault;
  SageHusaNoise<2> sage_husa;
  CovarianceMatchingNoise<2> matching;
  VbAdaptiveNoise<2> vb;
  RobustAdaptive<SageHusaNoise<2>, HuberWeighting> robust_adaptive;
  AdaptiveFading<2> fading;
  const PositionMeasurement<2> h;
  auto step = [&](int k) {
    refused += !accepted(kf.predict(a, 0.1));
    refused += !accepted(kf.update(a, h, position(k), R, gate));
    refused += !accepted(kf.update(a, h, position(k), R, huber));
    refused += !accepted(kf.update(a, h, position(k), R, sage_husa));
    refused += !accepted(kf.update(a, h, position(k), R, matching));
    refused += !accepted(ekf.predict(b, 0.1));
    refused += !accepted(ekf.update(b, h, position(k), R, student));
    refused += !accepted(ekf.update(b, h, position(k), R, fault));
    refused += !accepted(ekf.update(b, h, position(k), R, robust_adaptive));
    apply_fading_memory(c, fading.factor());
    refused += !accepted(ukf.predict(c, 0.1));
    refused += !accepted(ukf.update(c, h, position(k), R, vb));
    refused += !accepted(ukf.update(c, h, position(k), R, fading));
  };
  step(0);
  EXPECT_EQ(allocations_during(step), 0);
  EXPECT_EQ(refused, 0);
}

// Sequential rows through every hook: per-row gates and per-row Sage–Husa (one policy
// each), and a consider (projected-gain) update on the EKF.
TEST(NoAllocation, SequentialAdaptiveRowsAndConsiderStates) {
  int refused = 0;
  const Kf kf{cv};
  const Ekf ekf{cv};
  auto a = prior, b = prior;
  std::array<ChiSquareGate, 2> gates;
  std::array<RobustAdaptive<SageHusaNoise<1>, HuberWeighting>, 2> adaptive;
  Consider consider{ChiSquareGate{}, KeepStates<4>{Eigen::Array<bool, 4, 1>(true, true, false, false)}};
  const PositionMeasurement<2> h;
  auto step = [&](int k) {
    refused += !accepted(kf.predict(a, 0.1));
    refused += !accepted(kf.update_sequential(a, h, position(k), R, std::span(gates)));
    refused += !accepted(kf.update_sequential(a, h, position(k), R, std::span(adaptive)));
    refused += !accepted(ekf.predict(b, 0.1));
    refused += !accepted(ekf.update(b, RangeBearing{}, range_bearing(k), R, consider));
  };
  step(0);  // caches the chi-square quantiles
  EXPECT_EQ(allocations_during(step), 0);
  EXPECT_EQ(refused, 0);
}

TEST(NoAllocation, ImmOverKfModes) {
  int refused = 0;
  const Imm imm{std::array{Kf{ConstantVelocity<2>{.q = 0.01}}, Kf{ConstantVelocity<2>{.q = 10.0}}},
                Mat<2, 2>{{0.95, 0.05}, {0.05, 0.95}}};
  auto belief = imm.initial_belief(prior, Vec<2>(0.5, 0.5));
  const PositionMeasurement<2> h;
  EXPECT_EQ(allocations_during([&](int k) {
              refused += !accepted(imm.predict(belief, 0.1));
              refused += !accepted(imm.update(belief, h, position(k), R));
              refused += !accepted(imm.update(belief, h, position(k), std::array{R, Mat<2, 2>(25.0 * R)}));
              (void)belief.combined();
            }),
            0);
  EXPECT_EQ(refused, 0);
}

TEST(NoAllocation, GuaranteedCostKf) {
  int refused = 0;
  UncertainLinearSystem<2, 1, 1> sys;
  sys.A << 0.9, 0.1, 0.0, 0.8;
  sys.C << 1.0, 0.0;
  sys.Q = 0.01 * Mat<2, 2>::Identity();
  sys.R << 0.1;
  sys.H1 << 0.1, 0.0;
  sys.H2 << 0.05;
  sys.E << 1.0, 0.0;
  const GuaranteedCostKf gc{sys};
  auto b = GuaranteedCostBelief<2>::from_prior(Vec<2>(1.0, 0.0), Mat<2, 2>::Identity());
  EXPECT_EQ(allocations_during([&](int k) {
              refused += !accepted(gc.predict(b));
              refused += !accepted(gc.update(b, Vec<1>{0.01 * k}));
            }),
            0);
  EXPECT_EQ(refused, 0);
}

}  // namespace test_no_allocation
}  // namespace uavkf
