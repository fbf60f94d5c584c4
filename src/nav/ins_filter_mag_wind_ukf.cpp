// The explicit instantiation of InsFilter<Ukf<InsMagWindMechanisation>, ...> and its core (declared extern in
// nav/ins/ins_filter.hpp).
#include "uavkf/nav/ins/ins_filter.hpp"

namespace uavkf::nav {
template class InsCore<Ukf<InsMagWindMechanisation>>;
template class InsFilter<Ukf<InsMagWindMechanisation>, GnssAid, BaroAid, MagFieldAid, RangeAid, FlowAid,
                         UwbAid, ZeroVelocityAid, DragAid>;
}  // namespace uavkf::nav
