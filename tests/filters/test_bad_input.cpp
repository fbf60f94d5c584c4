// Bad input never crashes and never corrupts: NaN/Inf or wrong-sized measurements, invalid
// time steps, a belief or process noise that is no covariance and a non-positive-definite S
// give a status and leave the belief bit-identical.
#include <limits>
#include <tuple>

#include "filters/filter_cases.hpp"

namespace uavkf {
namespace test_bad_input {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

template <class C>
class BadInput : public test::FilterTest<C> {
 protected:
  using Z = typename test::FilterTest<C>::Z;
  using R = typename test::FilterTest<C>::R;
  const typename C::Belief original = this->belief;

  void expect_untouched() const {
    EXPECT_EQ(this->belief.mean, original.mean);
    EXPECT_EQ(this->belief.covariance(), original.covariance());
  }
  void expect_update_status(const Z& zz, const R& rr, Status expected) {
    EXPECT_EQ(this->filter.update(this->belief, this->h, zz, rr).status, expected);
    expect_untouched();
    EXPECT_EQ(this->filter.update_sequential(this->belief, this->h, zz, rr).status, expected);
    expect_untouched();
  }
};
TYPED_TEST_SUITE(BadInput, test::FilterCases, test::CaseNames);

TYPED_TEST(BadInput, NanOrInfMeasurementIsInvalidInput) {
  for (double bad : {kNaN, kInf, -kInf}) {
    auto z = this->z;
    z(1) = bad;
    this->expect_update_status(z, this->r, Status::InvalidInput);
  }
}

TYPED_TEST(BadInput, NonFiniteNoiseIsInvalidInput) {
  auto r = this->r;
  r(0, 1) = r(1, 0) = kNaN;
  this->expect_update_status(this->z, r, Status::InvalidInput);
}

TYPED_TEST(BadInput, NonPositiveDefiniteInnovationCovarianceIsNumericalFailure) {
  auto r = this->r;
  r(0, 0) = -100.0;  // S = HPHᵀ + R has a negative eigenvalue
  EXPECT_EQ(this->filter.update(this->belief, this->h, this->z, r).status, Status::NumericalFailure);
  this->expect_untouched();
}

TYPED_TEST(BadInput, NanMeanIsInvalidInputNotPropagated) {
  this->belief.mean(1) = kNaN;
  const auto corrupt = this->belief;
  EXPECT_EQ(this->filter.predict(this->belief, 0.1), Status::InvalidInput);
  EXPECT_EQ(this->filter.update(this->belief, this->h, this->z, this->r).status, Status::InvalidInput);
  EXPECT_EQ(this->filter.update_sequential(this->belief, this->h, this->z, this->r).status,
            Status::InvalidInput);
  EXPECT_EQ(this->belief.covariance(), corrupt.covariance());
}

TYPED_TEST(BadInput, InvalidTimeStepIsRejected) {
  for (double dt : {-0.1, kNaN, kInf}) {
    EXPECT_EQ(this->filter.predict(this->belief, dt), Status::InvalidInput) << dt;
    this->expect_untouched();
  }
}

TYPED_TEST(BadInput, CorruptBeliefIsRejectedNotPropagated) {
  auto& P = covariance_storage(this->belief);
  P(2, 2) = kNaN;
  const auto corrupt = this->belief;
  EXPECT_EQ(this->filter.predict(this->belief, 0.1), Status::InvalidInput);
  EXPECT_EQ(this->filter.update(this->belief, this->h, this->z, this->r).status, Status::InvalidInput);
  EXPECT_TRUE(covariance_storage(this->belief).hasNaN());
  EXPECT_EQ(this->belief.mean, corrupt.mean);
}

// A covariance belief (a square-root one holds a factor, which is any finite matrix) with a
// negative variance, or a correlation above 1 (|P01| > sqrt(P00 P11)), is refused untouched.
template <class C>
void expect_non_covariance_belief_refused() {
  const auto filter = C::make();
  const typename C::Measurement h{};
  const auto z = MeasVec<typename C::Measurement, typename C::State>(Vec<2>(1.2, -1.8));
  const auto r = MeasCov<typename C::Measurement, typename C::State>(Mat<2, 2>::Identity());
  for (const auto& [i, j, v] : {std::tuple{2, 2, -1.0}, std::tuple{0, 1, 50.0}}) {
    auto belief = test::make_belief<typename C::Belief>(C::state(Vec<4>(1.0, -2.0, 0.5, 0.3)),
                                                        MatX(test::random_spd<4>(4, 2.0)));
    belief.cov(i, j) = belief.cov(j, i) = v;
    const auto corrupt = belief;
    EXPECT_EQ(filter.predict(belief, 0.1), Status::InvalidInput);
    EXPECT_EQ(filter.update(belief, h, z, r).status, Status::InvalidInput);
    EXPECT_EQ(belief.cov, corrupt.cov);
    EXPECT_EQ(belief.mean, corrupt.mean);
  }
}

TEST(BadInputBelief, ACovarianceThatCannotBeOneIsInvalidInput) {
  using test::CV, test::Pos;
  expect_non_covariance_belief_refused<test::Case<Kf<CV>, Pos>>();
  expect_non_covariance_belief_refused<test::Case<Ekf<CV>, Pos>>();
  expect_non_covariance_belief_refused<test::Case<Ukf<CV>, Pos>>();
  expect_non_covariance_belief_refused<
      test::Case<Kf<test::DynamicConstantVelocity>, test::DynamicPosition>>();
  expect_non_covariance_belief_refused<
      test::Case<Ukf<test::DynamicConstantVelocity>, test::DynamicPosition>>();
}

// A process model whose Q(dt) is not a covariance (here negative definite: -Q of the model).
struct NegativeNoiseCv : ConstantVelocity<2> {
  Mat<4, 4> Q(double dt) const { return -ConstantVelocity<2>::Q(dt); }
};

template <class Filter>
void expect_negative_noise_refused() {
  const Filter filter{NegativeNoiseCv{}};
  auto belief = test::make_belief<typename Filter::Belief>(Vec<4>(1.0, -2.0, 0.5, 0.3), MatX::Identity(4, 4));
  const auto original = belief;
  EXPECT_EQ(filter.predict(belief, 0.1), Status::InvalidInput);
  EXPECT_EQ(belief.mean, original.mean);
  EXPECT_EQ(covariance_storage(belief), covariance_storage(original));
}

TEST(BadInputModel, NegativeDefiniteProcessNoiseIsInvalidInput) {
  expect_negative_noise_refused<Kf<NegativeNoiseCv>>();
  expect_negative_noise_refused<Ekf<NegativeNoiseCv>>();
  expect_negative_noise_refused<Ukf<NegativeNoiseCv>>();
  expect_negative_noise_refused<SrUkf<NegativeNoiseCv>>();
}

// Wrong sizes can only be expressed with Dynamic-size measurements.
TEST(BadInputDynamic, WrongSizedMeasurementIsInvalidInput) {
  const Kf kf{test::DynamicConstantVelocity{}};
  Gaussian<VecX> belief{VecX::Zero(4), MatX::Identity(4, 4)};
  const auto original = belief;
  const test::DynamicPosition h;
  EXPECT_EQ(kf.update(belief, h, VecX::Zero(3), MatX::Identity(3, 3)).status, Status::InvalidInput);
  EXPECT_EQ(kf.update(belief, h, VecX::Zero(2), MatX::Identity(3, 3)).status, Status::InvalidInput);
  EXPECT_EQ(kf.update_sequential(belief, h, VecX::Zero(1), MatX::Identity(1, 1)).status,
            Status::InvalidInput);
  EXPECT_EQ(belief.mean, original.mean);
  EXPECT_EQ(belief.cov, original.cov);
  Gaussian<VecX> wrong_cov{VecX::Zero(4), MatX::Identity(3, 3)};
  EXPECT_EQ(kf.predict(wrong_cov, 0.1), Status::InvalidInput);
}

// A model whose Jacobian is singular at the state: range-bearing with the target on the
// sensor (∂r/∂p = p/|p| is 0/0) must give a status, not a NaN in the belief.
TEST(BadInputModel, NonFiniteJacobianIsNumericalFailure) {
  const Ekf ekf{ConstantVelocity<2>{}};
  Gaussian<Vec<4>> belief{Vec<4>::Zero(), Mat<4, 4>::Identity()};
  const auto original = belief;
  const auto report =
      ekf.update(belief, RangeBearing{}, Vec<2>(1.0, 0.1), Mat<2, 2>(0.01 * Mat<2, 2>::Identity()));
  EXPECT_EQ(report.status, Status::NumericalFailure);
  EXPECT_EQ(belief.mean, original.mean);
  EXPECT_EQ(belief.cov, original.cov);
  EXPECT_FALSE(belief.cov.hasNaN());
}

}  // namespace test_bad_input
}  // namespace uavkf
