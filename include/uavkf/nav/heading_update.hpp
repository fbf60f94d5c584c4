#pragma once
// Heading from the magnetometer as an ordinary measurement model and a consider policy, fused
// by the filter's own update() or update_sequential() — the one correction kernel
// (filters/correction.hpp) — for any Product state holding the attitude as part `QuatPart`
// and the gyro bias as part `GyroBiasPart` (the AHRS's (q, b_g), the INS's (p, v, q, b_g, ...)):
//
//   const HeadingObservation o = observe_heading(q̂_nb, m_b, declination_rad);
//   filter.update(b, HeadingCorrection<X>{b.mean, o.J}, Vec<1>(o.innovation), Mat<1, 1>(σ²),
//                 Consider{gate, HeadingGain<X>{o.heading_axis_b}});
//
// The measurement acts on heading only (a disturbed or mis-modelled field must not tilt the
// estimate). It is the heading correction the field asks for, ν = declination − α, α the
// angle of the horizontal part of R(q̂) m_b. It depends on the prior's tilt too: for
// truth = q̂ ⊞ δθ, ν ≈ J δθ + n with
//   J = −g_αᵀ [m_n]× R(q̂),   g_α = (−m_y, m_x, 0) / |m_h|²,   m_n = R(q̂) m_b,
// whose part along the vertical (the body vector u = R(q̂)ᵀ e_z) is exactly the heading. The
// update is a Schmidt ("consider") update (Schmidt 1966; Simon, Optimal State Estimation,
// 2006, sec. 7.4): S and the Joseph-form covariance use the full J, the gain is restricted to
// heading and the vertical gyro bias, every other gain zero — so tilt is never moved by the
// magnetometer and the covariance stays consistent (a heading-only H would ignore the tilt
// error in ν and be overconfident by about tan(dip) times the tilt uncertainty). Without the
// restriction the field's tilt term leaks into states correlated with tilt (an INS's
// horizontal accelerometer bias is, whenever the yaw is held) and from them back into tilt:
// measured on the simulator, that turned a 0.9° INS attitude error into 7°.
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>

#include <Eigen/Geometry>

#include "uavkf/core/so3.hpp"
#include "uavkf/filters/consider_states.hpp"
#include "uavkf/filters/correction.hpp"

namespace uavkf::nav {

struct HeadingObservation {
  double innovation;      ///< ν, rad, wrapped to [−π, π]
  Eigen::RowVector3d J;   ///< ∂ν/∂δθ
  Vec<3> heading_axis_b;  ///< R(q̂)ᵀ e_z: the tangent direction the gain may use
};

/// NaN innovation when the field is vertical (no heading information).
inline HeadingObservation observe_heading(const Eigen::Quaterniond& prior, const Vec<3>& mag_b,
                                          double declination_rad) {
  const Vec<3> m_n = prior * mag_b;
  const double h2 = m_n.x() * m_n.x() + m_n.y() * m_n.y();
  HeadingObservation o{std::numeric_limits<double>::quiet_NaN(), Eigen::RowVector3d::Zero(),
                       prior.conjugate() * Vec<3>::UnitZ()};
  if (!(h2 > 1e-18 * m_n.squaredNorm())) return o;
  o.innovation = std::remainder(declination_rad - std::atan2(m_n.y(), m_n.x()), 2.0 * std::numbers::pi);
  const Vec<3> g(-m_n.y() / h2, m_n.x() / h2, 0.0);
  o.J = -g.transpose() * so3::hat<double>(m_n) * prior.toRotationMatrix();
  return o;
}

/// ν as a model: linear in the tangent at the prior where J was taken, h(x) = J (x ⊟ x̂)_q,
/// fused with z = o.innovation. Linear, so the EKF and the UKF (sigma points through h) give
/// the same moments: Pzz = J P_qq Jᵀ, C = P_{·q} Jᵀ.
template <class X, std::size_t QuatPart = 0>
struct HeadingCorrection {
  static constexpr int kDim = 1;
  static constexpr int kQ = X::template offset<QuatPart>;
  X prior;
  Eigen::RowVector3d J;

  Vec<1> operator()(const X& x, Mat<1, kDof<X>>* H = nullptr) const {
    if (H) {
      H->setZero();
      H->template middleCols<3>(kQ) = J;
    }
    return Vec<1>(J * boxminus(x, prior).template segment<3>(kQ));
  }
};

/// The consider projection: the attitude and gyro-bias gains kept along the heading axis u
/// only, K_q ← u uᵀ K_q, K_b ← u uᵀ K_b, all other rows zero.
template <class X, std::size_t QuatPart = 0, std::size_t GyroBiasPart = 1>
struct HeadingGain {
  Vec<3> heading_axis_b;

  template <int N, int M>
  void operator()(Mat<N, M>& K) const {
    constexpr int kQ = X::template offset<QuatPart>, kB = X::template offset<GyroBiasPart>;
    const Vec<3>& u = heading_axis_b;
    const Mat<3, M> K_q = u * (u.transpose() * K.template middleRows<3>(kQ));
    const Mat<3, M> K_b = u * (u.transpose() * K.template middleRows<3>(kB));
    K.setZero();
    K.template middleRows<3>(kQ) = K_q;
    K.template middleRows<3>(kB) = K_b;
  }
};

/// The heading row through the one correction (correct()) with the consider projection, for the
/// INS's heading source (nav/ins/aid/mag_heading.hpp, whose row policy has already decided and
/// chosen `variance`), with the EKF's moments of the linear row (C = P Hᵀ, Pzz = H C). False,
/// belief untouched, when S is not positive or the result is not finite.
template <std::size_t QuatPart = 0, std::size_t GyroBiasPart = 1, class Belief>
bool update_heading(Belief& b, const HeadingObservation& o, double variance) {
  using X = typename Belief::State;
  const HeadingCorrection<X, QuatPart> h{b.mean, o.J};
  auto moments = [&](const X& x, MeasurementMoments<kDof<X>, 1>& out) {
    Mat<1, kDof<X>> H;
    out.z_hat = h(x, &H);
    out.C.noalias() = b.cov * H.transpose();
    out.Pzz.noalias() = H * out.C;
    return true;
  };
  const auto difference = [](const Vec<1>& a, const Vec<1>& z_hat) -> Vec<1> { return a - z_hat; };
  Consider<Standard, HeadingGain<X, QuatPart, GyroBiasPart>> policy{{}, {o.heading_axis_b}};
  return std::isfinite(o.innovation) &&
         correct(b, moments, 1, 0.0, Vec<1>(o.innovation), Mat<1, 1>(variance), difference, policy).status ==
             Status::Accepted;
}

}  // namespace uavkf::nav
