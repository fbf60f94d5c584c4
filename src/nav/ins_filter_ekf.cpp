// The explicit instantiation of InsFilter<Ekf<InsMechanisation>, ...> and its core (declared extern in
// nav/ins/ins_filter.hpp).
#include "uavkf/nav/ins/ins_filter.hpp"

namespace uavkf::nav {
template class InsCore<Ekf<InsMechanisation>>;
template class InsFilter<Ekf<InsMechanisation>, GnssAid, BaroAid, MagHeadingAid, RangeAid, FlowAid, UwbAid,
                         ZeroVelocityAid>;
}  // namespace uavkf::nav
