// The explicit instantiation of InsFilter<Ekf<InsMechanisation>> (declared extern in nav/ins_ekf.hpp).
#include "uavkf/nav/ins_ekf.hpp"

namespace uavkf::nav {
template class InsFilter<Ekf<InsMechanisation>>;
}  // namespace uavkf::nav
