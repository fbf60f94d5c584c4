// The explicit instantiation of InsFilter<Ukf<InsMechanisation>> (declared extern in nav/ins_ekf.hpp).
#include "uavkf/nav/ins_ekf.hpp"

namespace uavkf::nav {
template class InsFilter<Ukf<InsMechanisation>>;
}  // namespace uavkf::nav
