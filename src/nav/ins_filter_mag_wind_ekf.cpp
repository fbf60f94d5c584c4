// The explicit instantiation of InsFilter<Ekf<InsMagWindMechanisation>, ...> and its core (declared extern in
// nav/ins/ins_filter.hpp).
#include "uavkf/nav/ins/ins_filter.hpp"

namespace uavkf::nav {
template class InsCore<Ekf<InsMagWindMechanisation>>;
template class InsFilter<Ekf<InsMagWindMechanisation>, GnssAid, BaroAid, MagFieldAid, RangeAid, FlowAid,
                         UwbAid, ZeroVelocityAid, DragAid>;
}  // namespace uavkf::nav
