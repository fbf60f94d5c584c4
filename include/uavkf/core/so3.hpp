#pragma once
// SO(3) as unit quaternions (Hamilton convention, q = [w, x, y, z], R(q) rotates body -> nav).
//
// References:
//   Solà, "Quaternion kinematics for the error-state Kalman filter", arXiv:1711.02508 (2017):
//     Exp/Log eq. 101-105, right Jacobian eq. 183-185.
//   Solà, Deray, Atchuthan, "A micro Lie theory for state estimation in robotics",
//     arXiv:1812.01537 (2018), eq. 143-146.
// Perturbations are on the right (body frame): boxplus(q, d) = q * Exp(d).
#include <cmath>

#include <Eigen/Geometry>

#include "uavkf/core/dual.hpp"
#include "uavkf/core/manifold.hpp"

namespace uavkf::so3 {

template <class T>
using Quat = Eigen::Quaternion<T>;
template <class T>
using Vec3T = Eigen::Matrix<T, 3, 1>;
template <class T>
using Mat3T = Eigen::Matrix<T, 3, 3>;

template <class T>
Mat3T<T> hat(const Vec3T<T>& w) {
  Mat3T<T> m;
  m << T(0), -w.z(), w.y(), w.z(), T(0), -w.x(), -w.y(), w.x(), T(0);
  return m;
}

// Exp: rotation vector (rad) -> unit quaternion. Taylor series below 1e-8 rad avoids 0/0.
template <class T>
Quat<T> exp(const Vec3T<T>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = phi.squaredNorm();
  if (theta2 < T(1e-16)) {
    const Vec3T<T> v = T(0.5) * phi;
    return Quat<T>(T(1) - T(0.125) * theta2, v.x(), v.y(), v.z()).normalized();
  }
  const T theta = sqrt(theta2);
  const Vec3T<T> v = (sin(T(0.5) * theta) / theta) * phi;
  return Quat<T>(cos(T(0.5) * theta), v.x(), v.y(), v.z());
}

// Log: unit quaternion -> rotation vector in [-pi, pi] (the shorter of q and -q).
template <class T>
Vec3T<T> log(const Quat<T>& q_in) {
  using std::sqrt;
  const Quat<T> q = q_in.w() < T(0) ? Quat<T>(-q_in.coeffs()) : q_in;
  const Vec3T<T> v = q.vec();
  const T s2 = v.squaredNorm();
  if (s2 < T(1e-16)) return (T(2) / q.w()) * v;  // 2 atan(s/w)/s -> 2/w as s -> 0
  const T s = sqrt(s2);
  return (T(2) * uavkf::atan2(s, q.w()) / s) * v;
}

// Right Jacobian Jr(phi): Exp(phi + d) ~= Exp(phi) Exp(Jr(phi) d).
inline Eigen::Matrix3d right_jacobian(const Eigen::Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const Eigen::Matrix3d K = hat<double>(phi);
  if (theta2 < 1e-12) return Eigen::Matrix3d::Identity() - 0.5 * K + (1.0 / 6.0) * K * K;
  const double theta = std::sqrt(theta2);
  return Eigen::Matrix3d::Identity() - ((1.0 - std::cos(theta)) / theta2) * K +
         ((theta - std::sin(theta)) / (theta2 * theta)) * K * K;
}

// Inverse right Jacobian: Log(Exp(phi) Exp(d)) ~= phi + Jr^{-1}(phi) d.
inline Eigen::Matrix3d right_jacobian_inverse(const Eigen::Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const Eigen::Matrix3d K = hat<double>(phi);
  if (theta2 < 1e-12) return Eigen::Matrix3d::Identity() + 0.5 * K + (1.0 / 12.0) * K * K;
  const double theta = std::sqrt(theta2);
  const double c = 1.0 / theta2 - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta));
  return Eigen::Matrix3d::Identity() + 0.5 * K + c * K * K;
}

}  // namespace uavkf::so3

namespace uavkf {

// Unit quaternion as a 3-DOF manifold state; the tangent is a body-frame rotation vector (rad).
template <>
struct Manifold<Eigen::Quaterniond> {
  static constexpr int kDof = 3;
  static constexpr bool kEuclidean = false;
  using Tangent = Vec<3>;
  static int dof(const Eigen::Quaterniond&) { return 3; }
  static Eigen::Quaterniond boxplus(const Eigen::Quaterniond& q, const Tangent& d) {
    return (q * so3::exp<double>(d)).normalized();
  }
  static Tangent boxminus(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
    return so3::log<double>(b.conjugate() * a);
  }
};

}  // namespace uavkf
