// The explicit instantiations of the two Kalman AHRS (declared extern in nav/kalman_ahrs.hpp).
#include "uavkf/nav/kalman_ahrs.hpp"

namespace uavkf::nav {
template class KalmanAhrs<Ekf<GyroAttitudeModel>>;
template class KalmanAhrs<Ukf<GyroAttitudeModel>>;
}  // namespace uavkf::nav
