// The explicit instantiation of InsFilter<Ukf<InsMechanisation>, ...> and its core (declared extern in
// nav/ins/ins_filter.hpp).
#include "uavkf/nav/ins/ins_filter.hpp"

namespace uavkf::nav {
template class InsCore<Ukf<InsMechanisation>>;
template class InsFilter<Ukf<InsMechanisation>, GnssAid, BaroAid, MagHeadingAid, RangeAid, FlowAid, UwbAid,
                         ZeroVelocityAid>;
}  // namespace uavkf::nav
