#pragma once
// Constant-velocity (white-noise acceleration) motion in D dimensions.
// State x = [p (m); v (m/s)], size 2D. Continuous white acceleration noise of power spectral
// density q (m²/s³) per axis gives (Bar-Shalom, Li & Kirubarajan 2001, sec. 6.2.2, eq. 6.2.2-12)
//   F = [I  dt·I; 0  I],   Q = q [dt³/3·I  dt²/2·I; dt²/2·I  dt·I].
#include "uavkf/core/types.hpp"

namespace uavkf {

template <int D>
struct ConstantVelocity {
  static constexpr int kDim = 2 * D;
  static constexpr int kPos = 0;  ///< offset of the position block
  static constexpr int kVel = D;  ///< offset of the velocity block
  using State = Vec<kDim>;

  double q = 1.0;  ///< acceleration noise PSD, m²/s³

  template <class T>
  VecT<T, kDim> operator()(const VecT<T, kDim>& x, double dt) const {
    VecT<T, kDim> y = x;
    y.template head<D>() += dt * x.template tail<D>();
    return y;
  }
  Mat<kDim, kDim> F(double dt) const {
    Mat<kDim, kDim> F = Mat<kDim, kDim>::Identity();
    F.template topRightCorner<D, D>().diagonal().setConstant(dt);
    return F;
  }
  Mat<kDim, kDim> Q(double dt) const {
    Mat<kDim, kDim> Q = Mat<kDim, kDim>::Zero();
    Q.template topLeftCorner<D, D>().diagonal().setConstant(q * dt * dt * dt / 3.0);
    Q.template topRightCorner<D, D>().diagonal().setConstant(q * dt * dt / 2.0);
    Q.template bottomLeftCorner<D, D>().diagonal().setConstant(q * dt * dt / 2.0);
    Q.template bottomRightCorner<D, D>().diagonal().setConstant(q * dt);
    return Q;
  }
};

/// Direct position measurement of a constant-velocity state: z = p (m), H = [I 0].
template <int D>
struct PositionMeasurement {
  static constexpr int kDim = D;
  template <class T>
  VecT<T, D> operator()(const VecT<T, 2 * D>& x) const {
    return x.template head<D>();
  }
  Mat<D, 2 * D> H() const {
    Mat<D, 2 * D> H = Mat<D, 2 * D>::Zero();
    H.template leftCols<D>().setIdentity();
    return H;
  }
};

}  // namespace uavkf
